//! RGB-D + semantic rendering of a [`SceneMesh`]: a single-threaded z-buffer rasterizer.
//!
//! One [`Renderer::render`] call fills four images at once: RGB (u8), z-depth (f32 metres along
//! the optical axis, 0 outside `[min_depth_m, max_depth_m]` as habitat's depth sensor), the
//! instance id and the [`th_types::ObjectClass`] id of the nearest surface at every pixel.
//!
//! Camera model: pinhole with focal length `f = (W/2) / tan(HFOV/2)` and principal point
//! `((W-1)/2, (H-1)/2)` ([`CameraIntrinsics::focal_px`], [`CameraIntrinsics::centre_px`]); pixel
//! `(col, row)` looks along its centre, row 0 is the top of the image.
//!
//! Pipeline per frame: the scene's triangles are pre-sorted into 1 m × 1 m bins by xy
//! ([`bins`]); a bin whose box lies outside the view frustum (or wholly farther than the far clip)
//! is skipped; surviving triangles are back-face culled, clipped to a near plane, projected and
//! scan-converted row by row with an exact per-row span from the edge equations, testing `1/z`
//! (linear in screen space) against the z-buffer ([`raster`]). A second pass per pixel turns the
//! winning triangle into depth, labels and a shaded colour ([`shade`]). No allocation per frame
//! once the image size is fixed.
//!
//! Far clip: geometry farther than [`RenderOptions::far_clip_m`] (default: the sensor's
//! `max_depth_m`) is not drawn; those pixels get depth 0 (exact: habitat reports 0 there too),
//! instance 0, class `None` and the background colour. Set a larger far clip if ground-truth
//! labels beyond the depth range are wanted.

// Benchmark scaffolding (feature `bench`, off by default; the unit tests use its synthetic house).
#[cfg(any(test, feature = "bench"))]
pub mod bench;
mod bins;
mod camera;
mod raster;
mod shade;
#[cfg(test)]
mod tests;

use crate::mesh::SceneMesh;
use bins::Binned;
pub use camera::CameraPose;
use camera::View;
use th_types::CameraIntrinsics;

/// The four output images of one frame, row-major, row 0 at the top (`rgb` only with
/// [`RenderOptions::rgb`]).
#[derive(Debug)]
pub struct RenderOutput<'a> {
    /// RGB, `w * h * 3` bytes.
    pub rgb: &'a mut [u8],
    /// Z-depth along the optical axis, metres; 0 outside `[min_depth_m, max_depth_m]` (habitat);
    /// `w * h` values.
    pub depth: &'a mut [f32],
    /// Instance id of the nearest surface (0 = none / structure); `w * h` values.
    pub instance: &'a mut [u16],
    /// [`th_types::ObjectClass`] id of the nearest surface (0 = none); `w * h` values.
    pub class: &'a mut [u8],
}

/// Why a frame could not be rendered. The output buffers are left untouched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RenderError {
    #[error(
        "output buffer `{buffer}` has {got} elements but a {width}x{height} frame needs {want}; \
         allocate it with the intrinsics' width*height (x3 for rgb)"
    )]
    BufferSize {
        buffer: &'static str,
        got: usize,
        want: usize,
        width: u32,
        height: u32,
    },
    #[error(
        "camera intrinsics are invalid ({reason}): need width and height >= 1 (at most 16384), \
         0 < hfov < 180 degrees and finite 0 <= min_depth < max_depth"
    )]
    Intrinsics { reason: &'static str },
    #[error(
        "camera pose is not finite (position {position:?}, yaw {yaw}, tilt {tilt_deg} deg); fix the pose"
    )]
    Pose {
        position: [f32; 3],
        yaw: f32,
        tilt_deg: f32,
    },
}

/// Renderer settings beyond the camera intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Skip triangles whose faces point away from the camera. Exact for closed, outward-wound
    /// solids such as [`SceneMesh::add_box`] makes; turn off for single-sided or unknown winding
    /// (for example loaded meshes). Default: true.
    pub cull_back_faces: bool,
    /// Geometry beyond this z-depth (metres) is not drawn; `None` = the sensor's `max_depth_m`.
    pub far_clip_m: Option<f32>,
    /// Near clipping plane, metres (geometry closer is cut away). Default 0.02.
    pub near_clip_m: f32,
    /// Shade the colour image. Off, `RenderOutput::rgb` is not written (nor size-checked) and
    /// the frame costs about a third: for pipelines where nothing reads the colour (the
    /// simulated detector labels ground-truth masks). Default: true.
    pub rgb: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            cull_back_faces: true,
            far_clip_m: None,
            near_clip_m: 0.02,
            rgb: true,
        }
    }
}

/// Counters of the last frame (for benchmarks and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Bins whose box intersected the view frustum.
    pub bins_visited: u32,
    /// Triangles that reached scan conversion.
    pub triangles_rasterized: u32,
}

/// A z-buffer rasterizer over one scene mesh. Create once per scene, render many frames.
#[derive(Debug, Clone)]
pub struct Renderer {
    scene: Binned,
    noise: shade::NoiseTable,
    options: RenderOptions,
    /// Winning triangle per pixel (valid where the z-buffer was written).
    tri_buf: Vec<u32>,
    stats: RenderStats,
}

