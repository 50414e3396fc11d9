//! The [`Segmenter`] interface of the perception stage, its config and its constructor.

use crate::coco_assemble::{CocoAssembly, CocoModel, CocoSegmenter};
use crate::detector::{CocoDetector, DetectorConfig};
use crate::error::PerceptionError;
use crate::sim_config::SimulatedDetectorConfig;
use crate::sim_detector::SimulatedDetector;
use serde::{Deserialize, Serialize};
use th_types::{GtFrame, Observation, Segmentation};

/// One RGB-D frame → per-pixel category map + detections (paper §III-B: semantic segmentation
/// feeding the semantic map).
///
/// `gt` is the ground truth of the same step. Only named sensor models (the
/// [`SimulatedDetector`]) read it, and they fail with [`PerceptionError::MissingGroundTruth`]
/// without it; real detectors ignore it. Implementations write `out` in place (cleared to the
/// frame size first) and never panic on bad input.
pub trait Segmenter: Send {
    /// Short backend name for logs ("simulated", "coco").
    fn name(&self) -> &'static str;
    /// Whether `segment` needs `gt` (the runtime then fetches it from the Oracle each step).
    fn needs_ground_truth(&self) -> bool;
    /// Segments one frame.
    fn segment(
        &mut self,
        obs: &Observation,
        gt: Option<&GtFrame>,
        out: &mut Segmentation,
    ) -> Result<(), PerceptionError>;
}

/// Which segmenter the perception stage runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The [`SimulatedDetector`] sensor model over the world's ground truth (default).
    Simulated,
    /// A COCO-80 neural detector on the camera's colour image: the shipped one configured in
    /// `[perception.coco]` ([`CocoDetector`]), or any [`CocoModel`].
    Coco,
}

/// `[perception]` config section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionConfig {
    /// Which segmenter to run.
    pub backend: Backend,
    /// A plugged-in [`CocoModel`] (Mask R-CNN-like): minimum detection score, in [0, 1]
    /// (released L3MVN `constants.py`, `arguments.py`: `sem_pred_prob_thr` = 0.9). The shipped
    /// detectors use `coco.score_threshold`; the simulated detector's misses come from its own model.
    pub score_threshold: f32,
    /// COCO backend: use instance masks where the model gives them (false = fill boxes).
    pub use_masks: bool,
    /// The simulated detector's error model.
    pub simulated: SimulatedDetectorConfig,
    /// The shipped COCO detector (backend = "coco").
    pub coco: DetectorConfig,
    /// The Detection Helper's image verifier (`policy.verifier = "second_look"`).
    pub second_look: crate::second_look::SecondLookConfig,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        PerceptionConfig {
            backend: Backend::Simulated,
            score_threshold: 0.9,
            use_masks: true,
            simulated: SimulatedDetectorConfig::default(),
            coco: DetectorConfig::default(),
            second_look: Default::default(),
        }
    }
}

impl PerceptionConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let t = self.score_threshold;
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(PerceptionError::config(
                "score_threshold",
                t,
                "must be a score in [0, 1]",
            ));
        }
        self.simulated.validate()?;
        self.second_look.validate()?;
        self.coco.validate()
    }

    /// The box → segmentation options of the COCO backend.
    pub fn coco_assembly(&self) -> CocoAssembly {
        CocoAssembly {
            score_threshold: self.score_threshold,
            use_masks: self.use_masks,
            depth_cut: Some(self.coco.depth_cut),
        }
    }
}

/// Builds the configured segmenter. The COCO backend loads the shipped detector of
/// `[perception.coco]` (an error naming `scripts/fetch_models.sh --detector` when its files are
/// missing).
pub fn build_segmenter(cfg: &PerceptionConfig) -> Result<Box<dyn Segmenter>, PerceptionError> {
    cfg.validate()?;
    match cfg.backend {
        Backend::Simulated => Ok(Box::new(SimulatedDetector::new(cfg.simulated.clone())?)),
        Backend::Coco => {
            let det = CocoDetector::load(&cfg.coco)?;
            tracing::info!("perception: {} on {}", cfg.coco.model.name(), det.engine_name());
            let opts = CocoAssembly {
                score_threshold: cfg.coco.min_score_threshold(),
                ..cfg.coco_assembly()
            };
            Ok(Box::new(CocoSegmenter::new(Box::new(det), opts)))
        }
    }
}

/// Builds the configured segmenter, using `model` when the backend is `coco`.
pub fn build_segmenter_with_model(
    cfg: &PerceptionConfig,
    model: Box<dyn CocoModel>,
) -> Result<Box<dyn Segmenter>, PerceptionError> {
    cfg.validate()?;
    match cfg.backend {
        Backend::Simulated => build_segmenter(cfg),
        Backend::Coco => Ok(Box::new(CocoSegmenter::new(model, cfg.coco_assembly()))),
    }
}
