//! Order statistics of samples: the one quantile convention every benchmark and report uses.

/// The `q` quantile (`q` in [0, 1]) of `sorted` (ascending) by the nearest-rank method: the
/// `⌈q·n⌉`-th smallest of the `n` values, so `q = 0` is the minimum, `q = 1` the maximum, and
/// the result is always one of the samples (no interpolation; for an even `n` the median is the
/// lower of the two middle values). `None` when there are no values.
pub fn quantile<T: Copy>(sorted: &[T], q: f64) -> Option<T> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let rank = (q.clamp(0.0, 1.0) * n as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, n) - 1])
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 0.5), Some(50.0));
        assert_eq!(quantile(&v, 0.99), Some(99.0));
        assert_eq!(quantile(&v, 0.995), Some(100.0));
        assert_eq!(quantile(&v, 1.0), Some(100.0));
        let odd = [1.0f32, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&odd, 0.5), Some(3.0));
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(2.0));
        assert_eq!(quantile(&[7u32], 0.3), Some(7));
        // Out-of-range q clamps to the ends.
        assert_eq!(quantile(&odd, -1.0), Some(1.0));
        assert_eq!(quantile(&odd, 2.0), Some(5.0));
        assert_eq!(quantile::<f64>(&[], 0.5), None);
    }
}
