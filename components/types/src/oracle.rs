//! Ground truth for named sensor models and metrics only (never read by the agent directly).

use crate::observation::MAX_PIXELS;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Per-pixel ground truth of one rendered frame, aligned with the [`crate::Observation`] of the
/// same step. Only the simulated detector and simulated VLM (named sensor models) consume it.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::GtFrame.v1")]
pub struct GtFrame {
    pub episode: u64,
    pub step: u32,
    pub width: u32,
    pub height: u32,
    pub _pad: u32,
    /// Instance id per pixel (0 = no instance / structure).
    pub instance: [u16; MAX_PIXELS],
    /// [`crate::ObjectClass`] id per pixel (0 = none).
    pub class: [u8; MAX_PIXELS],
}

impl GtFrame {
    pub fn new_boxed() -> Box<GtFrame> {
        bytemuck::zeroed_box()
    }

    /// `width × height`, at most [`crate::MAX_PIXELS`] whatever the header says.
    pub fn pixels(&self) -> usize {
        crate::observation::used_pixels(self.width, self.height)
    }
}

impl core::fmt::Debug for GtFrame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("GtFrame")
            .field("episode", &self.episode)
            .field("step", &self.step)
            .field("width", &self.width)
            .field("height", &self.height)
            .finish_non_exhaustive()
    }
}
