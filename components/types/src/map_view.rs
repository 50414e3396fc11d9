//! What the mapping stage hands to the global policy and the local planner each step: an
//! agent-centred window of the semantic map (one bit per channel per cell) and the frontiers.

use crate::category::NUM_CATEGORIES;
use crate::geometry::{MapGeometry, Pose};
use crate::CapacityError;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Side of the agent-centred map window, cells (L3MVN local map: 480 = 24 m at 5 cm).
pub const WINDOW_SIZE: usize = 480;
pub const WINDOW_CELLS: usize = WINDOW_SIZE * WINDOW_SIZE;
/// Most frontiers one map view can carry.
pub const MAX_FRONTIERS: usize = 32;

/// Bit of each semantic-map channel in a [`MapView`] cell (paper §III-B-1, C = n + 5).
pub const MAP_BIT_OBSTACLE: u32 = 1 << 0;
pub const MAP_BIT_EXPLORED: u32 = 1 << 1;
pub const MAP_BIT_CURRENT: u32 = 1 << 2;
pub const MAP_BIT_PAST: u32 = 1 << 3;
/// Bit of category `c` is `1 << (MAP_CATEGORY_SHIFT + c)`.
pub const MAP_CATEGORY_SHIFT: u32 = 4;
pub const MAP_BITS_FALSE_TARGET: u32 = 1 << (MAP_CATEGORY_SHIFT + NUM_CATEGORIES as u32);

/// Bit of a category channel.
pub const fn category_bit(category: u8) -> u32 {
    1 << (MAP_CATEGORY_SHIFT + category as u32)
}

/// One frontier (paper §III-B-2) with its cost-utility score and nearby objects.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::Frontier.v1")]
pub struct Frontier {
    /// Centre cell in global-map coordinates.
    pub row: i32,
    pub col: i32,
    /// Component size in cells: the utility U(F_i).
    pub size_cells: u32,
    /// Path cost C(F_i) from the agent, metres (geodesic where available, else Euclidean).
    pub cost_m: f32,
    /// S^CU = U - lambda_CU * C (paper Eq. 1).
    pub score: f32,
    /// Bit `c` set when category `c` was seen in the window around the frontier.
    pub objects_mask: u32,
}

/// The semantic-map window the mapping stage publishes.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::MapView.v1")]
pub struct MapView {
    pub episode: u64,
    pub step: u32,
    /// Window side actually used (<= WINDOW_SIZE).
    pub size: u32,
    /// Global-map cell of the window's (0, 0).
    pub origin_row: i32,
    pub origin_col: i32,
    pub geometry: MapGeometry,
    /// Agent pose in the episode frame and its global-map cell.
    pub agent: Pose,
    pub agent_row: i32,
    pub agent_col: i32,
    pub tilt_deg: f32,
    pub num_frontiers: u32,
    pub frontiers: [Frontier; MAX_FRONTIERS],
    /// Per cell, row-major `size x size`: bit set of channels (see the `MAP_BIT_*` constants).
    pub cells: [u32; WINDOW_CELLS],
}

impl MapView {
    pub fn new_boxed() -> Box<MapView> {
        bytemuck::zeroed_box()
    }

    /// The frontiers; a count past the capacity is read as the capacity.
    pub fn frontiers(&self) -> &[Frontier] {
        &self.frontiers[..(self.num_frontiers as usize).min(MAX_FRONTIERS)]
    }

    /// The window's side in cells: `size`, at most [`WINDOW_SIZE`].
    pub fn side(&self) -> usize {
        (self.size as usize).min(WINDOW_SIZE)
    }

    pub fn push_frontier(&mut self, f: Frontier) -> Result<(), CapacityError> {
        let n = self.num_frontiers as usize;
        if n >= MAX_FRONTIERS {
            return Err(CapacityError::Exceeded {
                what: "frontiers",
                got: n + 1,
                max: MAX_FRONTIERS,
            });
        }
        self.frontiers[n] = f;
        self.num_frontiers += 1;
        Ok(())
    }

    /// Cell bits at window coordinates; 0 outside the window.
    pub fn at(&self, wr: usize, wc: usize) -> u32 {
        let s = self.side();
        if wr < s && wc < s {
            self.cells[wr * s + wc]
        } else {
            0
        }
    }

    /// Cell bits at global-map coordinates; 0 outside the window.
    pub fn at_global(&self, row: i32, col: i32) -> u32 {
        let wr = i64::from(row) - i64::from(self.origin_row);
        let wc = i64::from(col) - i64::from(self.origin_col);
        match (usize::try_from(wr), usize::try_from(wc)) {
            (Ok(wr), Ok(wc)) => self.at(wr, wc),
            _ => 0,
        }
    }

    pub fn cells_slice(&self) -> &[u32] {
        let s = self.side();
        &self.cells[..s * s]
    }
}

impl core::fmt::Debug for MapView {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("MapView")
            .field("step", &self.step)
            .field("size", &self.size)
            .field("origin", &(self.origin_row, self.origin_col))
            .field("agent", &self.agent)
            .field("frontiers", &self.frontiers())
            .finish_non_exhaustive()
    }
}
