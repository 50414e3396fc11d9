//! The traversible map of the planning window (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`):
//! `trav = not dilate(obstacle, disk(r))`, minus collision-map cells, plus the driven path
//! (dilated) and the agent's own cells, which are always free.

use th_types::map_view::{MAP_BIT_OBSTACLE, MAP_BIT_PAST};
use th_types::MapView;

use crate::config::PlannerConfig;
use crate::grid::{dilate, disk_spans, square_spans, DilateScratch, GlobalGrid};

/// The planning window: a rectangle of the map view, in global-map cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlanWindow {
    /// Global cell of the window's (0, 0).
    pub row0: i64,
    pub col0: i64,
    pub rows: usize,
    pub cols: usize,
}

impl PlanWindow {
    /// A square of `side` cells centred on the agent cell, shifted to lie inside the view window
    /// (and cut to it when the view is smaller).
    pub fn around(view: &MapView, agent_row: i64, agent_col: i64, side: usize) -> PlanWindow {
        let size = view.size as usize;
        let side = side.min(size);
        let place = |agent: i64, origin: i64| -> i64 {
            let lo = origin;
            let hi = origin + (size - side) as i64;
            (agent - (side / 2) as i64).clamp(lo, hi)
        };
        PlanWindow {
            row0: place(agent_row, view.origin_row as i64),
            col0: place(agent_col, view.origin_col as i64),
            rows: side,
            cols: side,
        }
    }

    /// The whole map view.
    pub fn whole(view: &MapView) -> PlanWindow {
        PlanWindow {
            row0: view.origin_row as i64,
            col0: view.origin_col as i64,
            rows: view.size as usize,
            cols: view.size as usize,
        }
    }

    /// Window cell of a global cell, if inside.
    pub fn to_local(&self, row: i64, col: i64) -> Option<(usize, usize)> {
        let (r, c) = (row - self.row0, col - self.col0);
        if r >= 0 && c >= 0 && (r as usize) < self.rows && (c as usize) < self.cols {
            Some((r as usize, c as usize))
        } else {
            None
        }
    }

    /// The window cell nearest to a global cell (clamped onto the border when outside).
    pub fn clamp_local(&self, row: i64, col: i64) -> (usize, usize) {
        let r = (row - self.row0).clamp(0, self.rows as i64 - 1);
        let c = (col - self.col0).clamp(0, self.cols as i64 - 1);
        (r as usize, c as usize)
    }

    pub fn cells(&self) -> usize {
        self.rows * self.cols
    }
}

/// Builds traversible maps; keeps its buffers between steps.
#[derive(Debug, Default, Clone)]
pub struct TraversibleBuilder {
    obstacle: Vec<u8>,
    blocked: Vec<u8>,
    past: Vec<u8>,
    scratch: DilateScratch,
    disk: Vec<u32>,
    disk_radius: Option<u32>,
}

impl TraversibleBuilder {
    /// Writes the traversible map of `win` into `trav` (row-major, 1 = traversible).
    /// `agent` is the agent's window cell, if inside.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        &mut self,
        view: &MapView,
        win: &PlanWindow,
        collision: &GlobalGrid,
        visited: &GlobalGrid,
        agent: Option<(usize, usize)>,
        cfg: &PlannerConfig,
        trav: &mut Vec<u8>,
    ) {
        let (rows, cols) = (win.rows, win.cols);
        let n = rows * cols;
        if self.disk_radius != Some(cfg.obstacle_dilation_cells) {
            self.disk = disk_spans(cfg.obstacle_dilation_cells);
            self.disk_radius = Some(cfg.obstacle_dilation_cells);
        }
        self.obstacle.clear();
        self.obstacle.resize(n, 0);
        self.past.clear();
        self.past.resize(n, 0);
        let size = view.size as usize;
        let cells = view.cells_slice();
        let mut any_past = false;
        for r in 0..rows {
            let vr = (win.row0 - view.origin_row as i64) as usize + r;
            let vc = (win.col0 - view.origin_col as i64) as usize;
            let src = &cells[vr * size + vc..vr * size + vc + cols];
            let obs = &mut self.obstacle[r * cols..(r + 1) * cols];
            let past = &mut self.past[r * cols..(r + 1) * cols];
            for ((o, p), &bits) in obs.iter_mut().zip(past.iter_mut()).zip(src) {
                *o = (bits & MAP_BIT_OBSTACLE != 0) as u8;
                *p = (bits & MAP_BIT_PAST != 0) as u8;
                any_past |= *p != 0;
            }
        }
        // trav = not (obstacles dilated by the agent radius)   (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`)
        self.blocked.clear();
        self.blocked.resize(n, 0);
        dilate(
            &self.obstacle,
            rows,
            cols,
            &self.disk,
            &mut self.blocked,
            &mut self.scratch,
        );
        trav.clear();
        trav.extend(self.blocked.iter().map(|&b| 1 - b));
        // trav[collision_map == 1] = 0
        for r in 0..rows {
            if let Some((off, span)) = collision.row_span(win.row0 + r as i64, win.col0, cols) {
                for (k, &v) in span.iter().enumerate() {
                    if v != 0 {
                        trav[r * cols + off + k] = 0;
                    }
                }
            }
        }
        // trav[dilate(visited, 3x3) == 1] = 1: the driven path is always free.
        if any_past {
            self.blocked.fill(0);
            let spans = square_spans(cfg.visited_dilation_cells);
            dilate(
                &self.past,
                rows,
                cols,
                &spans,
                &mut self.blocked,
                &mut self.scratch,
            );
            for (t, &p) in trav.iter_mut().zip(&self.blocked) {
                *t |= p;
            }
        }
        for r in 0..rows {
            if let Some((off, span)) = visited.row_span(win.row0 + r as i64, win.col0, cols) {
                for (k, &v) in span.iter().enumerate() {
                    if v != 0 {
                        trav[r * cols + off + k] = 1;
                    }
                }
            }
        }
        // trav[agent 3x3] = 1
        if let Some((ar, ac)) = agent {
            let h = cfg.agent_free_cells as usize;
            for r in ar.saturating_sub(h)..=(ar + h).min(rows - 1) {
                for c in ac.saturating_sub(h)..=(ac + h).min(cols - 1) {
                    trav[r * cols + c] = 1;
                }
            }
        }
    }
}
