//! The observation an agent receives each step: RGB-D, pose, camera tilt and goal.

use crate::geometry::{CameraIntrinsics, Pose};
use crate::CapacityError;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Largest image width any message can carry (habitat ObjectNav: 640).
pub const MAX_WIDTH: usize = 640;
/// Largest image height any message can carry (habitat ObjectNav: 480).
pub const MAX_HEIGHT: usize = 480;
pub const MAX_PIXELS: usize = MAX_WIDTH * MAX_HEIGHT;

/// One RGB-D frame plus the agent's proprioception. Images are row-major, `width x height`
/// used of the `MAX_WIDTH x MAX_HEIGHT` capacity (index `v * width + u`).
///
/// Nothing here is ground truth a real robot would lack: pose is GPS + compass relative to the
/// episode start, depth is metres with 0 meaning "no reading".
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::Observation.v1")]
pub struct Observation {
    pub episode: u64,
    pub step: u32,
    /// Goal category id (see [`crate::Category`], habitat task-id order).
    pub goal: u8,
    pub _pad: [u8; 3],
    /// CLOCK_MONOTONIC nanoseconds when the frame was captured.
    pub t_capture_ns: u64,
    pub camera: CameraIntrinsics,
    pub pose: Pose,
    /// Camera tilt in degrees, 0 = level, negative = looking down (steps of 30).
    pub tilt_deg: f32,
    pub rgb: [u8; MAX_PIXELS * 3],
    /// Metres; 0 = no reading (outside the sensor range).
    pub depth: [f32; MAX_PIXELS],
}

impl Observation {
    /// A zeroed observation on the heap (never on the stack: it is ~2.1 MB).
    pub fn new_boxed() -> Box<Observation> {
        bytemuck::zeroed_box()
    }

    /// Sets the image size after checking it against the capacities.
    pub fn set_size(&mut self, width: usize, height: usize) -> Result<(), CapacityError> {
        check_image_size(width, height)?;
        self.camera.width = width as u32;
        self.camera.height = height as u32;
        Ok(())
    }

    pub fn width(&self) -> usize {
        self.camera.width as usize
    }

    pub fn height(&self) -> usize {
        self.camera.height as usize
    }

    /// `width × height`, at most [`MAX_PIXELS`] whatever the header says.
    pub fn pixels(&self) -> usize {
        used_pixels(self.camera.width, self.camera.height)
    }

    pub fn rgb_slice(&self) -> &[u8] {
        &self.rgb[..self.pixels() * 3]
    }

    pub fn depth_slice(&self) -> &[f32] {
        &self.depth[..self.pixels()]
    }

    /// Copies all fields from `other` (in place, no stack temporaries).
    pub fn copy_from(&mut self, other: &Observation) {
        self.episode = other.episode;
        self.step = other.step;
        self.goal = other.goal;
        self.t_capture_ns = other.t_capture_ns;
        self.camera = other.camera;
        self.pose = other.pose;
        self.tilt_deg = other.tilt_deg;
        let n = other.pixels().min(MAX_PIXELS);
        self.rgb[..n * 3].copy_from_slice(&other.rgb[..n * 3]);
        self.depth[..n].copy_from_slice(&other.depth[..n]);
    }
}

/// `width × height` of a message's header, at most [`MAX_PIXELS`]: the part of its image arrays a
/// reader may slice, whatever another process wrote into the header.
pub fn used_pixels(width: u32, height: u32) -> usize {
    (width as usize).saturating_mul(height as usize).min(MAX_PIXELS)
}

/// Checks an image size against `MAX_WIDTH x MAX_HEIGHT`.
pub fn check_image_size(width: usize, height: usize) -> Result<(), CapacityError> {
    if width == 0 || width > MAX_WIDTH {
        return Err(CapacityError::Exceeded {
            what: "image width",
            got: width,
            max: MAX_WIDTH,
        });
    }
    if height == 0 || height > MAX_HEIGHT {
        return Err(CapacityError::Exceeded {
            what: "image height",
            got: height,
            max: MAX_HEIGHT,
        });
    }
    Ok(())
}

impl core::fmt::Debug for Observation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Observation")
            .field("episode", &self.episode)
            .field("step", &self.step)
            .field("goal", &self.goal)
            .field("camera", &self.camera)
            .field("pose", &self.pose)
            .field("tilt_deg", &self.tilt_deg)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacity_is_checked() {
        let mut o = Observation::new_boxed();
        assert!(o.set_size(640, 480).is_ok());
        assert!(o.set_size(641, 480).is_err());
        assert!(o.set_size(0, 10).is_err());
        o.set_size(160, 120).unwrap();
        assert_eq!(o.depth_slice().len(), 160 * 120);
    }
}
