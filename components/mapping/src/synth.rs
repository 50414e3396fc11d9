//! Procedural RGB-D frames for tests and benches: analytic z-depth of a floor, an optional
//! ceiling and axis-aligned boxes (walls, furniture) seen from a posed, tilted pinhole camera,
//! plus a per-pixel category label for boxes that carry one. No dependency on the world crate.

use crate::MappingError;
use th_types::{CameraIntrinsics, Category, Observation, Pose, Segmentation, NO_CATEGORY};

/// An axis-aligned box in the episode frame (metres; z up from the floor).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthBox {
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// Category id its pixels are labelled with, or [`NO_CATEGORY`] (walls).
    pub category: u8,
}

impl SynthBox {
    pub fn new(min: [f32; 3], max: [f32; 3], category: u8) -> SynthBox {
        SynthBox { min, max, category }
    }

    /// Ray parameter of the first hit of `o + t d` (t > 0), if any (slab test).
    fn hit(&self, o: [f32; 3], d: [f32; 3]) -> Option<f32> {
        let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k] < self.min[k] || o[k] > self.max[k] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[k];
            let (mut a, mut b) = ((self.min[k] - o[k]) * inv, (self.max[k] - o[k]) * inv);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            t0 = t0.max(a);
            t1 = t1.min(b);
            if t0 > t1 {
                return None;
            }
        }
        (t0 > 1e-6).then_some(t0)
    }
}

/// A scene of boxes over a floor at z = 0.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SynthScene {
    pub boxes: Vec<SynthBox>,
    /// Ceiling height, metres, or `None` for open sky.
    pub ceiling_m: Option<f32>,
}

impl SynthScene {
    /// A four-room apartment of about 16 m x 12 m (x in -3..13, y in -6..6) with doorways and a
    /// few labelled objects; the episode origin lies in the first room.
    pub fn apartment() -> SynthScene {
        let (h, t) = (2.5f32, 0.1f32);
        let n = NO_CATEGORY;
        let wall = |x0: f32, y0: f32, x1: f32, y1: f32| SynthBox::new([x0, y0, 0.0], [x1, y1, h], n);
        let obj = |x: f32, y: f32, sx: f32, sy: f32, sz: f32, c: Category| {
            SynthBox::new(
                [x - sx / 2.0, y - sy / 2.0, 0.0],
                [x + sx / 2.0, y + sy / 2.0, sz],
                c.id(),
            )
        };
        let mut b = vec![
            // Outer walls.
            wall(-3.0 - t, -6.0 - t, 13.0 + t, -6.0),
            wall(-3.0 - t, 6.0, 13.0 + t, 6.0 + t),
            wall(-3.0 - t, -6.0, -3.0, 6.0),
            wall(13.0, -6.0, 13.0 + t, 6.0),
            // Partition x = 5 with two doorways (y in -4..-3 and 2..3).
            wall(5.0, -6.0, 5.0 + t, -4.0),
            wall(5.0, -3.0, 5.0 + t, 2.0),
            wall(5.0, 3.0, 5.0 + t, 6.0),
            // Partition y = 0 in the east half with a doorway (x in 8..9).
            wall(5.0, 0.0, 8.0, t),
            wall(9.0, 0.0, 13.0, t),
        ];
        b.extend([
            obj(1.5, 4.5, 2.0, 0.9, 0.8, Category::Sofa),
            obj(1.5, 2.8, 1.2, 0.7, 0.45, Category::Table),
            obj(-2.5, 0.0, 0.4, 1.2, 1.2, Category::TvMonitor),
            obj(3.5, -4.5, 0.5, 0.5, 0.9, Category::Chair),
            obj(-2.2, -5.2, 0.5, 0.5, 0.8, Category::Plant),
            obj(11.0, 4.0, 2.0, 1.6, 0.6, Category::Bed),
            obj(12.5, 1.0, 0.5, 1.0, 1.1, Category::ChestOfDrawers),
            obj(12.3, -5.3, 0.6, 0.5, 0.45, Category::Toilet),
            obj(10.0, -5.6, 0.6, 0.5, 0.9, Category::Sink),
            obj(7.0, -2.0, 1.5, 0.8, 0.75, Category::Table),
            obj(7.0, -1.2, 0.45, 0.45, 0.9, Category::Chair),
            obj(6.0, 5.6, 1.5, 0.4, 1.8, Category::Shelf),
        ]);
        SynthScene {
            boxes: b,
            ceiling_m: Some(h),
        }
    }

    /// An empty scene: floor only, no ceiling.
    pub fn empty() -> SynthScene {
        SynthScene::default()
    }

    /// Renders z-depth (0 outside the sensor range), labels and a shaded RGB into `obs`/`seg`.
    pub fn render(
        &self,
        cam: &CameraIntrinsics,
        pose: Pose,
        tilt_deg: f32,
        obs: &mut Observation,
        seg: &mut Segmentation,
    ) -> Result<(), MappingError> {
        self.render_with(cam, pose, tilt_deg, obs, seg, None)
    }

