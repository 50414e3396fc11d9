//! Location channels of the semantic map: current location (reset each step) and past
//! locations (the walked path), paper §III-B-1 channels 3 and 4.

use crate::map::SemanticMap;
use th_types::map_view::{MAP_BIT_CURRENT, MAP_BIT_PAST};

impl SemanticMap {
    /// Current location: reset and re-stamped every step; past locations: stamped along the
    /// segment from the previous cell (5x5 stamps: released L3MVN `main_llm_zeroshot.py` lines
    /// 230-257 and 611-615).
    pub(crate) fn stamp_locations(&mut self) {
        if let Some(b) = self.last_stamp.take() {
            for r in b[0]..=b[1] {
                for c in b[2]..=b[3] {
                    self.bits[(r, c)] &= !MAP_BIT_CURRENT;
                }
            }
        }
        let rad = self.cfg.location_stamp_radius_cells as i64;
        let (ar, ac) = (self.agent_cell.0 as i64, self.agent_cell.1 as i64);
        let (rows, cols) = (self.bits.nrows() as i64, self.bits.ncols() as i64);
        let clip = |r: i64, c: i64| -> Option<[usize; 4]> {
            let b = [
                (r - rad).max(0),
                (r + rad).min(rows - 1),
                (c - rad).max(0),
                (c + rad).min(cols - 1),
            ];
            (b[0] <= b[1] && b[2] <= b[3]).then_some([
                b[0] as usize,
                b[1] as usize,
                b[2] as usize,
                b[3] as usize,
            ])
        };
        let (pr, pc) = self.last_cell.map_or((ar, ac), |(r, c)| (r as i64, c as i64));
        let steps = (ar - pr).abs().max((ac - pc).abs()).clamp(0, 4096);
        for s in 0..=steps {
            let t = if steps == 0 { 1.0 } else { s as f64 / steps as f64 };
            let r = (pr as f64 + t * (ar - pr) as f64).round() as i64;
            let c = (pc as f64 + t * (ac - pc) as f64).round() as i64;
            if let Some(b) = clip(r, c) {
                for rr in b[0]..=b[1] {
                    for cc in b[2]..=b[3] {
                        self.bits[(rr, cc)] |= MAP_BIT_PAST;
                    }
                }
            }
        }
        if let Some(b) = clip(ar, ac) {
            for rr in b[0]..=b[1] {
                for cc in b[2]..=b[3] {
                    self.bits[(rr, cc)] |= MAP_BIT_CURRENT;
                }
            }
            self.last_stamp = Some(b);
        }
        self.last_cell = Some(self.agent_cell);
    }
}