impl Renderer {
    /// Prepares `mesh` (bins, per-triangle colours) with the default [`RenderOptions`].
    /// Triangles with out-of-range vertex or material indices, or non-finite vertices, are
    /// dropped (the mesh is scene data, not trusted input).
    pub fn new(mesh: &SceneMesh) -> Renderer {
        Renderer::with_options(mesh, RenderOptions::default())
    }

    /// As [`Renderer::new`] with explicit options.
    pub fn with_options(mesh: &SceneMesh, options: RenderOptions) -> Renderer {
        Renderer {
            scene: Binned::build(mesh),
            noise: shade::NoiseTable::new(),
            options,
            tri_buf: Vec::new(),
            stats: RenderStats::default(),
        }
    }

    /// The options in use.
    pub fn options(&self) -> RenderOptions {
        self.options
    }

    /// Turns colour shading on or off (see [`RenderOptions::rgb`]).
    pub fn set_rgb(&mut self, on: bool) {
        self.options.rgb = on;
    }

    /// Number of triangles kept from the mesh.
    pub fn triangle_count(&self) -> usize {
        self.scene.len()
    }

    /// Counters of the last successful frame.
    pub fn last_stats(&self) -> RenderStats {
        self.stats
    }

    /// Renders one frame from `cam` into `out`. On error (wrong buffer sizes, invalid
    /// intrinsics, non-finite pose) nothing is written and the error says what to fix.
    pub fn render(
        &mut self,
        cam: &CameraPose,
        intr: &CameraIntrinsics,
        out: RenderOutput<'_>,
    ) -> Result<(), RenderError> {
        validate_intrinsics(intr)?;
        let n = intr.width as usize * intr.height as usize;
        if self.options.rgb {
            check_len("rgb", out.rgb.len(), n * 3, intr)?;
        }
        check_len("depth", out.depth.len(), n, intr)?;
        check_len("instance", out.instance.len(), n, intr)?;
        check_len("class", out.class.len(), n, intr)?;
        if !cam.is_finite() {
            return Err(RenderError::Pose {
                position: cam.position,
                yaw: cam.yaw,
                tilt_deg: cam.tilt_deg,
            });
        }
        let far = self.options.far_clip_m.unwrap_or(intr.max_depth_m);
        let far = if far.is_finite() && far > 0.0 {
            far
        } else {
            intr.max_depth_m
        };
        let near = self.options.near_clip_m.clamp(1e-4, far * 0.5);
        let view = View::new(cam, intr, near, far);
        if self.tri_buf.len() != n {
            self.tri_buf.resize(n, 0);
        }
        // The depth image doubles as the 1/z buffer; 1/far marks "nothing nearer than far".
        out.depth.fill(1.0 / far);
        self.stats = raster::draw(
            &self.scene,
            &view,
            self.options.cull_back_faces,
            out.depth,
            &mut self.tri_buf,
        );
        let rgb = self.options.rgb;
        shade::resolve(&self.scene, &self.noise, &view, intr, &self.tri_buf, out, rgb);
        Ok(())
    }
}

fn check_len(
    buffer: &'static str,
    got: usize,
    want: usize,
    intr: &CameraIntrinsics,
) -> Result<(), RenderError> {
    if got == want {
        Ok(())
    } else {
        Err(RenderError::BufferSize {
            buffer,
            got,
            want,
            width: intr.width,
            height: intr.height,
        })
    }
}

fn validate_intrinsics(intr: &CameraIntrinsics) -> Result<(), RenderError> {
    let reason = if intr.width == 0 || intr.height == 0 {
        "zero image size"
    } else if intr.width > 16384 || intr.height > 16384 {
        "image larger than 16384 pixels on a side"
    } else if !(intr.hfov_deg.is_finite() && intr.hfov_deg > 0.0 && intr.hfov_deg < 180.0) {
        "hfov out of (0, 180)"
    } else if !(intr.min_depth_m.is_finite() && intr.max_depth_m.is_finite()) {
        "non-finite depth range"
    } else if !(intr.min_depth_m >= 0.0 && intr.max_depth_m > intr.min_depth_m) {
        "depth range empty or negative"
    } else {
        return Ok(());
    };
    Err(RenderError::Intrinsics { reason })
}

/// Owned output images for one frame, for callers that do not manage their own buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
    pub instance: Vec<u16>,
    pub class: Vec<u8>,
}

impl Frame {
    /// Zeroed images for `intr`'s size.
    pub fn new(intr: &CameraIntrinsics) -> Frame {
        let n = intr.width as usize * intr.height as usize;
        Frame {
            width: intr.width,
            height: intr.height,
            rgb: vec![0; n * 3],
            depth: vec![0.0; n],
            instance: vec![0; n],
            class: vec![0; n],
        }
    }

    /// Borrows the images as a [`RenderOutput`].
    pub fn output(&mut self) -> RenderOutput<'_> {
        RenderOutput {
            rgb: &mut self.rgb,
            depth: &mut self.depth,
            instance: &mut self.instance,
            class: &mut self.class,
        }
    }

    /// Index of pixel `(col, row)`.
    pub fn idx(&self, col: u32, row: u32) -> usize {
        row as usize * self.width as usize + col as usize
    }
}
