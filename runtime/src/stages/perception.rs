//! The perception stage: Observation (+ GtFrame for the simulated detector) → Segmentation.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use th_perception::{build_segmenter, Segmenter};
use th_types::{GtFrame, Observation, Segmentation};

/// Wraps the configured [`Segmenter`].
pub struct PerceptionStage {
    segmenter: Box<dyn Segmenter>,
    episode: Option<u64>,
}

impl PerceptionStage {
    pub fn new(cfg: &AppConfig) -> Result<PerceptionStage, StageError> {
        Ok(PerceptionStage {
            segmenter: build_segmenter(&cfg.perception)?,
            episode: None,
        })
    }

    /// Whether `step` reads the ground-truth frame (the transport then has to carry it).
    pub fn needs_ground_truth(&self) -> bool {
        self.segmenter.needs_ground_truth()
    }

    pub fn name(&self) -> &'static str {
        self.segmenter.name()
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.episode = Some(start.episode);
    }

    /// Segments one frame into `out` (in place).
    pub fn step(
        &mut self,
        obs: &Observation,
        gt: &GtFrame,
        out: &mut Segmentation,
    ) -> Result<(), StageError> {
        if self.episode.is_none() {
            return Err(StageError::NotReset {
                stage: th_types::StageId::Perception,
            });
        }
        let gt = self.segmenter.needs_ground_truth().then_some(gt);
        self.segmenter.segment(obs, gt, out)?;
        out.episode = obs.episode;
        out.step = obs.step;
        Ok(())
    }
}
