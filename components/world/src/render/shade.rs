//! Second pass: per pixel, turn the winning triangle and its `1/z` into depth, labels and colour.
//!
//! Colour = pre-lit material colour (albedo × Lambert, see `bins`) × (1 + texture noise) × a mild
//! distance falloff. The noise is a value-noise lookup at the surface point's world position
//! quantised at 3 cm, so it sticks to surfaces as the camera moves.

use super::bins::{Binned, TriShade};
use super::camera::View;
use super::RenderOutput;
use th_types::CameraIntrinsics;

/// Colour of pixels with no surface within the far clip.
pub const BACKGROUND_RGB: [u8; 3] = [30, 32, 38];
/// Noise cells per metre (a 3 cm grain); coarser variation comes from a per-triangle tint.
const FINE_PER_M: f32 = 33.0;
/// Offset (in cells) so that cell boundaries do not fall on round wall coordinates.
const CELL_OFFSET: f32 = 0.37;
/// Brightness lost per metre of depth (falloff), capped at 10 m.
const FALLOFF_PER_M: f32 = 0.04;
/// Noise table: 32 cells per axis (5 bits each).
const NOISE_BITS: u32 = 5;
const NOISE_MASK: u32 = (1 << NOISE_BITS) - 1;
/// Adding 1.5·2^23 to an f32 with |v| < 2^22 leaves round(v) in the low mantissa bits.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// Rounds and saturates to 0..=255 without the cost of a checked float-to-int conversion.
#[inline(always)]
fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 255.0) + ROUND_MAGIC).to_bits() as u8
}

/// A 32³ table of noise values in [-1, 1), mixed from a 3-D integer hash.
#[derive(Debug, Clone)]
pub(crate) struct NoiseTable(Box<[f32; NOISE_LEN]>);

const NOISE_LEN: usize = 1 << (3 * NOISE_BITS);

impl NoiseTable {
    pub fn new() -> NoiseTable {
        let mut t = Box::new([0.0f32; NOISE_LEN]);
        for (i, v) in t.iter_mut().enumerate() {
            *v = hash(i as u32);
        }
        NoiseTable(t)
    }

    #[inline(always)]
    fn at(&self, p: [f32; 3], scale: f32) -> f32 {
        let c = |v: f32| (v * scale + (CELL_OFFSET + ROUND_MAGIC)).to_bits() & NOISE_MASK;
        let i = c(p[0]) | (c(p[1]) << NOISE_BITS) | (c(p[2]) << (2 * NOISE_BITS));
        self.0[i as usize & (NOISE_LEN - 1)]
    }
}

fn hash(i: u32) -> f32 {
    let mut h = i.wrapping_mul(0x8DA6_B343) ^ 0x68E3_1DA4;
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    // Top 8 bits → [-1, 1).
    (h >> 24) as f32 * (2.0 / 256.0) - 1.0
}

/// Pixels shaded per step; fixed-size lanes let the compiler vectorise the arithmetic.
const LANES: usize = 8;

