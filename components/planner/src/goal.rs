//! The goal region of a [`LongTermGoal`] in the planning window: the goal cells (a point or a
//! mask) dilated by a disk (released L3MVN `agents/sem_exp.py`: `binary_dilation(goal, disk(10))`, 50 cm).
//!
//! Point goals (frontier, collision centroid, free exploration, random) get
//! `point_goal_dilation_cells` (the released code dilates every goal map with the same disk(10));
//! a point outside the planning window is first moved onto the nearest window cell, so the agent
//! heads towards it (the released code clamps its goals into the local map the same way). Mask
//! goals (objects) get `object_goal_dilation_cells`; mask cells outside the window are dropped.

use th_types::{LongTermGoal, MapGeometry, WINDOW_CELLS, WINDOW_SIZE};

use crate::config::PlannerConfig;
use crate::error::PlannerError;
use crate::grid::{dilate, disk_spans, DilateScratch};
use crate::traversible::PlanWindow;

/// Builds the goal region; keeps its buffers between steps.
#[derive(Debug, Default, Clone)]
pub struct GoalRegion {
    seed: Vec<u8>,
    /// 1 = goal cell (after dilation), planning-window layout.
    pub grid: Vec<u8>,
    /// The goal cells as (row, col) of the planning window.
    pub cells: Vec<(usize, usize)>,
    /// Whether the point goal had to be moved onto the window border.
    pub clamped: bool,
    scratch: DilateScratch,
}

impl GoalRegion {
    /// Fills the region for `goal` in `win`. Errors: a point outside the global map, a malformed
    /// mask, or no goal cell inside the window.
    pub fn build(
        &mut self,
        goal: &LongTermGoal,
        geometry: &MapGeometry,
        win: &PlanWindow,
        cfg: &PlannerConfig,
    ) -> Result<(), PlannerError> {
        let n = win.cells();
        self.seed.clear();
        self.seed.resize(n, 0);
        self.clamped = false;
        let mut any = false;
        let radius = if goal.has_mask != 0 {
            let size = goal.mask_size as usize;
            if size == 0 || size > WINDOW_SIZE {
                return Err(PlannerError::BadMapView(format!(
                    "goal mask_size {size} is outside 1..={WINDOW_SIZE}"
                )));
            }
            for (w, &word) in goal.mask.iter().enumerate() {
                let mut bits = word;
                while bits != 0 {
                    let b = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let i = w * 64 + b;
                    if i >= size * size || i >= WINDOW_CELLS {
                        break;
                    }
                    let row = goal.mask_origin_row as i64 + (i / size) as i64;
                    let col = goal.mask_origin_col as i64 + (i % size) as i64;
                    if let Some((r, c)) = win.to_local(row, col) {
                        self.seed[r * win.cols + c] = 1;
                        any = true;
                    }
                }
            }
            cfg.object_goal_dilation_cells
        } else {
            let (row, col) = (goal.row, goal.col);
            if row < 0 || col < 0 || row as u32 >= geometry.rows || col as u32 >= geometry.cols {
                return Err(PlannerError::GoalOutsideMap {
                    row,
                    col,
                    rows: geometry.rows,
                    cols: geometry.cols,
                });
            }
            let (r, c) = win.clamp_local(row as i64, col as i64);
            self.clamped = win.to_local(row as i64, col as i64).is_none();
            self.seed[r * win.cols + c] = 1;
            any = true;
            cfg.point_goal_dilation_cells
        };
        if !any {
            return Err(PlannerError::EmptyGoal);
        }
        self.grid.clear();
        self.grid.resize(n, 0);
        dilate(
            &self.seed,
            win.rows,
            win.cols,
            &disk_spans(radius),
            &mut self.grid,
            &mut self.scratch,
        );
        self.cells.clear();
        for (i, &g) in self.grid.iter().enumerate() {
            if g != 0 {
                self.cells.push((i / win.cols, i % win.cols));
            }
        }
        Ok(())
    }

    /// Whether a window cell belongs to the goal region.
    pub fn contains(&self, win: &PlanWindow, r: usize, c: usize) -> bool {
        r < win.rows && c < win.cols && self.grid[r * win.cols + c] != 0
    }
}
