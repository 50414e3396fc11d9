//! Export of the agent-centred [`MapView`] window (bit sets + frontiers) for the policy and planner.

use crate::map::SemanticMap;
use crate::MappingError;
use th_types::{Frontier, MapView, WINDOW_SIZE};

/// The agent-centred square window: `(origin_row, origin_col, size)` in global cells.
///
/// The window is `min(WINDOW_SIZE, rows, cols)` cells wide, centred on the agent and clamped
/// inside the map, like the released local map boundaries (L3MVN `main_llm_zeroshot.py` lines 638-677).
pub fn window_for(rows: usize, cols: usize, agent: (i32, i32)) -> (usize, usize, usize) {
    let size = WINDOW_SIZE.min(rows).min(cols);
    let half = (size / 2) as i64;
    let r0 = (agent.0 as i64 - half).clamp(0, (rows - size) as i64) as usize;
    let c0 = (agent.1 as i64 - half).clamp(0, (cols - size) as i64) as usize;
    (r0, c0, size)
}

impl SemanticMap {
    /// The current agent-centred window `(origin_row, origin_col, size)`.
    pub fn window(&self) -> (usize, usize, usize) {
        window_for(self.rows(), self.cols(), self.agent_cell)
    }

    /// Fills `view` with the agent-centred window of bit sets, the agent pose and cell, the
    /// geometry and the given frontiers (best first; more than `MAX_FRONTIERS` is an error).
    pub fn write_view(&self, view: &mut MapView, frontiers: &[Frontier]) -> Result<(), MappingError> {
        let (r0, c0, size) = self.window();
        view.episode = self.episode;
        view.step = self.step;
        view.size = size as u32;
        view.origin_row = r0 as i32;
        view.origin_col = c0 as i32;
        view.geometry = self.geom;
        view.agent = self.agent;
        view.agent_row = self.agent_cell.0;
        view.agent_col = self.agent_cell.1;
        view.tilt_deg = self.tilt_deg;
        view.num_frontiers = 0;
        for f in frontiers {
            view.push_frontier(*f)?;
        }
        for wr in 0..size {
            let src = self.bits.row(r0 + wr);
            let dst = &mut view.cells[wr * size..(wr + 1) * size];
            for (d, s) in dst.iter_mut().zip(src.iter().skip(c0)) {
                *d = *s;
            }
        }
        Ok(())
    }
}
