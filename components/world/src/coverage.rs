//! Ground truth for the evaluation's failure analysis: which floor cells the camera has seen,
//! the clearance around a position and the object nearest to it. Never shown to the agent.

use crate::episodes::box_distance;
use crate::navgrid::NavGrid;
use crate::render::CameraPose;
use crate::scene::Scene;
use th_types::{CameraIntrinsics, ObjectClass};

/// Every `SEEN_STRIDE`-th pixel of a depth frame, in both directions, marks its floor cell: a
/// 640×480 frame casts 19,200 points, enough to cover 5 cm cells to the 5 m range.
pub const SEEN_STRIDE: usize = 4;

/// How far [`clearance_m`] looks for an obstacle, metres; farther reads as this value.
pub const CLEARANCE_SEARCH_M: f32 = 2.0;

/// The floor cells of one grid that depth pixels of the episode's frames landed in.
#[derive(Debug, Clone, Default)]
pub struct SeenFloor {
    seen: Vec<bool>,
    count: usize,
}

impl SeenFloor {
    pub fn new(grid: &NavGrid) -> SeenFloor {
        SeenFloor {
            seen: vec![false; grid.rows * grid.cols],
            count: 0,
        }
    }

    /// Marks the floor cells hit by every [`SEEN_STRIDE`]-th pixel of `depth` (z-depth in
    /// metres, 0 = no return) taken from `cam` with `intr`.
    pub fn mark(&mut self, grid: &NavGrid, cam: &CameraPose, intr: &CameraIntrinsics, depth: &[f32]) {
        let (w, h) = (intr.width as usize, intr.height as usize);
        if depth.len() < w * h || self.seen.len() != grid.rows * grid.cols {
            return;
        }
        let (sy, cy) = cam.yaw.sin_cos();
        let (st, ct) = cam.tilt_deg.to_radians().sin_cos();
        let fwd = [cy * ct, sy * ct];
        let right = [sy, -cy];
        let up = [-cy * st, -sy * st];
        let f = intr.focal_px();
        let (cxp, cyp) = intr.centre_px();
        for v in (0..h).step_by(SEEN_STRIDE) {
            let b = (cyp - v as f32) / f;
            for u in (0..w).step_by(SEEN_STRIDE) {
                let d = depth[v * w + u];
                if !(d.is_finite() && d > 0.0) {
                    continue;
                }
                let a = (u as f32 - cxp) / f;
                let x = cam.position[0] + d * (fwd[0] + a * right[0] + b * up[0]);
                let y = cam.position[1] + d * (fwd[1] + a * right[1] + b * up[1]);
                if let Some(i) = grid.index_of([x, y]) {
                    if grid.floor[i] && !self.seen[i] {
                        self.seen[i] = true;
                        self.count += 1;
                    }
                }
            }
        }
    }

    /// The seen floor area, m².
    pub fn area_m2(&self, grid: &NavGrid) -> f32 {
        self.count as f32 * grid.cfg.cell_m * grid.cfg.cell_m
    }
}

/// The grid's floor area, m².
pub fn floor_area_m2(grid: &NavGrid) -> f32 {
    grid.floor.iter().filter(|&&f| f).count() as f32 * grid.cfg.cell_m * grid.cfg.cell_m
}

/// Distance from `p` to the centre of the nearest obstacle or off-floor cell, metres (at most
/// [`CLEARANCE_SEARCH_M`]; `NaN` when `p` is off the grid).
pub fn clearance_m(grid: &NavGrid, p: [f32; 2]) -> f32 {
    let Some((r0, c0)) = grid.cell_of(p) else {
        return f32::NAN;
    };
    let cell = grid.cfg.cell_m.max(1e-3);
    let reach = (CLEARANCE_SEARCH_M / cell).ceil() as i64;
    let mut best = CLEARANCE_SEARCH_M;
    for dr in -reach..=reach {
        for dc in -reach..=reach {
            let (r, c) = (r0 as i64 + dr, c0 as i64 + dc);
            let blocked = if r < 0 || c < 0 || r >= grid.rows as i64 || c >= grid.cols as i64 {
                true
            } else {
                let i = r as usize * grid.cols + c as usize;
                grid.obstacle[i] || !grid.floor[i]
            };
            if blocked {
                let q = [
                    grid.origin[0] + (c as f32 + 0.5) * cell,
                    grid.origin[1] + (r as f32 + 0.5) * cell,
                ];
                let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                best = best.min(d);
            }
        }
    }
    best
}

/// Whether a class is an object one could stop at (not structure: walls, floor, door frames,
/// rugs, steps).
fn is_object(c: ObjectClass) -> bool {
    !matches!(
        c,
        ObjectClass::None
            | ObjectClass::Wall
            | ObjectClass::Floor
            | ObjectClass::Ceiling
            | ObjectClass::DoorFrame
            | ObjectClass::Rug
            | ObjectClass::Step
    )
}

/// The object whose box is nearest `p` (horizontally), with that distance.
pub fn nearest_object(scene: &Scene, p: [f32; 2]) -> Option<(ObjectClass, f32)> {
    scene
        .instances
        .iter()
        .filter(|i| is_object(i.class))
        .map(|i| (i.class, box_distance(i, p)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}