    /// Like [`Self::render`], with an extra infinite vertical plane (a wall) through point
    /// `(px, py)` with horizontal normal `(nx, ny)`: exact walls at any yaw for tests.
    pub fn render_with(
        &self,
        cam: &CameraIntrinsics,
        pose: Pose,
        tilt_deg: f32,
        obs: &mut Observation,
        seg: &mut Segmentation,
        plane: Option<[f32; 4]>,
    ) -> Result<(), MappingError> {
        let (w, h) = (cam.width as usize, cam.height as usize);
        obs.set_size(w, h)?;
        obs.camera = *cam;
        obs.pose = pose;
        obs.tilt_deg = tilt_deg;
        seg.clear(w, h);
        let f = cam.focal_px();
        let (cx, cy) = cam.centre_px();
        let (st, ct) = tilt_deg.to_radians().sin_cos();
        let (sy, cyw) = pose.yaw.sin_cos();
        let o = [pose.x, pose.y, cam.camera_height_m];
        for v in 0..h {
            let a = (cy - v as f32) / f;
            let (kf, ku) = (ct - a * st, st + a * ct);
            for u in 0..w {
                let kl = -(u as f32 - cx) / f;
                // Ray with unit forward component in the camera frame: t is the z-depth.
                let d = [kf * cyw - kl * sy, kf * sy + kl * cyw, ku];
                let mut best = f32::INFINITY;
                let mut label = NO_CATEGORY;
                if d[2] < -1e-9 {
                    best = -o[2] / d[2];
                }
                if let Some(c) = self.ceiling_m {
                    if d[2] > 1e-9 {
                        best = best.min((c - o[2]) / d[2]);
                    }
                }
                if let Some([px, py, nx, ny]) = plane {
                    let den = d[0] * nx + d[1] * ny;
                    if den.abs() > 1e-9 {
                        let t = ((px - o[0]) * nx + (py - o[1]) * ny) / den;
                        if t > 0.0 && t < best {
                            best = t;
                        }
                    }
                }
                for b in &self.boxes {
                    if let Some(t) = b.hit(o, d) {
                        if t < best {
                            best = t;
                            label = b.category;
                        }
                    }
                }
                let i = v * w + u;
                let valid = best >= cam.min_depth_m && best <= cam.max_depth_m;
                obs.depth[i] = if valid { best } else { 0.0 };
                seg.category[i] = if valid { label } else { NO_CATEGORY };
                let shade = if valid {
                    (255.0 * (1.0 - best / cam.max_depth_m)) as u8
                } else {
                    0
                };
                obs.rgb[3 * i..3 * i + 3].copy_from_slice(&[shade, shade, shade]);
            }
        }
        Ok(())
    }
}

/// A habitat-like pose sequence through [`SynthScene::apartment`]: a 360 deg spin, then 30 deg
/// turns and 0.25 m steps along a loop of waypoints, looking down 30 deg every 25th step.
/// Returns `(pose, tilt_deg)` per frame.
pub fn apartment_trajectory(frames: usize) -> Vec<(Pose, f32)> {
    let waypoints = [
        (3.0f32, 0.0f32),
        (4.0, 2.5),
        (7.5, 2.5),
        (8.5, 0.5),
        (8.5, -3.0),
        (11.0, -3.0),
        (4.0, -3.5),
        (0.0, -2.0),
        (0.0, 0.0),
    ];
    let turn = 30f32.to_radians();
    let mut out = Vec::with_capacity(frames);
    let (mut x, mut y, mut yaw) = (0.0f32, 0.0f32, 0.0f32);
    let push = |x: f32, y: f32, yaw: f32, out: &mut Vec<(Pose, f32)>| {
        let tilt = if out.len() % 25 == 24 { -30.0 } else { 0.0 };
        out.push((Pose::new(x, y, yaw), tilt));
    };
    for _ in 0..12 {
        if out.len() >= frames {
            return out;
        }
        push(x, y, yaw, &mut out);
        yaw += turn;
    }
    let mut wi = 0;
    while out.len() < frames {
        let (tx, ty) = waypoints[wi % waypoints.len()];
        let want = (ty - y).atan2(tx - x);
        // Turn in 30 deg steps toward the waypoint.
        let mut guard = 0;
        loop {
            let diff = th_types::geometry::wrap_angle(want - yaw);
            if diff.abs() <= turn / 2.0 || guard > 12 || out.len() >= frames {
                break;
            }
            yaw += turn * diff.signum();
            push(x, y, yaw, &mut out);
            guard += 1;
        }
        let dist = ((tx - x).powi(2) + (ty - y).powi(2)).sqrt();
        let steps = (dist / 0.25).floor() as usize;
        for _ in 0..steps {
            if out.len() >= frames {
                break;
            }
            x += 0.25 * yaw.cos();
            y += 0.25 * yaw.sin();
            push(x, y, yaw, &mut out);
        }
        // Snap to the waypoint so the loop does not drift.
        x = tx;
        y = ty;
        wi += 1;
    }
    out
}
