//! `[perception.coco]`: which COCO detector runs, on which engine, and how its boxes become masks.

use crate::error::PerceptionError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use th_types::data_files::{self, DataItem, NotFound};

/// The detector models' folder in a data folder (`scripts/fetch_models.sh --detector` fills the
/// repository's).
pub const DETECTOR_MODELS: DataItem = DataItem {
    what: "detector model folder",
    rel: "models/detector",
    key: "[perception.coco] model_dir",
    get: "run `bash scripts/fetch_models.sh --detector` once to fetch and convert the models",
    system: None,
};

/// The ONNX Runtime library in a data folder (put there by the same script).
pub const ORT_LIBRARY: DataItem = DataItem {
    what: "ONNX Runtime library",
    rel: "models/onnxruntime/libonnxruntime.so.1.32.0",
    key: "[perception.coco] ort_library",
    get: "run `bash scripts/fetch_models.sh --detector` once (it ships onnxruntime 1.32.0), or set \
          [perception.coco] engine = \"tract\"",
    system: None,
};

/// Which shipped COCO-80 detector runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorModel {
    /// NanoDet-m, 416x416 NCHW, GFL heads decoded here (`nanodet.onnx`).
    Nanodet,
    /// CenterNet with a MobileNetV3 backbone, 512x512 NHWC, top-k decoded in the graph (`centernet.onnx`).
    Centernet,
}

impl DetectorModel {
    pub fn file_name(self) -> &'static str {
        match self {
            DetectorModel::Nanodet => "nanodet.onnx",
            DetectorModel::Centernet => "centernet.onnx",
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            DetectorModel::Nanodet => "nanodet",
            DetectorModel::Centernet => "centernet",
        }
    }

    /// Square input side, pixels.
    pub fn input_side(self) -> usize {
        match self {
            DetectorModel::Nanodet => 416,
            DetectorModel::Centernet => 512,
        }
    }
}

/// Which inference engine runs the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EngineKind {
    /// ONNX Runtime when its library is present, else tract.
    Auto,
    /// ONNX Runtime only (error when the library is missing).
    Ort,
    /// tract (pure Rust, single-threaded, about 4x slower).
    Tract,
}

/// NanoDet input normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NanodetInput {
    /// BGR, (v - mean) / std with NanoDet's training values (RangiLyu/nanodet `config/nanodet-m.yml`
    /// `normalize: [[103.53, 116.28, 123.675], [57.375, 57.12, 58.395]]`).
    BgrMeanStd,
    /// RGB / 255 (the TF.js wrapper's preprocessing).
    RgbUnit,
}

/// Box → mask rule (no segmentation model ships): the pixels of the box whose depth lies within
/// `band_m` of a reference depth, the `percentile` of the valid depths in the box's central
/// `core_fraction` (a depth-based foreground cut). A box with no valid depth in its core keeps
/// every pixel (mapping ignores invalid depth anyway).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepthCut {
    /// false = fill the whole box.
    pub enabled: bool,
    /// Reference depth = this quantile of the core's valid depths, in [0, 1].
    pub percentile: f32,
    /// Half-width of the depth band around the reference, metres (> 0).
    pub band_m: f32,
    /// Side of the central core as a fraction of the box side, in (0, 1].
    pub core_fraction: f32,
}

impl Default for DepthCut {
    fn default() -> Self {
        DepthCut {
            enabled: true,
            percentile: 0.3,
            band_m: 0.5,
            core_fraction: 0.5,
        }
    }
}

/// `[perception.coco]` config section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    pub model: DetectorModel,
    /// Folder holding `nanodet.onnx` / `centernet.onnx` (made by `scripts/fetch_models.sh --detector`);
    /// empty (the default): [`DETECTOR_MODELS`] in the data folders (`th_types::data_files`).
    pub model_dir: String,
    pub engine: EngineKind,
    /// ONNX Runtime shared library (from the PyPI `onnxruntime` 1.32.0 wheel, put there by the same
    /// script); empty (the default): [`ORT_LIBRARY`] in the data folders.
    pub ort_library: String,
    /// Intra-op threads of the detector (the perception stage's thread budget), >= 1 (our
    /// choice: 2; in the realtime runtime 1 thread gives a 71 ms p99 and budget misses, 2 give 50 ms).
    pub threads: usize,
    /// Minimum score of a kept box, in [0, 1] (our choice, from `trihelper bench detector`'s two thresholds).
    pub score_threshold: f32,
    /// Per-category minimum scores that replace `score_threshold` for boxes of that category
    /// (category name → score in [0, 1]; empty = one threshold for all). Chosen on the bench
    /// frames by `trihelper bench detector --choose-thresholds` (docs/detection.md).
    pub class_score_thresholds: BTreeMap<String, f32>,
    /// Class-wise NMS IoU threshold, in (0, 1] (NanoDet's `nms` `iou_threshold` 0.6).
    pub nms_iou: f32,
    /// At most this many boxes per frame after NMS (NanoDet's `max_per_img` 100).
    pub max_detections: usize,
    pub nanodet_input: NanodetInput,
    pub depth_cut: DepthCut,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            model: DetectorModel::Nanodet,
            model_dir: String::new(),
            engine: EngineKind::Auto,
            ort_library: String::new(),
            threads: 2,
            score_threshold: 0.3,
            class_score_thresholds: BTreeMap::new(),
            nms_iou: 0.6,
            max_detections: 100,
            nanodet_input: NanodetInput::BgrMeanStd,
            depth_cut: DepthCut::default(),
        }
    }
}

