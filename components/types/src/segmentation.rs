//! Perception output: a per-pixel category map plus a list of detections.

use crate::observation::MAX_PIXELS;
use crate::CapacityError;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Most detections one frame can report.
pub const MAX_DETECTIONS: usize = 64;
/// Category value of a pixel with no label.
pub const NO_CATEGORY: u8 = 255;

/// One detected object instance.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::Detection.v1")]
pub struct Detection {
    /// [`crate::Category`] id.
    pub category: u8,
    pub _pad: [u8; 3],
    /// Detector confidence in [0, 1].
    pub score: f32,
    /// Bounding box in pixels, inclusive min, exclusive max: x0, y0, x1, y1.
    pub bbox: [u16; 4],
    /// Pixels in the mask (pixels of `Segmentation::category` equal to `category` inside the box
    /// that belong to this detection).
    pub pixels: u32,
}

/// Perception output for one frame.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::Segmentation.v1")]
pub struct Segmentation {
    pub episode: u64,
    pub step: u32,
    pub width: u32,
    pub height: u32,
    pub num_detections: u32,
    pub detections: [Detection; MAX_DETECTIONS],
    /// Category id per pixel, [`NO_CATEGORY`] where nothing was detected.
    pub category: [u8; MAX_PIXELS],
}

impl Segmentation {
    pub fn new_boxed() -> Box<Segmentation> {
        let mut s: Box<Segmentation> = bytemuck::zeroed_box();
        s.clear(0, 0);
        s
    }

    /// Resets to an empty segmentation of the given size.
    pub fn clear(&mut self, width: usize, height: usize) {
        self.width = width as u32;
        self.height = height as u32;
        self.num_detections = 0;
        self.category.fill(NO_CATEGORY);
    }

    /// The detections; a count past the capacity is read as the capacity.
    pub fn detections(&self) -> &[Detection] {
        &self.detections[..(self.num_detections as usize).min(MAX_DETECTIONS)]
    }

    /// Appends a detection; over capacity is an error, never a silent truncation.
    pub fn push(&mut self, d: Detection) -> Result<(), CapacityError> {
        let n = self.num_detections as usize;
        if n >= MAX_DETECTIONS {
            return Err(CapacityError::Exceeded {
                what: "detections",
                got: n + 1,
                max: MAX_DETECTIONS,
            });
        }
        self.detections[n] = d;
        self.num_detections += 1;
        Ok(())
    }

    /// The used part of the category image (at most the capacity, whatever the header says).
    pub fn category_slice(&self) -> &[u8] {
        &self.category[..crate::observation::used_pixels(self.width, self.height)]
    }
}

impl core::fmt::Debug for Segmentation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Segmentation")
            .field("step", &self.step)
            .field("width", &self.width)
            .field("height", &self.height)
            .field("detections", &self.detections())
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_over_capacity_errors() {
        let mut s = Segmentation::new_boxed();
        for _ in 0..MAX_DETECTIONS {
            s.push(Detection::default()).unwrap();
        }
        assert!(s.push(Detection::default()).is_err());
    }
}
