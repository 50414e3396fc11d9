//! Mergeable latency histograms (log-spaced buckets) with quantiles.

use serde::{Deserialize, Serialize};

/// Buckets per decade of microseconds.
const PER_DECADE: f64 = 20.0;
/// Buckets cover 1 us .. 100 s.
const BUCKETS: usize = 8 * PER_DECADE as usize + 1;

/// Latency histogram in microseconds; merging two gives the histogram of the union.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyHistogram {
    pub counts: Vec<u64>,
    pub max_us: f64,
    pub total: u64,
    pub misses: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            counts: vec![0; BUCKETS],
            max_us: 0.0,
            total: 0,
            misses: 0,
        }
    }
}

impl LatencyHistogram {
    pub fn record_us(&mut self, us: f64) {
        let us = if us.is_finite() { us.max(0.0) } else { 0.0 };
        let b = if us <= 1.0 {
            0
        } else {
            ((us.log10() * PER_DECADE).round() as usize).min(BUCKETS - 1)
        };
        if self.counts.len() != BUCKETS {
            self.counts.resize(BUCKETS, 0);
        }
        self.counts[b] += 1;
        self.total += 1;
        self.max_us = self.max_us.max(us);
    }

    pub fn record_miss(&mut self) {
        self.misses += 1;
    }

    pub fn merge(&mut self, other: &LatencyHistogram) {
        if self.counts.len() != BUCKETS {
            self.counts.resize(BUCKETS, 0);
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += *b;
        }
        self.total += other.total;
        self.misses += other.misses;
        self.max_us = self.max_us.max(other.max_us);
    }

    /// Quantile `q` in [0, 1], microseconds (bucket centre; exact max for q = 1).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        if q >= 1.0 {
            return self.max_us;
        }
        let target = (q.clamp(0.0, 1.0) * self.total as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= target {
                return 10f64.powf(i as f64 / PER_DECADE).min(self.max_us);
            }
        }
        self.max_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_merge() {
        let mut a = LatencyHistogram::default();
        for i in 1..=1000 {
            a.record_us(i as f64);
        }
        let p50 = a.quantile_us(0.5);
        assert!((p50 - 500.0).abs() / 500.0 < 0.07, "p50 {p50}");
        assert_eq!(a.quantile_us(1.0), 1000.0);
        let mut b = LatencyHistogram::default();
        b.record_us(5000.0);
        b.record_miss();
        a.merge(&b);
        assert_eq!(a.total, 1001);
        assert_eq!(a.misses, 1);
        assert_eq!(a.max_us, 5000.0);
    }
}