impl DetectorConfig {
    /// The minimum score of a kept box of category `c` (`None`: a class with no category).
    pub fn threshold_for(&self, c: Option<th_types::Category>) -> f32 {
        c.and_then(|c| self.class_score_thresholds.get(c.name()).copied())
            .unwrap_or(self.score_threshold)
    }

    /// The lowest threshold of any category: the detector decodes boxes down to it.
    pub fn min_score_threshold(&self) -> f32 {
        self.class_score_thresholds
            .values()
            .copied()
            .fold(self.score_threshold, f32::min)
    }

    /// The threshold of every goal category, by name (a miss model's provenance).
    pub fn goal_thresholds(&self) -> BTreeMap<String, f32> {
        th_types::Category::GOALS
            .iter()
            .map(|&c| (c.name().to_string(), self.threshold_for(Some(c))))
            .collect()
    }

    pub fn validate(&self) -> Result<(), PerceptionError> {
        let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        for (name, &t) in &self.class_score_thresholds {
            if th_types::Category::from_name(name).is_none() {
                return Err(PerceptionError::config(
                    "coco.class_score_thresholds",
                    name,
                    "is not a category name (chair, bed, plant, toilet, tv_monitor, sofa, ...)",
                ));
            }
            if !unit(t) {
                return Err(PerceptionError::config(
                    "coco.class_score_thresholds",
                    format!("{name} = {t}"),
                    "must be a score in [0, 1]",
                ));
            }
        }
        if !unit(self.score_threshold) {
            return Err(PerceptionError::config(
                "coco.score_threshold",
                self.score_threshold,
                "must be in [0, 1]",
            ));
        }
        if !(unit(self.nms_iou) && self.nms_iou > 0.0) {
            return Err(PerceptionError::config(
                "coco.nms_iou",
                self.nms_iou,
                "must be in (0, 1]",
            ));
        }
        if self.threads == 0 || self.threads > 64 {
            return Err(PerceptionError::config(
                "coco.threads",
                self.threads,
                "must be in 1..=64",
            ));
        }
        if self.max_detections == 0 {
            return Err(PerceptionError::config(
                "coco.max_detections",
                self.max_detections,
                "must be >= 1",
            ));
        }
        let c = &self.depth_cut;
        if !unit(c.percentile) {
            return Err(PerceptionError::config(
                "coco.depth_cut.percentile",
                c.percentile,
                "must be in [0, 1]",
            ));
        }
        if !(c.band_m.is_finite() && c.band_m > 0.0) {
            return Err(PerceptionError::config(
                "coco.depth_cut.band_m",
                c.band_m,
                "must be > 0 metres",
            ));
        }
        if !(unit(c.core_fraction) && c.core_fraction > 0.0) {
            return Err(PerceptionError::config(
                "coco.depth_cut.core_fraction",
                c.core_fraction,
                "must be in (0, 1]",
            ));
        }
        Ok(())
    }

    /// Path of the configured model file: in `model_dir` when set, else in the first data folder
    /// that holds it. The error lists every place looked in.
    pub fn locate_model(&self) -> Result<PathBuf, NotFound> {
        let file = self.model.file_name();
        data_files::locate(&DETECTOR_MODELS, &self.model_dir, file).map(|dir| dir.join(file))
    }

    /// Path of the ONNX Runtime library: `ort_library` when set, else the first data folder's.
    pub fn locate_ort_library(&self) -> Result<PathBuf, NotFound> {
        data_files::locate(&ORT_LIBRARY, &self.ort_library, "")
    }
}
