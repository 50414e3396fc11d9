//! Where the camera looked: frame pixels to map cells and map cells to "should have been
//! visible", for tying detections to map objects (target-centric fusion).
//!
//! The back-projection is the mapping stage's (released L3MVN `envs/utils/depth_utils.py`): pixel
//! (u, v) at z-depth d is `forward = d (cos t - a sin t)`, `left = -d (u - cx) / f`, with
//! `a = (cy - v) / f` and `t` the tilt; the agent pose then carries it into the episode frame.

use nalgebra::{Isometry2, Point2, Vector2};
use th_types::{MapView, Observation};

/// The camera of one observation, ready to project.
#[derive(Debug, Clone, Copy)]
pub struct CameraView {
    agent: Isometry2<f32>,
    f: f32,
    cx: f32,
    cy: f32,
    sin_t: f32,
    cos_t: f32,
    half_fov: f32,
    min_d: f32,
    max_d: f32,
    width: usize,
    height: usize,
}

impl CameraView {
    /// `None` for a frame whose pose, tilt or camera cannot be used (the fusion then takes no
    /// evidence from it).
    pub fn new(obs: &Observation) -> Option<CameraView> {
        let cam = &obs.camera;
        let (w, h) = (cam.width as usize, cam.height as usize);
        let f = cam.focal_px();
        let ok = obs.pose.is_finite()
            && obs.tilt_deg.is_finite()
            && obs.tilt_deg.abs() <= 90.0
            && w > 0
            && h > 0
            && w * h <= th_types::MAX_PIXELS
            && f.is_finite()
            && f > 0.0
            && cam.max_depth_m.is_finite()
            && cam.max_depth_m > cam.min_depth_m.max(0.0);
        if !ok {
            return None;
        }
        let (cx, cy) = cam.centre_px();
        let (sin_t, cos_t) = obs.tilt_deg.to_radians().sin_cos();
        Some(CameraView {
            agent: Isometry2::new(Vector2::new(obs.pose.x, obs.pose.y), obs.pose.yaw),
            f,
            cx,
            cy,
            sin_t,
            cos_t,
            half_fov: (cam.hfov_deg.to_radians() / 2.0).min(std::f32::consts::FRAC_PI_2),
            min_d: cam.min_depth_m.max(0.0),
            max_d: cam.max_depth_m,
            width: w,
            height: h,
        })
    }

    /// The episode-frame point (x, y) of pixel (u, v) at z-depth `d`; `None` for an invalid depth.
    pub fn pixel_to_point(&self, u: usize, v: usize, d: f32) -> Option<(f32, f32)> {
        if !(d.is_finite() && d >= self.min_d && d < self.max_d && d > 0.0) {
            return None;
        }
        let a = (self.cy - v as f32) / self.f;
        let forward = d * (self.cos_t - a * self.sin_t);
        let left = -d * (u as f32 - self.cx) / self.f;
        let p = self.agent * Point2::new(forward, left);
        Some((p.x, p.y))
    }

    /// Whether the episode-frame point (x, y) lies inside the horizontal field of view between
    /// `min_range_m` and `max_range_m`, and the depth image shows nothing in front of it: some
    /// pixel of its image column reaches at least its forward distance minus `slack_m`.
    pub fn sees(
        &self,
        depth: &[f32],
        x: f32,
        y: f32,
        (min_range_m, max_range_m): (f32, f32),
        slack_m: f32,
    ) -> bool {
        let local = self.agent.inverse() * Point2::new(x, y);
        let (forward, left) = (local.x, local.y);
        let range = forward.hypot(left);
        if !(forward > 0.0 && range >= min_range_m && range <= max_range_m.min(self.max_d)) {
            return false;
        }
        // A small margin inside the image edge.
        if left.atan2(forward).abs() > self.half_fov * 0.9 {
            return false;
        }
        let u = self.cx - self.f * left / forward;
        if !(u >= 0.0 && (u as usize) < self.width) {
            return false;
        }
        let u = u as usize;
        let need = forward - slack_m;
        (0..self.height).step_by(4).any(|v| {
            let d = depth.get(v * self.width + u).copied().unwrap_or(0.0);
            if !(d.is_finite() && d > 0.0) {
                // No reading: beyond the sensor range, so nothing blocks the ray.
                return d == 0.0;
            }
            let a = (self.cy - v as f32) / self.f;
            d * (self.cos_t - a * self.sin_t) >= need
        })
    }
}

impl CameraView {
    /// The distance to `centre` and the width, in pixels of a 640-pixel-wide image, that the
    /// episode-frame points `cells` (each `cell_m` wide) span in this camera's image (clipped to
    /// the image): the miss model's inputs.
    pub fn extent(
        &self,
        cells: impl Iterator<Item = (f32, f32)>,
        centre: (f32, f32),
        cell_m: f32,
    ) -> (f32, f32) {
        let inv = self.agent.inverse();
        let c = inv * Point2::new(centre.0, centre.1);
        let range = c.x.hypot(c.y).max(0.05);
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for (x, y) in cells {
            let p = inv * Point2::new(x, y);
            if p.x > 0.05 {
                let u = (self.cx - self.f * p.y / p.x).clamp(0.0, self.width as f32);
                lo = lo.min(u);
                hi = hi.max(u);
            }
        }
        let span = if hi >= lo { hi - lo } else { 0.0 };
        let width =
            (span + self.f * cell_m / range) * crate::miss_model::REFERENCE_WIDTH_PX / self.width as f32;
        (range, width)
    }
}

