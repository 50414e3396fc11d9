//! Collision map (released L3MVN `agents/sem_exp.py`): when a FORWARD moved less than the collision threshold,
//! a block of cells ahead of where the agent stood is marked blocked for the rest of the episode.
//! Repeated collisions without any motion widen the block (and make it longer and closer).

use th_types::{MapGeometry, Pose};

use crate::config::PlannerConfig;
use crate::grid::GlobalGrid;

/// The stamp state of one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CollisionTracker {
    /// Width of the next stamp, cells (L3MVN `col_width`).
    pub col_width: u32,
    /// Stamps so far this episode (L3MVN `collision_n`).
    pub stamps: u32,
}

impl Default for CollisionTracker {
    fn default() -> Self {
        CollisionTracker {
            col_width: 1,
            stamps: 0,
        }
    }
}

impl CollisionTracker {
    pub fn reset(&mut self) {
        *self = CollisionTracker::default();
    }

    /// Checks the outcome of a FORWARD from `prev` to `cur` and stamps `map` on a collision.
    /// Returns whether a collision was stamped. Non-finite poses are ignored.
    pub fn check(
        &mut self,
        prev: &Pose,
        cur: &Pose,
        geometry: &MapGeometry,
        map: &mut GlobalGrid,
        cfg: &PlannerConfig,
    ) -> bool {
        if !prev.is_finite() || !cur.is_finite() {
            return false;
        }
        let (dx, dy) = (cur.x - prev.x, cur.y - prev.y);
        let (mut length, mut buf) = (cfg.collision_length_cells, cfg.collision_buffer_cells);
        if dx.abs() < cfg.collision_still_m && dy.abs() < cfg.collision_still_m {
            // Still: col_width += 2; at 7 -> length 4, buf 3; cap 5 (released L3MVN `agents/sem_exp.py`).
            self.col_width += cfg.collision_width_step;
            if self.col_width == cfg.collision_width_max + cfg.collision_width_step {
                length = cfg.collision_long_length_cells;
                buf = cfg.collision_long_buffer_cells;
            }
            self.col_width = self.col_width.min(cfg.collision_width_max);
        } else {
            self.col_width = 1;
        }
        if (dx * dx + dy * dy).sqrt() >= cfg.collision_threshold_m {
            return false;
        }
        let width = self.col_width as i64;
        let res = geometry.resolution_m;
        let (s, c) = prev.yaw.sin_cos();
        for i in 0..length as i64 {
            for j in 0..width {
                // Ahead by (i + buf) cells, across by (j - width/2) cells to the right.
                let fwd = (i + buf as i64) as f32;
                let side = (j - width / 2) as f32;
                let wx = prev.x + res * (fwd * c + side * s);
                let wy = prev.y + res * (fwd * s - side * c);
                if let Some((r, col)) = geometry.to_cell(wx, wy) {
                    map.set(r as i64, col as i64);
                }
            }
        }
        self.stamps += 1;
        true
    }
}
