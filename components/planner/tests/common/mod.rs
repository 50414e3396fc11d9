//! Shared test fixtures: an open, explored map view centred on the agent.
#![allow(dead_code)]

use th_types::map_view::{MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::{MapGeometry, MapView, Pose, WINDOW_SIZE};

/// Default geometry: 960 x 960 global map, 5 cm, origin at (480, 480).
pub fn geometry() -> MapGeometry {
    MapGeometry::default()
}

/// A 480 x 480 view whose window starts at global (240, 240), every cell explored and free,
/// with the agent at the centre of global cell (480, 480) and heading `yaw`.
pub fn open_view(yaw: f32) -> Box<MapView> {
    let mut v = MapView::new_boxed();
    v.episode = 1;
    v.size = WINDOW_SIZE as u32;
    v.origin_row = 240;
    v.origin_col = 240;
    v.geometry = geometry();
    v.cells.fill(MAP_BIT_EXPLORED);
    set_agent(&mut v, 480, 480, yaw);
    v
}

/// Puts the agent at the centre of a global cell.
pub fn set_agent(v: &mut MapView, row: i32, col: i32, yaw: f32) {
    let (x, y) = v.geometry.cell_centre(row as usize, col as usize);
    v.agent = Pose::new(x, y, yaw);
    v.agent_row = row;
    v.agent_col = col;
}

/// Sets `bits` on a global cell of the view.
pub fn set_bits(v: &mut MapView, row: i32, col: i32, bits: u32) {
    let (r, c) = (row - v.origin_row, col - v.origin_col);
    let s = v.size as i32;
    if r >= 0 && c >= 0 && r < s && c < s {
        v.cells[(r * s + c) as usize] |= bits;
    }
}

pub fn clear_bits(v: &mut MapView, row: i32, col: i32, bits: u32) {
    let (r, c) = (row - v.origin_row, col - v.origin_col);
    let s = v.size as i32;
    if r >= 0 && c >= 0 && r < s && c < s {
        v.cells[(r * s + c) as usize] &= !bits;
    }
}

/// Marks a rectangle of global cells as obstacle.
pub fn obstacle_rect(v: &mut MapView, r0: i32, r1: i32, c0: i32, c1: i32) {
    for r in r0..r1 {
        for c in c0..c1 {
            set_bits(v, r, c, MAP_BIT_OBSTACLE);
        }
    }
}
