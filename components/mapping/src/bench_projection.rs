//! `trihelper bench map`'s projection A/B: the map update's factorized point projection
//! ([`Bands::project`], two multiply-adds per pixel on per-row and per-column factors) against
//! the textbook form, a nalgebra `IsometryMatrix3` applied to every back-projected pixel. Both
//! write the same per-pixel cell and height bands, both get the AVX2 build where the CPU has it.

use crate::projection::{Bands, BAND_OBSTACLE, BAND_SEMANTIC, NO_CELL};
use crate::MappingConfig;
use nalgebra::{IsometryMatrix3, Point3, Rotation2, Rotation3, Translation3, Vector2, Vector3};
use th_types::clock::thread_cpu_ms;
use th_types::Observation;

/// One frame projected both ways.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionAb {
    /// Thread CPU ms of the factorized projection (the map update's).
    pub factorized_ms: f64,
    /// Thread CPU ms of the per-pixel isometry.
    pub isometry_ms: f64,
    /// Pixels whose cell both forms agree on, and the pixels either puts in the scratch square.
    pub agree: usize,
    pub inside: usize,
}

/// Per-frame set-up shared by both forms: the scratch square around the agent and the bands.
struct Setup {
    bands: Bands,
    /// Left (per column) and up (per row) of the ray per metre of depth.
    kl: Vec<f32>,
    ka: Vec<f32>,
    res: f32,
}

fn setup(obs: &Observation, cfg: &MappingConfig) -> Setup {
    let cam = obs.camera;
    let (w, h) = (obs.width(), obs.height());
    let f = cam.focal_px();
    let (cx, cy) = cam.centre_px();
    let dmin = cam.min_depth_m;
    let dmax = dmin + cfg.depth_saturation_fraction * (cam.max_depth_m - dmin);
    let cam_h = cam.camera_height_m;
    let kl: Vec<f32> = (0..w).map(|u| -(u as f32 - cx) / f).collect();
    let ka: Vec<f32> = (0..h).map(|v| (cy - v as f32) / f).collect();
    let reach = (1.0 + (cx / f).powi(2) + (cy / f).powi(2)).sqrt() * 1.5;
    let radius = (dmax * reach / cfg.resolution_m).ceil() as u32 + 3;
    let side = 2 * radius + 1;
    let mid = radius as f32 + 0.5;
    let bands = Bands {
        dmin,
        dmax,
        cam_h,
        exp: (cfg.explored_min_height_m, cfg.explored_max_height_m),
        obst: (cfg.obstacle_min_height_m, cam_h + cfg.obstacle_max_above_camera_m),
        sem: (cfg.semantic_min_height_m, cam_h + cfg.semantic_max_above_camera_m),
        side,
        side_f: side as f32,
        agent: (mid, mid),
    };
    Setup {
        bands,
        kl,
        ka,
        res: cfg.resolution_m,
    }
}

/// Projects `obs`'s depth both ways (full resolution) and times each once; `isometry_first`
/// swaps the order (the bench alternates it, so that neither form gets the warmer cache).
pub fn compare(obs: &Observation, cfg: &MappingConfig, isometry_first: bool) -> ProjectionAb {
    let s = setup(obs, cfg);
    let n = obs.width() * obs.height();
    let (mut cell_a, mut band_a) = (vec![NO_CELL; n], vec![0u8; n]);
    let (mut cell_b, mut band_b) = (vec![NO_CELL; n], vec![0u8; n]);
    let (mut factorized_ms, mut isometry_ms) = (0.0, 0.0);
    for form in if isometry_first { [1, 0] } else { [0, 1] } {
        let c = thread_cpu_ms();
        if form == 0 {
            factorized(obs, &s, &mut cell_a, &mut band_a);
            factorized_ms = thread_cpu_ms() - c;
        } else {
            isometry(obs, &s, &mut cell_b, &mut band_b);
            isometry_ms = thread_cpu_ms() - c;
        }
    }
    let inside = cell_a
        .iter()
        .zip(&cell_b)
        .filter(|(a, b)| **a != NO_CELL || **b != NO_CELL)
        .count();
    let agree = cell_a
        .iter()
        .zip(&cell_b)
        .filter(|(a, b)| (**a != NO_CELL || **b != NO_CELL) && a == b)
        .count();
    ProjectionAb {
        factorized_ms,
        isometry_ms,
        agree,
        inside,
    }
}

/// Each image row with its cells, bands and up factor.
fn rows<'a>(
    obs: &'a Observation,
    s: &'a Setup,
    cell: &'a mut [u32],
    band: &'a mut [u8],
) -> impl Iterator<Item = (&'a [f32], &'a mut [u32], &'a mut [u8], f32)> {
    let w = obs.width();
    let rows = obs
        .depth_slice()
        .chunks_exact(w)
        .zip(cell.chunks_exact_mut(w))
        .zip(band.chunks_exact_mut(w));
    rows.zip(&s.ka).map(|(((d, c), b), &a)| (d, c, b, a))
}

