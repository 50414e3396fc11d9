//! Camera pose and the per-frame view: camera basis, pinhole constants and frustum planes.

use nalgebra::{Matrix3, Point3, Vector3};
use th_types::CameraIntrinsics;

/// Where the camera is and where it looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre in the world frame (metres, z up).
    pub position: [f32; 3],
    /// Heading, radians, counter-clockwise from +x.
    pub yaw: f32,
    /// Pitch, degrees: 0 = level, negative = looking down.
    pub tilt_deg: f32,
}

impl CameraPose {
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.position.iter().all(|v| v.is_finite()) && self.yaw.is_finite() && self.tilt_deg.is_finite()
    }
}

/// Camera basis and projection constants of one frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View {
    /// Optical centre in the world frame.
    pub eye: Point3<f32>,
    /// World → camera axes: its rows are the image right, image up (towards row 0) and optical
    /// axis in the world frame. Orthogonal with determinant -1 (x right, y up, z forward is a
    /// left-handed frame), so a `Matrix3` and not a `Rotation3`.
    pub to_cam: Matrix3<f32>,
    pub f: f32,
    pub cx: f32,
    pub cy: f32,
    pub near: f32,
    pub far: f32,
    pub width: u32,
    pub height: u32,
    /// Inward frustum planes `(n, d)`: a world point `p` is inside when `n·p + d >= 0`.
    pub planes: [[f32; 4]; 6],
}

fn row(m: &Matrix3<f32>, i: usize) -> [f32; 3] {
    [m[(i, 0)], m[(i, 1)], m[(i, 2)]]
}

pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl View {
    pub fn new(cam: &CameraPose, intr: &CameraIntrinsics, near: f32, far: f32) -> View {
        let (sy, cy) = cam.yaw.sin_cos();
        let (st, ct) = cam.tilt_deg.to_radians().sin_cos();
        // World → heading frame (rows: forward, left, up), then heading → camera (rows: right,
        // up, forward) pitched by the tilt. The product's entries are the single products
        // `cy * ct` etc., so frames are bit-identical to the hand-written basis this replaced.
        let yaw = Matrix3::new(cy, sy, 0.0, -sy, cy, 0.0, 0.0, 0.0, 1.0);
        let pitch = Matrix3::new(0.0, -1.0, 0.0, -st, 0.0, ct, ct, 0.0, st);
        let to_cam = pitch * yaw;
        let (right, up, fwd) = (row(&to_cam, 0), row(&to_cam, 1), row(&to_cam, 2));
        let f = intr.focal_px();
        let (cxp, cyp) = intr.centre_px();
        // Half extents of the image (pixel edges at -0.5 and W-0.5) plus one pixel of margin.
        let tx = (intr.width as f32 / 2.0 + 1.0) / f;
        let ty = (intr.height as f32 / 2.0 + 1.0) / f;
        let comb = |a: f32, b: f32, c: f32| -> [f32; 3] {
            [
                a * right[0] + b * up[0] + c * fwd[0],
                a * right[1] + b * up[1] + c * fwd[1],
                a * right[2] + b * up[2] + c * fwd[2],
            ]
        };
        let plane = |n: [f32; 3], off: f32| -> [f32; 4] { [n[0], n[1], n[2], off - dot(n, cam.position)] };
        let planes = [
            plane(comb(-1.0, 0.0, tx), 0.0),
            plane(comb(1.0, 0.0, tx), 0.0),
            plane(comb(0.0, -1.0, ty), 0.0),
            plane(comb(0.0, 1.0, ty), 0.0),
            plane(fwd, -near),
            plane(comb(0.0, 0.0, -1.0), far),
        ];
        View {
            eye: Point3::from(cam.position),
            to_cam,
            f,
            cx: cxp,
            cy: cyp,
            near,
            far,
            width: intr.width,
            height: intr.height,
            planes,
        }
    }

    /// Camera coordinates (x right, y up, z forward) of a world point.
    #[inline(always)]
    pub fn cam_coords(&self, p: [f32; 3]) -> [f32; 3] {
        (self.to_cam * (Point3::from(p) - self.eye)).into()
    }

    /// A world direction (a plane normal, say) in camera axes.
    #[inline(always)]
    pub fn cam_dir(&self, n: [f32; 3]) -> [f32; 3] {
        (self.to_cam * Vector3::from(n)).into()
    }

    /// Image right, image up and optical axis in the world frame.
    pub fn axes(&self) -> ([f32; 3], [f32; 3], [f32; 3]) {
        (row(&self.to_cam, 0), row(&self.to_cam, 1), row(&self.to_cam, 2))
    }

    /// False when the axis-aligned box lies wholly outside one frustum plane.
    pub fn box_visible(&self, min: [f32; 3], max: [f32; 3]) -> bool {
        self.planes.iter().all(|p| {
            let x = if p[0] >= 0.0 { max[0] } else { min[0] };
            let y = if p[1] >= 0.0 { max[1] } else { min[1] };
            let z = if p[2] >= 0.0 { max[2] } else { min[2] };
            p[0] * x + p[1] * y + p[2] * z + p[3] >= 0.0
        })
    }
}
