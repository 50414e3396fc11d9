//! Box → mask by depth (no segmentation model ships): keep the box's pixels whose depth lies
//! within a band around the depth of the object at the box's centre. See [`DepthCut`].

pub use crate::detector::DepthCut;

/// The depth band `[lo, hi]` (metres) of the object in box `[x0, y0, x1, y1)` (whole pixels
/// inside a `width`-wide image), or `None` when the box's core has no valid depth (finite,
/// > 0). `scratch` is reused across calls.
pub fn depth_band(
    cut: &DepthCut,
    depth: &[f32],
    width: usize,
    bbox: [usize; 4],
    scratch: &mut Vec<f32>,
) -> Option<(f32, f32)> {
    let [x0, y0, x1, y1] = bbox;
    let (bw, bh) = (x1.saturating_sub(x0), y1.saturating_sub(y0));
    let shrink = |len: usize| ((len as f32 * (1.0 - cut.core_fraction)) / 2.0).floor() as usize;
    let (cx0, cx1) = (x0 + shrink(bw), x1 - shrink(bw));
    let (cy0, cy1) = (y0 + shrink(bh), y1 - shrink(bh));
    scratch.clear();
    for y in cy0..cy1.max(cy0) {
        let row = y * width;
        for x in cx0..cx1.max(cx0) {
            if let Some(&d) = depth.get(row + x) {
                if d.is_finite() && d > 0.0 {
                    scratch.push(d);
                }
            }
        }
    }
    if scratch.is_empty() {
        return None;
    }
    let k = ((scratch.len() - 1) as f32 * cut.percentile).round() as usize;
    let (_, &mut d_ref, _) = scratch.select_nth_unstable_by(k, f32::total_cmp);
    Some((d_ref - cut.band_m, d_ref + cut.band_m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_follows_the_core_and_ignores_invalid_depth() {
        // 4x4 frame: the centre 2x2 holds the object at 2 m, the border the wall at 5 m.
        let mut depth = vec![5.0f32; 16];
        for i in [5, 6, 9, 10] {
            depth[i] = 2.0;
        }
        depth[6] = f32::NAN;
        let cut = DepthCut::default();
        let mut s = Vec::new();
        let (lo, hi) = depth_band(&cut, &depth, 4, [0, 0, 4, 4], &mut s).unwrap();
        assert!((lo - 1.5).abs() < 1e-6 && (hi - 2.5).abs() < 1e-6);
        let zeros = vec![0.0f32; 16];
        assert_eq!(depth_band(&cut, &zeros, 4, [0, 0, 4, 4], &mut s), None);
        assert_eq!(depth_band(&cut, &depth, 4, [2, 2, 2, 2], &mut s), None);
    }
}