/// Writes the outputs from the `1/z` values in `out.depth` and the triangle ids in `tri`:
/// depth and labels always, the colour only when `rgb` is set (`out.rgb` is then untouched).
///
/// Each row is cut into spans of pixels won by the same triangle (or by nothing), so the
/// triangle's shading record is looked up once per span and the labels are span fills; only
/// depth and the colour's texture noise are per pixel. Identical output to a per-pixel pass.
pub(crate) fn resolve(
    scene: &Binned,
    noise: &NoiseTable,
    view: &View,
    intr: &CameraIntrinsics,
    tri: &[u32],
    out: RenderOutput<'_>,
    rgb: bool,
) {
    let w = view.width as usize;
    let inv_f = 1.0 / view.f;
    let (right, up, fwd) = view.axes();
    let ctx = Ctx {
        noise,
        dmin: intr.min_depth_m,
        dmax: intr.max_depth_m,
        pos: view.eye.into(),
        dx: [right[0] * inv_f, right[1] * inv_f, right[2] * inv_f],
    };
    let background = TriShade {
        rgb: BACKGROUND_RGB.map(|c| c as f32),
        noise: 0.0,
        instance: 0,
        class: 0,
    };
    let inv_far = 1.0 / view.far;
    let mut rgb_rows = out.rgb.chunks_exact_mut(w * 3);
    let rows = out
        .depth
        .chunks_exact_mut(w)
        .zip(out.instance.chunks_exact_mut(w))
        .zip(out.class.chunks_exact_mut(w))
        .zip(tri.chunks_exact(w));
    for (row, (((depth, inst), class), tri)) in rows.enumerate() {
        let rgb_row = if rgb { rgb_rows.next() } else { None };
        let yn = -(row as f32 - view.cy) * inv_f;
        let xn0 = -view.cx * inv_f;
        let dir0 = [
            fwd[0] + yn * up[0] + xn0 * right[0],
            fwd[1] + yn * up[1] + xn0 * right[1],
            fwd[2] + yn * up[2] + xn0 * right[2],
        ];
        let mut rgb_row = rgb_row;
        let mut col = 0;
        while col < w {
            let valid = depth[col] > inv_far;
            let id = tri[col];
            let mut end = col + 1;
            if valid {
                while end < w && depth[end] > inv_far && tri[end] == id {
                    end += 1;
                }
            } else {
                while end < w && depth[end] <= inv_far {
                    end += 1;
                }
            }
            let ts = if valid {
                scene.shade.get(id as usize).copied().unwrap_or(background)
            } else {
                background
            };
            inst[col..end].fill(ts.instance);
            class[col..end].fill(ts.class);
            let span_rgb = rgb_row.as_deref_mut().map(|r| &mut r[col * 3..end * 3]);
            if valid {
                ctx.valid_span(&mut depth[col..end], span_rgb, &ts, dir0, col);
            } else {
                depth[col..end].fill(0.0);
                if let Some(r) = span_rgb {
                    for px in r.chunks_exact_mut(3) {
                        px.copy_from_slice(&BACKGROUND_RGB);
                    }
                }
            }
            col = end;
        }
    }
}

/// Per-frame constants of the shading pass.
struct Ctx<'a> {
    noise: &'a NoiseTable,
    dmin: f32,
    dmax: f32,
    pos: [f32; 3],
    dx: [f32; 3],
}

impl Ctx<'_> {
    /// Depth (and colour) of a span of pixels won by one triangle, starting at column `col0`.
    #[inline(always)]
    fn valid_span(
        &self,
        depth: &mut [f32],
        rgb: Option<&mut [u8]>,
        ts: &TriShade,
        dir0: [f32; 3],
        col0: usize,
    ) {
        let Some(rgb) = rgb else {
            for d in depth.iter_mut() {
                let z = 1.0 / *d;
                *d = if z >= self.dmin && z <= self.dmax { z } else { 0.0 };
            }
            return;
        };
        let mut dc = depth.chunks_exact_mut(LANES);
        let mut rc = rgb.chunks_exact_mut(LANES * 3);
        let mut c = col0;
        for (d, r) in (&mut dc).zip(&mut rc) {
            self.lanes::<LANES>(d, r, ts, dir0, c);
            c += LANES;
        }
        let (d, r) = (dc.into_remainder(), rc.into_remainder());
        for (k, (d, r)) in d.chunks_exact_mut(1).zip(r.chunks_exact_mut(3)).enumerate() {
            self.lanes::<1>(d, r, ts, dir0, c + k);
        }
    }

    /// `N` pixels of one triangle: depth from `1/z`, colour = shade x (1 + noise) x falloff.
    #[inline(always)]
    fn lanes<const N: usize>(
        &self,
        depth: &mut [f32],
        rgb: &mut [u8],
        ts: &TriShade,
        dir0: [f32; 3],
        col0: usize,
    ) {
        let mut k = [1.0f32; N];
        for l in 0..N {
            let z = 1.0 / depth[l];
            depth[l] = if z >= self.dmin && z <= self.dmax { z } else { 0.0 };
            let xf = (col0 + l) as f32;
            let p = [
                self.pos[0] + z * (dir0[0] + xf * self.dx[0]),
                self.pos[1] + z * (dir0[1] + xf * self.dx[1]),
                self.pos[2] + z * (dir0[2] + xf * self.dx[2]),
            ];
            let nz = self.noise.at(p, FINE_PER_M);
            k[l] = (1.0 + ts.noise * nz) * (1.0 - FALLOFF_PER_M * z.min(10.0));
        }
        for (px, &kl) in rgb.chunks_exact_mut(3).zip(&k) {
            px[0] = to_u8(ts.rgb[0] * kl);
            px[1] = to_u8(ts.rgb[1] * kl);
            px[2] = to_u8(ts.rgb[2] * kl);
        }
    }
}
