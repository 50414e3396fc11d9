//! The depth projection of one image row into the map update's scratch square: each pixel's
//! cell and height bands, branch-free so that it vectorises (see [`Bands::project`]).

use crate::update::UpdateStats;

/// Largest per-frame scratch square side, cells (its cell indices fit a u32 below [`NO_CELL`]).
pub(crate) const MAX_SCRATCH_SIDE: usize = 32_768;
/// No cell: bad depth, out of the explored band or outside the scratch square.
pub(crate) const NO_CELL: u32 = u32::MAX;
/// Height-band bits of a projected point.
pub(crate) const BAND_OBSTACLE: u8 = 1;
pub(crate) const BAND_SEMANTIC: u8 = 2;

/// Per-frame constants of the projection.
pub(crate) struct Bands {
    pub dmin: f32,
    pub dmax: f32,
    pub cam_h: f32,
    pub exp: (f32, f32),
    pub obst: (f32, f32),
    pub sem: (f32, f32),
    pub side: u32,
    pub side_f: f32,
    /// Agent position in scratch cells (row, col).
    pub agent: (f32, f32),
}

impl Bands {
    /// Projects one image row: writes each pixel's scratch cell (or [`NO_CELL`]) and band bits,
    /// grows `hit`, and returns (valid depths, of them inside the explored band). `rf`, `cf`
    /// are the row's forward factors in cells per metre, `ku` its up factor. On x86_64 CPUs with
    /// AVX2 a build of the same loop for AVX2 runs (same values; 1.19 ms against 1.35 ms per
    /// 640x480 frame for the baseline build, `projection_time_per_build`). The textbook form, a
    /// nalgebra isometry per pixel, is 2-3 % slower (`trihelper bench map`, `projection_*`).
    pub(crate) fn project(
        &self,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
        out: (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above; std caches the detection).
            return unsafe { self.project_avx2(depth, l, k, out, hit) };
        }
        self.project_body(depth, l, k, out, hit)
    }

    /// [`Bands::project`] built for AVX2. The CPU must have AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn project_avx2(
        &self,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
        out: (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        self.project_body(depth, l, k, out, hit)
    }

    /// The loop of [`Bands::project`], branch-free so that it vectorises; inlined into each build.
    #[inline(always)]
    fn project_body(
        &self,
        depth: &[f32],
        (row_l, col_l): (&[f32], &[f32]),
        (rf, cf, ku): (f32, f32, f32),
        (cell, band): (&mut [u32], &mut [u8]),
        hit: &mut [u32; 4],
    ) -> (usize, usize) {
        let (mut valid, mut in_band) = (0u32, 0u32);
        // Integer minima/maxima vectorise (AVX2 and SSE4.1 have them); float ones do not.
        let (mut r0, mut r1, mut c0, mut c1) = (i32::MAX, -1i32, i32::MAX, -1i32);
        let side = self.side as i32;
        let iter = depth
            .iter()
            .zip(row_l)
            .zip(col_l)
            .zip(cell.iter_mut().zip(band.iter_mut()));
        for (((&d, &rl), &cl), (cell, band)) in iter {
            let ok = d >= self.dmin && d < self.dmax;
            let hgt = self.cam_h + d * ku;
            let inb = ok && hgt >= self.exp.0 && hgt < self.exp.1;
            let rr = self.agent.0 + d * (rf + rl);
            let cc = self.agent.1 + d * (cf + cl);
            let inside = inb && rr >= 0.0 && cc >= 0.0 && rr < self.side_f && cc < self.side_f;
            // In range whenever `inside` (side <= 32768, so the index fits an i32); the
            // saturating casts keep the other lanes harmless.
            let (ri, ci) = (rr as i32, cc as i32);
            let idx = ri.wrapping_mul(side).wrapping_add(ci);
            *cell = if inside { idx as u32 } else { NO_CELL };
            let ob = hgt >= self.obst.0 && hgt < self.obst.1;
            let se = hgt >= self.sem.0 && hgt < self.sem.1;
            *band = ((ob as u8) * BAND_OBSTACLE) | ((se as u8) * BAND_SEMANTIC);
            valid += ok as u32;
            in_band += inb as u32;
            r0 = r0.min(if inside { ri } else { i32::MAX });
            r1 = r1.max(if inside { ri } else { -1 });
            c0 = c0.min(if inside { ci } else { i32::MAX });
            c1 = c1.max(if inside { ci } else { -1 });
        }
        if r1 >= 0 {
            let b = [r0 as u32, r1 as u32, c0 as u32, c1 as u32];
            *hit = [
                hit[0].min(b[0]),
                hit[1].max(b[1]),
                hit[2].min(b[2]),
                hit[3].max(b[3]),
            ];
        }
        (valid as usize, in_band as usize)
    }
}

