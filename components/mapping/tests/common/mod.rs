//! Helpers shared by the integration tests.
#![allow(dead_code)]

use th_mapping::synth::SynthScene;
use th_mapping::{MappingConfig, SemanticMap};
use th_types::{CameraIntrinsics, Observation, Pose, Segmentation};

pub fn frame() -> (Box<Observation>, Box<Segmentation>) {
    (Observation::new_boxed(), Segmentation::new_boxed())
}

pub fn map(cfg: MappingConfig) -> SemanticMap {
    SemanticMap::new(cfg).expect("valid config")
}

pub fn cam(w: u32, h: u32) -> CameraIntrinsics {
    CameraIntrinsics {
        width: w,
        height: h,
        ..CameraIntrinsics::default()
    }
}

/// Renders `scene` (plus an optional plane) into fresh buffers.
pub fn render(
    scene: &SynthScene,
    cam: &CameraIntrinsics,
    pose: Pose,
    tilt: f32,
    plane: Option<[f32; 4]>,
) -> (Box<Observation>, Box<Segmentation>) {
    let (mut o, mut s) = frame();
    scene
        .render_with(cam, pose, tilt, &mut o, &mut s, plane)
        .expect("render");
    (o, s)
}
