//! The renderer's copy of a scene: triangles de-indexed, sorted into xy bins with a bounding box
//! per bin, and a pre-lit colour per triangle.

use crate::mesh::SceneMesh;

/// Bin edge length, metres (grown for very large scenes so the grid stays <= `MAX_BINS_SIDE`²).
const BIN_SIZE_M: f32 = 1.0;
const MAX_BINS_SIDE: usize = 256;
/// Direction towards the (directional) light used for the pre-lit colours.
const LIGHT_DIR: [f32; 3] = [0.35, 0.55, 0.76];
/// Ambient share of the shading; the rest is Lambert `|n·l|`.
const AMBIENT: f32 = 0.45;

/// Relative strength of the per-triangle tint (times the material's noise).
const TINT: f32 = 0.15;

fn noise_amp(mesh: &SceneMesh, material: u16) -> f32 {
    let n = mesh
        .materials
        .get(material as usize)
        .map(|m| m.noise)
        .unwrap_or(0.0);
    if n.is_finite() {
        n.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// A hash of the triangle index in [-1, 1).
fn tri_hash(i: u32) -> f32 {
    let mut h = i.wrapping_mul(0x9E37_79B9) ^ 0x85EB_CA6B;
    h ^= h >> 16;
    h = h.wrapping_mul(0x7FEB_352D);
    h ^= h >> 15;
    (h >> 24) as f32 * (2.0 / 256.0) - 1.0
}

/// A run of triangles with the box that contains them all.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bin {
    pub start: u32,
    pub end: u32,
    pub min: [f32; 3],
    pub max: [f32; 3],
}

/// Triangles in bin order (structure of arrays).
#[derive(Debug, Clone, Default)]
pub(crate) struct Binned {
    /// Three world-frame vertices per triangle.
    pub verts: Vec<[[f32; 3]; 3]>,
    /// Face normal (unnormalised, counter-clockwise winding) and `n·v0`.
    pub plane: Vec<[f32; 4]>,
    /// What the shading pass needs per triangle.
    pub shade: Vec<TriShade>,
    pub bins: Vec<Bin>,
}

/// Per-triangle data of the shading pass, packed for one load per pixel.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct TriShade {
    /// Pre-lit colour (albedo × shading, 0..255).
    pub rgb: [f32; 3],
    /// Texture-noise amplitude as a colour factor (half the material's `noise`).
    pub noise: f32,
    pub instance: u16,
    pub class: u8,
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl Binned {
    pub fn len(&self) -> usize {
        self.verts.len()
    }

    pub fn build(mesh: &SceneMesh) -> Binned {
        // Keep valid, non-degenerate triangles.
        let mut kept: Vec<(usize, [[f32; 3]; 3])> = Vec::with_capacity(mesh.triangles.len());
        for (i, t) in mesh.triangles.iter().enumerate() {
            let Some(v) = fetch(mesh, t.idx) else { continue };
            let n = cross(sub(v[1], v[0]), sub(v[2], v[0]));
            if n.iter().all(|c| c.abs() < 1e-12) {
                continue;
            }
            kept.push((i, v));
        }
        if kept.is_empty() {
            return Binned::default();
        }
        let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
        for (_, v) in &kept {
            for p in v {
                for a in 0..2 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let size = BIN_SIZE_M.max(extent / MAX_BINS_SIDE as f32);
        let nx = (((hi[0] - lo[0]) / size) as usize + 1).min(MAX_BINS_SIDE);
        let ny = (((hi[1] - lo[1]) / size) as usize + 1).min(MAX_BINS_SIDE);
        let cell = |v: &[[f32; 3]; 3]| -> usize {
            let c = |a: usize, n: usize| {
                let m = (v[0][a] + v[1][a] + v[2][a]) / 3.0;
                (((m - lo[a]) / size).max(0.0) as usize).min(n - 1)
            };
            c(1, ny) * nx + c(0, nx)
        };
        kept.sort_by_key(|(i, v)| (cell(v), *i));

        let mut out = Binned::default();
        let mut current = usize::MAX;
        for (i, v) in kept {
            let c = cell(&v);
            if c != current {
                current = c;
                let at = out.verts.len() as u32;
                out.bins.push(Bin {
                    start: at,
                    end: at,
                    min: [f32::MAX; 3],
                    max: [f32::MIN; 3],
                });
            }
            if let Some(bin) = out.bins.last_mut() {
                bin.end += 1;
                for p in &v {
                    for ((lo, hi), &c) in bin.min.iter_mut().zip(bin.max.iter_mut()).zip(p) {
                        *lo = lo.min(c);
                        *hi = hi.max(c);
                    }
                }
            }
            let t = &mesh.triangles[i];
            let n = cross(sub(v[1], v[0]), sub(v[2], v[0]));
            let w = n[0] * v[0][0] + n[1] * v[0][1] + n[2] * v[0][2];
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let l = {
                let ll = (LIGHT_DIR[0].powi(2) + LIGHT_DIR[1].powi(2) + LIGHT_DIR[2].powi(2)).sqrt();
                (n[0] * LIGHT_DIR[0] + n[1] * LIGHT_DIR[1] + n[2] * LIGHT_DIR[2]) / (len * ll)
            };
            // Per-triangle tint of ±noise·TINT: coarse variation at no per-pixel cost.
            let tint = 1.0 + TINT * noise_amp(mesh, t.material) * tri_hash(i as u32);
            let shade = (AMBIENT + (1.0 - AMBIENT) * l.abs()) * tint;
            let albedo = mesh
                .materials
                .get(t.material as usize)
                .map(|m| m.albedo)
                .unwrap_or([128, 128, 128]);
            let noise = noise_amp(mesh, t.material);
            out.verts.push(v);
            out.plane.push([n[0], n[1], n[2], w]);
            out.shade.push(TriShade {
                rgb: [
                    albedo[0] as f32 * shade,
                    albedo[1] as f32 * shade,
                    albedo[2] as f32 * shade,
                ],
                noise: 0.5 * noise,
                instance: t.instance,
                class: t.class,
            });
        }
        out
    }
}

/// The three vertices of a triangle, or `None` if an index is out of range or a vertex is not finite.
fn fetch(mesh: &SceneMesh, idx: [u32; 3]) -> Option<[[f32; 3]; 3]> {
    let mut v = [[0.0f32; 3]; 3];
    for (k, &i) in idx.iter().enumerate() {
        let p = *mesh.vertices.get(i as usize)?;
        if !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        v[k] = p;
    }
    Some(v)
}
