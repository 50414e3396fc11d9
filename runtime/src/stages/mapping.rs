//! The mapping stage: Observation + Segmentation + pending false-target marks → MapView.
//!
//! Frontier path costs C(F_i) (paper Eq. 1) are geodesic on global steps (`step % cadence == 0`):
//! a Fast Marching field from the agent over the map window, computed with th-planner's solver
//! and the planner's traversibility rules. Between global steps (where the policy only re-reads
//! frontiers on events) they are Euclidean, which costs nothing. `[runtime]
//! geodesic_frontier_cost = false` makes them Euclidean always.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::FalseTargetMarks;
use th_mapping::{DistanceFieldCost, PathCostModel, SemanticMap};
use th_planner::LocalPlanner;
use th_types::{MapView, Observation, Segmentation};

/// Wraps the [`SemanticMap`] and the frontier extraction.
pub struct MappingStage {
    map: SemanticMap,
    /// Used only for its agent distance field (frontier costs).
    field: Option<LocalPlanner>,
    cadence: u32,
    episode: Option<u64>,
    /// Geodesic frontier-cost fields computed this episode.
    geodesic_steps: u64,
}

impl MappingStage {
    pub fn new(cfg: &AppConfig) -> Result<MappingStage, StageError> {
        let field = if cfg.runtime.geodesic_frontier_cost {
            Some(LocalPlanner::new(cfg.planner.clone())?)
        } else {
            None
        };
        Ok(MappingStage {
            map: SemanticMap::new(cfg.mapping.clone())?,
            field,
            cadence: cfg.cadence(),
            episode: None,
            geodesic_steps: 0,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.map.reset();
        if let Some(p) = self.field.as_mut() {
            p.reset();
        }
        self.episode = Some(start.episode);
        self.geodesic_steps = 0;
    }

    /// The semantic map (pictures, tests).
    pub fn map(&self) -> &SemanticMap {
        &self.map
    }

    /// How many geodesic cost fields were solved this episode.
    pub fn geodesic_steps(&self) -> u64 {
        self.geodesic_steps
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
        let res = self.map.geometry().resolution_m;
        let global = obs.step.is_multiple_of(self.cadence);
        let frontiers = match self.field.as_mut().filter(|_| global) {
            Some(planner) => {
                self.map.write_view(out, &[])?;
                match planner.agent_distance_field(out) {
                    Ok(field) => {
                        self.geodesic_steps += 1;
                        let cost = PathCostModel::new(
                            Some(DistanceFieldCost {
                                field,
                                origin_row: out.origin_row,
                                origin_col: out.origin_col,
                                metres_per_unit: res,
                            }),
                            res,
                        );
                        self.map.frontiers(&cost)
                    }
                    Err(e) => {
                        tracing::debug!(error = %e, "no geodesic field; Euclidean frontier costs this step");
                        self.map.frontiers(&PathCostModel::new(None, res))
                    }
                }
            }
            None => self.map.frontiers(&PathCostModel::new(None, res)),
        };
        self.map.write_view(out, &frontiers.frontiers)?;
        Ok(())
    }
}