#[inline(never)]
pub(crate) fn classify_bad(d: f32, st: &mut UpdateStats) {
    if !d.is_finite() {
        st.non_finite += 1;
    } else if d == 0.0 {
        st.zero += 1;
    } else if d < 0.0 {
        st.negative += 1;
    } else {
        st.out_of_range += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bands of a 0.88 m camera on a 287-cell scratch square (both tests).
    fn test_bands() -> Bands {
        Bands {
            dmin: 0.5,
            dmax: 5.0,
            cam_h: 0.88,
            exp: (0.0, 1.5),
            obst: (0.25, 1.13),
            sem: (0.0, 1.38),
            side: 287,
            side_f: 287.0,
            agent: (143.4, 143.6),
        }
    }

    /// Per-pixel reference of [`Bands::project`]: the branchy loop it replaced.
    fn reference(
        b: &Bands,
        depth: &[f32],
        l: (&[f32], &[f32]),
        k: (f32, f32, f32),
    ) -> (Vec<u32>, Vec<u8>, [u32; 4], usize, usize) {
        let (mut cell, mut band) = (vec![NO_CELL; depth.len()], vec![0u8; depth.len()]);
        let (mut valid, mut in_band, mut hit) = (0, 0, [u32::MAX, 0, u32::MAX, 0]);
        for (i, &d) in depth.iter().enumerate() {
            let hgt = b.cam_h + d * k.2;
            let ob = hgt >= b.obst.0 && hgt < b.obst.1;
            let se = hgt >= b.sem.0 && hgt < b.sem.1;
            band[i] = ((ob as u8) * BAND_OBSTACLE) | ((se as u8) * BAND_SEMANTIC);
            if !(d >= b.dmin && d < b.dmax) {
                continue;
            }
            valid += 1;
            if !(hgt >= b.exp.0 && hgt < b.exp.1) {
                continue;
            }
            in_band += 1;
            let rr = b.agent.0 + d * (k.0 + l.0[i]);
            let cc = b.agent.1 + d * (k.1 + l.1[i]);
            if !(rr >= 0.0 && cc >= 0.0 && rr < b.side_f && cc < b.side_f) {
                continue;
            }
            let (ri, ci) = (rr as u32, cc as u32);
            cell[i] = ri * b.side + ci;
            hit = [hit[0].min(ri), hit[1].max(ri), hit[2].min(ci), hit[3].max(ci)];
        }
        (cell, band, hit, valid, in_band)
    }

    #[test]
    fn projection_builds_match_the_per_pixel_reference() {
        let b = test_bands();
        let mut seed = 0x1234_5678u32;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed as f32 / u32::MAX as f32
        };
        for row in 0..200 {
            let n = 1 + (rnd() * 700.0) as usize;
            // Depths across and beyond the range, with zeros, NaN, inf and negatives mixed in.
            let depth: Vec<f32> = (0..n)
                .map(|i| match i % 37 {
                    0 => 0.0,
                    1 => f32::NAN,
                    2 => f32::INFINITY,
                    3 => -1.0,
                    _ => rnd() * 7.0,
                })
                .collect();
            let rl: Vec<f32> = (0..n).map(|_| (rnd() - 0.5) * 40.0).collect();
            let cl: Vec<f32> = (0..n).map(|_| (rnd() - 0.5) * 40.0).collect();
            let k = ((rnd() - 0.5) * 40.0, (rnd() - 0.5) * 40.0, rnd() - 0.5);
            let want = reference(&b, &depth, (&rl, &cl), k);
            let (mut cell, mut band, mut hit) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
            let counts = b.project(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit);
            let (mut cell2, mut band2, mut hit2) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
            let counts2 = b.project_body(&depth, (&rl, &cl), k, (&mut cell2, &mut band2), &mut hit2);
            assert_eq!(
                (&cell, &hit, counts),
                (&want.0, &want.2, (want.3, want.4)),
                "row {row}"
            );
            assert_eq!(
                (&cell2, &hit2, counts2),
                (&want.0, &want.2, (want.3, want.4)),
                "row {row} (baseline build)"
            );
            // Band bits matter only where the pixel has a cell.
            for i in 0..n {
                if want.0[i] != NO_CELL {
                    assert_eq!((band[i], band2[i]), (want.1[i], want.1[i]), "row {row} pixel {i}");
                }
            }
        }
    }

    /// Projection time per build (run in release:
    /// `cargo test --release -p th-mapping --lib projection_time -- --ignored --nocapture`).
    #[test]
    #[ignore = "timing; run by hand in release"]
    fn projection_time_per_build() {
        let b = test_bands();
        let n = 640;
        let depth: Vec<f32> = (0..n).map(|i| 0.3 + (i % 97) as f32 * 0.05).collect();
        let rl: Vec<f32> = (0..n).map(|i| (i as f32 - 320.0) / 320.0 * 20.0).collect();
        let cl: Vec<f32> = rl.iter().map(|v| -v * 0.5).collect();
        let (mut cell, mut band, mut hit) = (vec![0u32; n], vec![0u8; n], [u32::MAX, 0, u32::MAX, 0]);
        // One 640x480 frame = 480 rows; 50 frames per build, builds alternating.
        let (mut t_dispatch, mut t_base) = (Vec::new(), Vec::new());
        for _ in 0..50 {
            let t = std::time::Instant::now();
            for r in 0..480 {
                let k = (r as f32 * 0.01, -(r as f32) * 0.01, (r as f32 - 240.0) / 500.0);
                std::hint::black_box(b.project(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit));
            }
            t_dispatch.push(th_types::clock::ms_since(t));
            let t = std::time::Instant::now();
            for r in 0..480 {
                let k = (r as f32 * 0.01, -(r as f32) * 0.01, (r as f32 - 240.0) / 500.0);
                std::hint::black_box(b.project_body(&depth, (&rl, &cl), k, (&mut cell, &mut band), &mut hit));
            }
            t_base.push(th_types::clock::ms_since(t));
        }
        t_dispatch.sort_by(f64::total_cmp);
        t_base.sort_by(f64::total_cmp);
        let median = |v: &[f64]| th_types::stats::quantile(v, 0.5).unwrap_or(f64::NAN);
        println!(
            "projection of a 640x480 frame: dispatched build {:.3} ms, baseline build {:.3} ms (medians of 50)",
            median(&t_dispatch),
            median(&t_base)
        );
    }
}
