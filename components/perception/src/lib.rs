//! Perception stage of TriHelper-RT (paper §III-B: semantic segmentation of each RGB-D frame).
//!
//! * [`Segmenter`]: one RGB-D frame → per-pixel category map + detections
//!   ([`th_types::Segmentation`]), written in place.
//! * [`SimulatedDetector`]: the embedded world's default segmenter, a named sensor model over
//!   the world's ground truth with a documented, seeded error model ([`SimulatedDetectorConfig`]):
//!   distance/occlusion misses, partial masks, sticky look-alike confusions, spurious detections.
//! * COCO-80 support for a real neural detector: [`COCO_TO_CATEGORY`], [`coco_to_segmentation`],
//!   [`CocoModel`] and [`CocoSegmenter`]; the shipped detectors ([`CocoDetector`]: NanoDet-m,
//!   CenterNet) on ONNX Runtime or tract, with boxes cut to masks by depth ([`depth_cut`]).
//! * [`PerceptionConfig`] (`[perception]` in `config/perception.toml`) and [`build_segmenter`].

#![forbid(unsafe_code)]

pub mod coco;
pub mod coco_assemble;
pub mod depth_cut;
pub mod detector;
pub mod error;
pub mod second_look;
mod seeding;
pub mod segmenter;
pub mod sim_config;
pub mod sim_detector;
mod sim_instances;
mod sim_spurious;

pub use coco::{coco_name, coco_to_category, COCO_NAMES, COCO_NUM_CLASSES, COCO_TO_CATEGORY};
pub use coco_assemble::{
    coco_to_segmentation, coco_to_segmentation_with_depth, CocoAssembly, CocoBox, CocoModel, CocoOutput,
    CocoSegmenter,
};
pub use detector::{CocoDetector, DetectorConfig, DetectorModel, EngineKind};
pub use error::PerceptionError;
pub use second_look::{Look, SecondLook, SecondLookAnswer, SecondLookConfig};
pub use segmenter::{build_segmenter, build_segmenter_with_model, Backend, PerceptionConfig, Segmenter};
pub use sim_config::{default_confusions, default_size_priors, SimulatedDetectorConfig};
pub use sim_detector::{FrameStats, SimulatedDetector};