/// The map update's form: the tilt and yaw rotate per-row and per-column factors.
fn factorized(obs: &Observation, s: &Setup, cell: &mut [u32], band: &mut [u8]) {
    let inv_res = 1.0 / s.res;
    let pitch = Rotation2::new(obs.tilt_deg.to_radians());
    let yaw = Rotation2::new(obs.pose.yaw);
    let (row_l, col_l): (Vec<f32>, Vec<f32>) =
        s.kl.iter()
            .map(|&kl| {
                let xy = yaw * Vector2::new(0.0, kl);
                (xy.y * inv_res, xy.x * inv_res)
            })
            .unzip();
    let mut hit = [u32::MAX, 0, u32::MAX, 0];
    for (depth, cell, band, a) in rows(obs, s, cell, band) {
        let fu = pitch * Vector2::new(1.0, a);
        let xy = yaw * Vector2::new(fu.x, 0.0);
        let k = (xy.y * inv_res, xy.x * inv_res, fu.y);
        s.bands
            .project(depth, (&row_l, &col_l), k, (cell, band), &mut hit);
    }
}

/// The textbook form: every pixel back-projected to a point and moved by the camera's pose.
fn isometry(obs: &Observation, s: &Setup, cell: &mut [u32], band: &mut [u8]) {
    let (tilt, yaw) = (obs.tilt_deg.to_radians(), obs.pose.yaw);
    // Agent axes (forward, left, up): yaw about up after the pitch (a negative turn about left).
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), -tilt);
    let b = &s.bands;
    let origin = Translation3::new(b.agent.1 * s.res, b.agent.0 * s.res, b.cam_h);
    let pose = IsometryMatrix3::from_parts(origin, rot);
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { isometry_avx2(obs, s, &pose, cell, band) };
    }
    isometry_body(obs, s, &pose, cell, band)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn isometry_avx2(
    obs: &Observation,
    s: &Setup,
    pose: &IsometryMatrix3<f32>,
    cell: &mut [u32],
    band: &mut [u8],
) {
    isometry_body(obs, s, pose, cell, band)
}

/// Writes what [`Bands::project`] writes (cells, bands, hit box, counts), so both do the same work.
#[inline(always)]
fn isometry_body(
    obs: &Observation,
    s: &Setup,
    pose: &IsometryMatrix3<f32>,
    cell: &mut [u32],
    band: &mut [u8],
) {
    let b = &s.bands;
    let inv_res = 1.0 / s.res;
    let side = b.side as i32;
    let (mut valid, mut in_band) = (0u32, 0u32);
    let (mut r0, mut r1, mut c0, mut c1) = (i32::MAX, -1i32, i32::MAX, -1i32);
    for (depth, cell, band, a) in rows(obs, s, cell, band) {
        for (((&d, &kl), cell), band) in depth.iter().zip(&s.kl).zip(cell.iter_mut()).zip(band.iter_mut()) {
            let p = pose * Point3::new(d, d * kl, d * a);
            let ok = d >= b.dmin && d < b.dmax;
            let inb = ok && p.z >= b.exp.0 && p.z < b.exp.1;
            let (rr, cc) = (p.y * inv_res, p.x * inv_res);
            let inside = inb && rr >= 0.0 && cc >= 0.0 && rr < b.side_f && cc < b.side_f;
            let (ri, ci) = (rr as i32, cc as i32);
            *cell = if inside {
                ri.wrapping_mul(side).wrapping_add(ci) as u32
            } else {
                NO_CELL
            };
            let ob = p.z >= b.obst.0 && p.z < b.obst.1;
            let se = p.z >= b.sem.0 && p.z < b.sem.1;
            *band = ((ob as u8) * BAND_OBSTACLE) | ((se as u8) * BAND_SEMANTIC);
            valid += ok as u32;
            in_band += inb as u32;
            r0 = r0.min(if inside { ri } else { i32::MAX });
            r1 = r1.max(if inside { ri } else { -1 });
            c0 = c0.min(if inside { ci } else { i32::MAX });
            c1 = c1.max(if inside { ci } else { -1 });
        }
    }
    std::hint::black_box((valid, in_band, [r0, r1, c0, c1]));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{apartment_trajectory, SynthScene};
    use th_types::{CameraIntrinsics, Segmentation};

    #[test]
    fn both_forms_put_nearly_every_pixel_in_the_same_cell() {
        let cam = CameraIntrinsics {
            width: 160,
            height: 120,
            ..CameraIntrinsics::default()
        };
        let scene = SynthScene::apartment();
        let (mut obs, mut seg) = (Observation::new_boxed(), Segmentation::new_boxed());
        for (pose, tilt) in apartment_trajectory(6) {
            scene.render(&cam, pose, tilt, &mut obs, &mut seg).unwrap();
            let ab = compare(&obs, &MappingConfig::default(), obs.step % 2 == 1);
            assert!(ab.inside > 1000, "{ab:?}");
            // Cells differ only where a point falls on a cell edge within rounding.
            assert!(ab.agree as f64 >= 0.99 * ab.inside as f64, "{ab:?}");
        }
    }
}
