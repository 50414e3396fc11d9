//! The global-policy stage: MapView + Segmentation + GtFrame (for the simulated VLM sensor model
//! only) + the last ActionMsg → long-term goal, false-target marks, planner override, helper
//! counters.
//!
//! The policy is called every step: it re-checks the target every step and evaluates frontiers
//! on the `num_local_steps` cadence and on helper events itself (released L3MVN `main_llm_zeroshot.py`), so the
//! caller need not know which steps are global.
//!
//! Geodesic frontier costs C(F_i) (paper Eq. 1; `[runtime] geodesic_frontier_cost`) are computed
//! here, on global steps: a Fast Marching field from the agent over the map window (th-planner's
//! solver and traversibility rules) re-costs the mapping stage's Euclidean frontier candidates,
//! which are re-scored and cut to `frontier_max`. It is the costliest per-decision work, so it
//! runs on the policy's deadline (up to `policy_deadline_steps` steps in realtime mode), not on
//! the per-frame mapping stage's. Between global steps (where frontiers are only re-read on
//! helper events) costs stay Euclidean.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::{FalseTargetMarks, PlannerOverride, PolicyStats};
use th_mapping::{rerank_frontiers, DistanceFieldCost, MappingConfig};
use th_planner::LocalPlanner;
use th_policy::{GlobalPolicy, SensorFrame, StepInput};
use th_types::{ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation};

/// What one policy step produced besides the messages written in place.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PolicyOutput {
    /// `goal` holds a new long-term goal.
    pub new_goal: bool,
    /// `marks` holds a false-target mark for the mapping stage.
    pub marks: bool,
    /// `ovr` replaces the planner's action this step.
    pub overrides: bool,
}

/// Geodesic frontier costing on global steps (see the module docs).
struct GeodesicCosts {
    /// Used only for its agent distance field.
    field: LocalPlanner,
    mapping: MappingConfig,
    cadence: u32,
    /// The map view with the re-ranked frontiers, handed to the policy on global steps.
    view: Box<MapView>,
    /// Fields solved this episode.
    solved: u64,
}

impl GeodesicCosts {
    /// On a global step, `map` with geodesic frontiers (in `self.view`); otherwise `None`.
    fn apply(&mut self, map: &MapView) -> Option<&MapView> {
        if !map.step.is_multiple_of(self.cadence) {
            return None;
        }
        let field = match self.field.agent_distance_field(map) {
            Ok(f) => f,
            Err(e) => {
                tracing::debug!(error = %e, "no geodesic field; Euclidean frontier costs this step");
                return None;
            }
        };
        let cost = DistanceFieldCost {
            field,
            origin_row: map.origin_row,
            origin_col: map.origin_col,
            metres_per_unit: map.geometry.resolution_m,
        };
        let ranked = rerank_frontiers(
            map.frontiers(),
            (map.agent_row, map.agent_col),
            &cost,
            &self.mapping,
        );
        copy_view(&mut self.view, map);
        self.view.num_frontiers = 0;
        for f in ranked {
            // At most frontier_max <= MAX_FRONTIERS (checked by the mapping config).
            if self.view.push_frontier(f).is_err() {
                break;
            }
        }
        self.solved += 1;
        Some(&self.view)
    }
}

/// Copies the header and the used cells of `src` (frontiers are rewritten by the caller).
fn copy_view(dst: &mut MapView, src: &MapView) {
    dst.episode = src.episode;
    dst.step = src.step;
    dst.size = src.size;
    dst.origin_row = src.origin_row;
    dst.origin_col = src.origin_col;
    dst.geometry = src.geometry;
    dst.agent = src.agent;
    dst.agent_row = src.agent_row;
    dst.agent_col = src.agent_col;
    dst.tilt_deg = src.tilt_deg;
    let cells = src.cells_slice();
    dst.cells[..cells.len()].copy_from_slice(cells);
}

/// Wraps [`GlobalPolicy`].
pub struct PolicyStage {
    policy: GlobalPolicy,
    episode: Option<u64>,
    geodesic: Option<GeodesicCosts>,
}

impl PolicyStage {
    pub fn new(cfg: &AppConfig) -> Result<PolicyStage, StageError> {
        let geodesic = if cfg.runtime.geodesic_frontier_cost {
            Some(GeodesicCosts {
                field: LocalPlanner::new(cfg.planner.clone())?,
                mapping: cfg.mapping.clone(),
                cadence: cfg.cadence(),
                view: MapView::new_boxed(),
                solved: 0,
            })
        } else {
            None
        };
        let (scorer, fallback) = th_policy::factory::build_scorer(&cfg.policy)?;
        let verifier = super::second_look::build(cfg, cfg.policy.seed)?;
        Ok(PolicyStage {
            policy: GlobalPolicy::with_parts(cfg.policy.clone(), scorer, fallback, verifier)?,
            episode: None,
            geodesic,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.policy.reset(start.goal, start.episode);
        self.episode = Some(start.episode);
        if let Some(g) = self.geodesic.as_mut() {
            g.field.reset();
            g.solved = 0;
        }
    }

    /// How many geodesic frontier-cost fields were solved this episode.
    pub fn geodesic_steps(&self) -> u64 {
        self.geodesic.as_ref().map_or(0, |g| g.solved)
    }

    /// One policy step. `last` is the action executed at the previous step (`None` at step 0).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        map: &MapView,
        seg: &Segmentation,
        obs: &Observation,
        gt: &GtFrame,
        last: Option<&ActionMsg>,
        goal: &mut LongTermGoal,
        marks: &mut FalseTargetMarks,
        ovr: &mut PlannerOverride,
    ) -> Result<PolicyOutput, StageError> {
        let episode = self.episode.ok_or(StageError::NotReset {
            stage: th_types::StageId::Policy,
        })?;
        let map = match self.geodesic.as_mut() {
            Some(g) => g.apply(map).unwrap_or(map),
            None => map,
        };
        let inp = StepInput {
            step: map.step,
            map,
            last_action: last.map(|a| a.action()).transpose()?,
            planner: last.map(|a| a.status).unwrap_or_default(),
            seg: Some(seg),
            frame: SensorFrame {
                obs: Some(obs),
                gt: Some(gt),
            },
        };
        let d = self.policy.step(&inp, goal)?;
        marks.clear();
        if let Some(m) = &d.false_target {
            marks.set(episode, m.step, m.category.id(), &m.cells)?;
        }
        *ovr = PlannerOverride {
            episode,
            step: map.step,
            active: d.action_override.is_some() as u8,
            action: d.action_override.map(|a| a as u8).unwrap_or(0),
            new_goal: d.new_goal as u8,
            _pad: 0,
        };
        Ok(PolicyOutput {
            new_goal: d.new_goal,
            marks: d.false_target.is_some(),
            overrides: d.action_override.is_some(),
        })
    }

    /// This episode's helper counters.
    pub fn stats(&self, out: &mut PolicyStats) -> Result<(), StageError> {
        let c = self.policy.counters();
        out.set(self.episode.unwrap_or(0), c.iter().map(|(k, v)| (k.as_str(), *v)))?;
        Ok(())
    }

    /// This episode's helper counters by name.
    pub fn counters(&self) -> std::collections::BTreeMap<String, u64> {
        self.policy.counters()
    }
}
