//! Typed errors of the perception stage.

use th_types::CapacityError;

/// Why a frame could not be segmented or a segmenter could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    #[error(
        "the simulated detector needs the ground-truth frame of this step; pass Some(&GtFrame) from the \
         environment's Oracle, or choose a backend that does not need ground truth"
    )]
    MissingGroundTruth,
    #[error(
        "ground-truth frame is {gt_width}x{gt_height} but the observation is {obs_width}x{obs_height}; \
         render both at the same resolution"
    )]
    SizeMismatch {
        obs_width: usize,
        obs_height: usize,
        gt_width: usize,
        gt_height: usize,
    },
    #[error(
        "ground-truth frame is for episode {gt_episode} step {gt_step} but the observation is episode \
         {obs_episode} step {obs_step}; fetch the GtFrame right after the step that produced the \
         observation (or set simulated.check_frame_ids = false)"
    )]
    FrameMismatch {
        obs_episode: u64,
        obs_step: u32,
        gt_episode: u64,
        gt_step: u32,
    },
    #[error("bad image size: {0}")]
    Capacity(#[from] CapacityError),
    #[error("invalid perception config: {field} = {value}: {reason}; fix config/perception.toml")]
    InvalidConfig {
        field: String,
        value: String,
        reason: &'static str,
    },
    #[error(
        "mask {index} has {got} bytes but a {width}x{height} frame needs {expected}; give full-image \
         masks (one byte per pixel, nonzero = inside)"
    )]
    MaskSize {
        index: usize,
        got: usize,
        expected: usize,
        width: usize,
        height: usize,
    },
    #[error("detection refers to mask {index} but the output holds {masks} masks; push the mask first")]
    MissingMask { index: usize, masks: usize },
    #[error("backend '{backend}' cannot be built from config alone: {hint}")]
    BackendUnavailable {
        backend: &'static str,
        hint: &'static str,
    },
    #[error("detector model failed: {0}")]
    Model(String),
    /// The model file is in none of the data folders (the message lists them and the set-up step).
    #[error(transparent)]
    ModelMissing(th_types::data_files::NotFound),
    /// `engine = "ort"` and the ONNX Runtime library is in none of the data folders.
    #[error(transparent)]
    LibraryMissing(th_types::data_files::NotFound),
    #[error(
        "detector model {path} cannot be used: {reason}; rerun `bash scripts/fetch_models.sh --detector` \
         to rebuild it, or set [perception.coco] engine / model_dir"
    )]
    ModelFile { path: String, reason: String },
    #[error(
        "ONNX Runtime library {path} cannot be loaded: {reason}; run `bash scripts/fetch_models.sh \
         --detector` (it ships onnxruntime 1.32.0), or set [perception.coco] engine = \"tract\""
    )]
    RuntimeLibrary { path: String, reason: String },
    #[error("detector model has unexpected outputs: expected {what}, got shapes {got}; use the files made by scripts/fetch_models.sh --detector")]
    ModelShape { what: String, got: String },
    #[error("RGB image has {got} bytes but a {width}x{height} frame needs width*height*3")]
    ImageBytes { got: usize, width: usize, height: usize },
}

impl PerceptionError {
    pub(crate) fn config(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: &'static str,
    ) -> Self {
        PerceptionError::InvalidConfig {
            field: field.into(),
            value: value.to_string(),
            reason,
        }
    }
}