/// The window cell (row, col) of an episode-frame point, `None` outside the window.
pub fn window_cell(map: &MapView, x: f32, y: f32) -> Option<(usize, usize)> {
    let (r, c) = map.geometry.to_cell_f(x, y);
    if !(r.is_finite() && c.is_finite()) {
        return None;
    }
    let (wr, wc) = (
        r.floor() as i64 - map.origin_row as i64,
        c.floor() as i64 - map.origin_col as i64,
    );
    let s = (map.size as usize).min(th_types::WINDOW_SIZE) as i64;
    (wr >= 0 && wc >= 0 && wr < s && wc < s).then_some((wr as usize, wc as usize))
}

/// The episode-frame point at the centre of global cell (row, col).
pub fn cell_point(map: &MapView, row: i32, col: i32) -> (f32, f32) {
    let g = &map.geometry;
    let res = g.resolution_m;
    (
        (col as f32 - g.origin_col as f32 + 0.5) * res,
        (row as f32 - g.origin_row as f32 + 0.5) * res,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use th_types::Pose;

    fn obs_at(pose: Pose) -> Box<Observation> {
        let mut o = Observation::new_boxed();
        o.set_size(64, 48).unwrap();
        o.camera.hfov_deg = 90.0;
        o.camera.camera_height_m = 0.88;
        o.camera.min_depth_m = 0.1;
        o.camera.max_depth_m = 5.0;
        o.pose = pose;
        o
    }

    #[test]
    fn centre_pixel_lands_straight_ahead_and_cells_round_trip() {
        let o = obs_at(Pose::new(1.0, 2.0, std::f32::consts::FRAC_PI_2));
        let cam = CameraView::new(&o).unwrap();
        let (cx, cy) = o.camera.centre_px();
        let (x, y) = cam.pixel_to_point(cx as usize, cy as usize, 2.0).unwrap();
        // Facing +y: two metres ahead is (1, 4), up to the half-pixel of the principal point.
        assert!((x - 1.0).abs() < 0.05 && (y - 4.0).abs() < 0.05, "{x} {y}");
        assert!(cam.pixel_to_point(0, 0, f32::NAN).is_none());
        assert!(cam.pixel_to_point(0, 0, 0.0).is_none());
        let mut map = MapView::new_boxed();
        map.size = 480;
        map.geometry = th_types::MapGeometry::default();
        map.origin_row = 240;
        map.origin_col = 240;
        let (wr, wc) = window_cell(&map, x, y).unwrap();
        let (px, py) = cell_point(&map, (wr + 240) as i32, (wc + 240) as i32);
        assert!((px - x).abs() <= 0.05 && (py - y).abs() <= 0.05);
    }

    #[test]
    fn a_wall_in_front_hides_what_is_behind_it() {
        let mut o = obs_at(Pose::new(0.0, 0.0, 0.0));
        o.depth[..64 * 48].fill(1.0);
        let cam = CameraView::new(&o).unwrap();
        let depth = &o.depth[..64 * 48];
        assert!(cam.sees(depth, 0.9, 0.0, (0.3, 4.0), 0.3));
        assert!(!cam.sees(depth, 3.0, 0.0, (0.3, 4.0), 0.3));
        // Behind the camera or outside the field of view.
        assert!(!cam.sees(depth, -1.0, 0.0, (0.3, 4.0), 0.3));
        assert!(!cam.sees(depth, 0.5, 2.0, (0.3, 4.0), 0.3));
        // Open space (no readings) hides nothing.
        o.depth[..64 * 48].fill(0.0);
        let cam = CameraView::new(&o).unwrap();
        assert!(cam.sees(&o.depth[..64 * 48], 3.0, 0.0, (0.3, 4.0), 0.3));
        o.pose.x = f32::NAN;
        assert!(CameraView::new(&o).is_none());
    }

    #[test]
    fn extent_is_the_width_in_the_image_and_halves_with_twice_the_distance() {
        let o = obs_at(Pose::new(0.0, 0.0, 0.0));
        let cam = CameraView::new(&o).unwrap();
        // A 0.5 m wide row of points across the view, at 1 m and at 2 m.
        let row = |d: f32| (0..=10).map(move |k| (d, -0.25 + k as f32 * 0.05));
        let (r1, w1) = cam.extent(row(1.0), (1.0, 0.0), 0.05);
        let (r2, w2) = cam.extent(row(2.0), (2.0, 0.0), 0.05);
        assert!((r1 - 1.0).abs() < 1e-4 && (r2 - 2.0).abs() < 1e-4);
        // hfov 90 at 64 px: f = 32 px; 0.55 m at 1 m = 17.6 px, times 640 / 64.
        assert!((w1 - 176.0).abs() < 2.0, "{w1}");
        assert!((w1 / w2 - 2.0).abs() < 0.05, "{w1} {w2}");
        // Points behind the camera add nothing but the one-cell width.
        let (_, wb) = cam.extent([(-1.0, 0.0)].into_iter(), (-1.0, 0.0), 0.05);
        assert!(wb < 20.0, "{wb}");
    }
}
