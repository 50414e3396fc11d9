//! The mapping stage: Observation + Segmentation + pending false-target marks → MapView.
//!
//! Frontier costs here are Euclidean. On global steps (`step % cadence == 0`) with
//! `[runtime] geodesic_frontier_cost` the view carries up to `MAX_FRONTIERS` candidates instead
//! of `frontier_max`: the policy stage re-costs them geodesically on its own deadline and keeps
//! the best `frontier_max` (see `stages::policy`).

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::FalseTargetMarks;
use th_mapping::{PathCostModel, SemanticMap};
use th_types::{MapView, Observation, Segmentation, MAX_FRONTIERS};

/// Wraps the [`SemanticMap`] and the frontier extraction.
pub struct MappingStage {
    map: SemanticMap,
    /// Publish frontier candidates on global steps (geodesic costs in the policy stage).
    candidates: bool,
    cadence: u32,
    episode: Option<u64>,
}

impl MappingStage {
    pub fn new(cfg: &AppConfig) -> Result<MappingStage, StageError> {
        Ok(MappingStage {
            map: SemanticMap::new(cfg.mapping.clone())?,
            candidates: cfg.runtime.geodesic_frontier_cost,
            cadence: cfg.cadence(),
            episode: None,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.map.reset();
        self.episode = Some(start.episode);
    }

    /// The semantic map (pictures, tests).
    pub fn map(&self) -> &SemanticMap {
        &self.map
    }

    /// Integrates one frame and writes the map view (in place). `marks` are the policy's
    /// false-target marks of the previous step, if any.
    pub fn step(
        &mut self,
        obs: &Observation,
        seg: &Segmentation,
        marks: Option<&FalseTargetMarks>,
        out: &mut MapView,
    ) -> Result<(), StageError> {
        if self.episode.is_none() {
            return Err(StageError::NotReset {
                stage: th_types::StageId::Mapping,
            });
        }
        if let Some(m) = marks.filter(|m| m.valid != 0 && m.episode == obs.episode) {
            let cells: Vec<(usize, usize)> = m
                .cells()
                .iter()
                .filter(|c| c[0] >= 0 && c[1] >= 0)
                .map(|c| (c[0] as usize, c[1] as usize))
                .filter(|&(r, c)| r < self.map.rows() && c < self.map.cols())
                .collect();
            self.map.mark_false_target(m.category, &cells)?;
        }
        self.map.update(obs, seg)?;
        let euclid = PathCostModel::new(None, self.map.geometry().resolution_m);
        let frontiers = if self.candidates && obs.step.is_multiple_of(self.cadence) {
            self.map.frontier_candidates(&euclid, MAX_FRONTIERS)
        } else {
            self.map.frontiers(&euclid)
        };
        self.map.write_view(out, &frontiers.frontiers)?;
        Ok(())
    }
}
