//! The long-term goal the global policy hands to the local planner.

use crate::map_view::WINDOW_CELLS;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Why this goal was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum GoalKind {
    /// No goal yet: the planner turns in place to look around.
    None = 0,
    /// A frontier chosen by the language scorer (F_LLM) or by a baseline rule.
    Frontier = 1,
    /// Centroid of G_max (Collision Helper, paper Eq. 4).
    CollisionCentroid = 2,
    /// Free exploration while the LLM sleeps (Exploration Helper).
    FreeExplore = 3,
    /// A verified (or unverified, without the helper) target object: reaching it means stop.
    Target = 4,
    /// A recorded false target, used after detection_threshold steps.
    FalseTarget = 5,
    /// A random point (random-walk baseline, or no frontier left).
    Random = 6,
    /// An undecided target object to look at again from closer (the active second look,
    /// docs/detection.md): the planner walks towards it and never stops there.
    Verify = 7,
}

impl GoalKind {
    pub fn from_u8(v: u8) -> Option<GoalKind> {
        Some(match v {
            0 => GoalKind::None,
            1 => GoalKind::Frontier,
            2 => GoalKind::CollisionCentroid,
            3 => GoalKind::FreeExplore,
            4 => GoalKind::Target,
            5 => GoalKind::FalseTarget,
            6 => GoalKind::Random,
            7 => GoalKind::Verify,
            _ => return None,
        })
    }

    /// Whether the planner should call STOP when it reaches this goal.
    pub fn stops_on_arrival(self) -> bool {
        matches!(self, GoalKind::Target | GoalKind::FalseTarget)
    }
}

/// A long-term goal: one cell, or a region (bit mask over a map window).
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::LongTermGoal.v1")]
pub struct LongTermGoal {
    pub episode: u64,
    /// Step at which the policy decided this goal.
    pub step: u32,
    /// [`GoalKind`] as u8.
    pub kind: u8,
    /// 1 when `mask` holds the goal region; otherwise the goal is the cell (row, col).
    pub has_mask: u8,
    pub _pad: [u8; 2],
    /// Goal cell in global-map coordinates.
    pub row: i32,
    pub col: i32,
    /// Window the mask refers to: global cell of its (0, 0) and its side.
    pub mask_origin_row: i32,
    pub mask_origin_col: i32,
    pub mask_size: u32,
    pub _pad2: u32,
    /// Bit `i` of word `i / 64` = window cell `i` (row-major) is part of the goal.
    pub mask: [u64; WINDOW_CELLS / 64],
}

impl LongTermGoal {
    pub fn new_boxed() -> Box<LongTermGoal> {
        bytemuck::zeroed_box()
    }

    /// The goal's kind, or an error for a byte that names none.
    pub fn kind(&self) -> Result<GoalKind, crate::BadEnum> {
        GoalKind::from_u8(self.kind).ok_or(crate::BadEnum {
            field: "LongTermGoal.kind",
            what: "goal kind (0 none .. 6 random)",
            value: self.kind,
        })
    }

    /// Sets a single-cell goal.
    pub fn set_point(&mut self, kind: GoalKind, row: i32, col: i32) {
        self.kind = kind as u8;
        self.has_mask = 0;
        self.row = row;
        self.col = col;
    }

    /// Starts a region goal on a window; add cells with [`LongTermGoal::mask_set`].
    pub fn begin_mask(&mut self, kind: GoalKind, origin_row: i32, origin_col: i32, size: u32) {
        self.kind = kind as u8;
        self.has_mask = 1;
        self.mask_origin_row = origin_row;
        self.mask_origin_col = origin_col;
        self.mask_size = size;
        self.mask.fill(0);
    }

    /// Sets a cell of the mask; a cell outside it is ignored.
    pub fn mask_set(&mut self, wr: usize, wc: usize) {
        let s = (self.mask_size as usize).min(crate::WINDOW_SIZE);
        if wr < s && wc < s {
            let i = wr * s + wc;
            self.mask[i / 64] |= 1 << (i % 64);
        }
    }

    /// Whether a cell of the mask is set; false outside it (a size past the window is read
    /// as the window's).
    pub fn mask_get(&self, wr: usize, wc: usize) -> bool {
        let s = (self.mask_size as usize).min(crate::WINDOW_SIZE);
        if wr >= s || wc >= s {
            return false;
        }
        let i = wr * s + wc;
        self.mask[i / 64] & (1 << (i % 64)) != 0
    }

    /// Copies all fields from `other` in place.
    pub fn copy_from(&mut self, other: &LongTermGoal) {
        self.episode = other.episode;
        self.step = other.step;
        self.kind = other.kind;
        self.has_mask = other.has_mask;
        self.row = other.row;
        self.col = other.col;
        self.mask_origin_row = other.mask_origin_row;
        self.mask_origin_col = other.mask_origin_col;
        self.mask_size = other.mask_size;
        self.mask.copy_from_slice(&other.mask);
    }
}

impl core::fmt::Debug for LongTermGoal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("LongTermGoal")
            .field("step", &self.step)
            .field("kind", &self.kind())
            .field("cell", &(self.row, self.col))
            .field("has_mask", &self.has_mask)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mask_bits() {
        let mut g = LongTermGoal::new_boxed();
        g.begin_mask(GoalKind::Target, 10, 20, 480);
        g.mask_set(3, 479);
        assert!(g.mask_get(3, 479));
        assert!(!g.mask_get(3, 478));
        assert!(!g.mask_get(480, 0));
        assert!(g.kind().unwrap().stops_on_arrival());
    }
}
