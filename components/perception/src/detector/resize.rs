//! Bilinear resize of an RGB8 frame to the detector's input, with OpenCV's `INTER_LINEAR`
//! sampling (pixel centres aligned: `src = (dst + 0.5) * scale - 0.5`), the resize both models'
//! own pipelines use. Tables are rebuilt only when the sizes change.

#[derive(Debug, Default, Clone)]
pub(crate) struct Resizer {
    key: (usize, usize, usize, usize),
    xs: Vec<(usize, usize, f32)>,
    ys: Vec<(usize, usize, f32)>,
}

fn table(src: usize, dst: usize) -> Vec<(usize, usize, f32)> {
    let scale = src as f32 / dst as f32;
    (0..dst)
        .map(|d| {
            let s = ((d as f32 + 0.5) * scale - 0.5).clamp(0.0, (src - 1) as f32);
            let i0 = s.floor() as usize;
            let i1 = (i0 + 1).min(src - 1);
            (i0, i1, s - i0 as f32)
        })
        .collect()
}

impl Resizer {
    /// Builds the tables for `sw x sh` → `dw x dh` (all >= 1).
    pub fn prepare(&mut self, sw: usize, sh: usize, dw: usize, dh: usize) {
        if self.key != (sw, sh, dw, dh) {
            self.key = (sw, sh, dw, dh);
            self.xs = table(sw, dw);
            self.ys = table(sh, dh);
        }
    }

    /// Calls `f(output index, [r, g, b])` for every output pixel in row-major order. `rgb`
    /// holds at least `sw * sh * 3` bytes.
    pub fn each_pixel(&self, rgb: &[u8], mut f: impl FnMut(usize, [f32; 3])) {
        let sw = self.key.0;
        let dw = self.xs.len();
        for (oy, &(y0, y1, wy)) in self.ys.iter().enumerate() {
            let (r0, r1) = (y0 * sw * 3, y1 * sw * 3);
            for (ox, &(x0, x1, wx)) in self.xs.iter().enumerate() {
                let px = std::array::from_fn(|c| {
                    let p = |row: usize, x: usize| rgb[row + x * 3 + c] as f32;
                    let top = p(r0, x0) + (p(r0, x1) - p(r0, x0)) * wx;
                    let bot = p(r1, x0) + (p(r1, x1) - p(r1, x0)) * wx;
                    top + (bot - top) * wy
                });
                f(oy * dw + ox, px);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_and_constant_and_upscale() {
        let rgb: Vec<u8> = (0..2 * 2 * 3).map(|v| v as u8 * 10).collect();
        let mut r = Resizer::default();
        r.prepare(2, 2, 2, 2);
        let mut got = Vec::new();
        r.each_pixel(&rgb, |_, p| got.extend(p));
        assert_eq!(got, rgb.iter().map(|&v| v as f32).collect::<Vec<_>>());
        // A 1x1 frame upscales to a constant image.
        r.prepare(1, 1, 3, 2);
        let mut n = 0;
        r.each_pixel(&[7, 8, 9], |_, p| {
            assert_eq!(p, [7.0, 8.0, 9.0]);
            n += 1
        });
        assert_eq!(n, 6);
        // Halving a 4-px row averages neighbours.
        r.prepare(4, 1, 2, 1);
        let row = [0u8, 0, 0, 10, 10, 10, 20, 20, 20, 30, 30, 30];
        let mut got = Vec::new();
        r.each_pixel(&row, |_, p| got.push(p[0]));
        assert_eq!(got, vec![5.0, 25.0]);
    }
}
