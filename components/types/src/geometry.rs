//! Pose, camera and map-grid geometry shared by all stages.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Planar pose in the episode frame: metres and radians (GPS + compass of habitat ObjectNav).
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Serialize,
    Deserialize,
    ZeroCopySend,
    bytemuck::Pod,
    bytemuck::Zeroable,
)]
#[repr(C)]
#[type_name("th::Pose.v1")]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    /// Counter-clockwise from the start heading, radians, wrapped to (-pi, pi].
    pub yaw: f32,
}

impl Pose {
    pub fn new(x: f32, y: f32, yaw: f32) -> Pose {
        Pose {
            x,
            y,
            yaw: wrap_angle(yaw),
        }
    }

    pub fn distance(&self, other: &Pose) -> f32 {
        ((self.x - other.x).powi(2) + (self.y - other.y).powi(2)).sqrt()
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wraps an angle in radians to (-pi, pi].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut r = a % two_pi;
    if r <= -std::f32::consts::PI {
        r += two_pi;
    } else if r > std::f32::consts::PI {
        r -= two_pi;
    }
    r
}

/// Pinhole camera model of the RGB-D sensor.
#[derive(
    Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable,
)]
#[repr(C)]
#[type_name("th::CameraIntrinsics.v1")]
pub struct CameraIntrinsics {
    pub width: u32,
    pub height: u32,
    /// Horizontal field of view, degrees (habitat ObjectNav: 79).
    pub hfov_deg: f32,
    /// Camera height above the floor, metres (habitat ObjectNav: 0.88).
    pub camera_height_m: f32,
    /// Depth sensor range, metres; readings outside are reported as 0 (habitat: 0.5 .. 5.0).
    pub min_depth_m: f32,
    pub max_depth_m: f32,
}

impl Default for CameraIntrinsics {
    fn default() -> Self {
        CameraIntrinsics {
            width: 640,
            height: 480,
            hfov_deg: 79.0,
            camera_height_m: 0.88,
            min_depth_m: 0.5,
            max_depth_m: 5.0,
        }
    }
}

impl CameraIntrinsics {
    /// Focal length in pixels: f = (W/2) / tan(HFOV/2) (L3MVN depth_utils).
    pub fn focal_px(&self) -> f32 {
        (self.width as f32 / 2.0) / (self.hfov_deg.to_radians() / 2.0).tan()
    }

    /// Principal point ((W-1)/2, (H-1)/2).
    pub fn centre_px(&self) -> (f32, f32) {
        ((self.width as f32 - 1.0) / 2.0, (self.height as f32 - 1.0) / 2.0)
    }
}

/// The global map grid: which cell a point of the episode frame falls into.
#[derive(
    Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable,
)]
#[repr(C)]
#[type_name("th::MapGeometry.v1")]
pub struct MapGeometry {
    pub rows: u32,
    pub cols: u32,
    /// Cell size, metres (paper / L3MVN: 0.05).
    pub resolution_m: f32,
    /// Cell of the episode origin (the agent's start), normally the map centre.
    pub origin_row: u32,
    pub origin_col: u32,
}

impl Default for MapGeometry {
    fn default() -> Self {
        MapGeometry {
            rows: 960,
            cols: 960,
            resolution_m: 0.05,
            origin_row: 480,
            origin_col: 480,
        }
    }
}

impl MapGeometry {
    /// Continuous cell coordinates (row, col) of an episode-frame point.
    pub fn to_cell_f(&self, x: f32, y: f32) -> (f32, f32) {
        (
            self.origin_row as f32 + y / self.resolution_m,
            self.origin_col as f32 + x / self.resolution_m,
        )
    }

    /// The cell holding an episode-frame point, or `None` outside the map.
    pub fn to_cell(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let (r, c) = self.to_cell_f(x, y);
        let (r, c) = (r.floor(), c.floor());
        if r >= 0.0 && c >= 0.0 && (r as u32) < self.rows && (c as u32) < self.cols {
            Some((r as usize, c as usize))
        } else {
            None
        }
    }

    /// Episode-frame centre of a cell.
    pub fn cell_centre(&self, row: usize, col: usize) -> (f32, f32) {
        let x = (col as f32 + 0.5 - self.origin_col as f32) * self.resolution_m;
        let y = (row as f32 + 0.5 - self.origin_row as f32) * self.resolution_m;
        (x, y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_cells() {
        assert!((wrap_angle(3.0 * std::f32::consts::PI) - std::f32::consts::PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-6);
        let g = MapGeometry::default();
        assert_eq!(g.to_cell(0.0, 0.0), Some((480, 480)));
        assert_eq!(g.to_cell(1.0, -1.0), Some((460, 500)));
        assert_eq!(g.to_cell(100.0, 0.0), None);
        let (x, y) = g.cell_centre(480, 480);
        assert!((x - 0.025).abs() < 1e-6 && (y - 0.025).abs() < 1e-6);
        let cam = CameraIntrinsics::default();
        assert!((cam.focal_px() - 320.0 / (39.5f32.to_radians()).tan()).abs() < 1e-3);
    }
}
