//! The global-policy stage: MapView + Segmentation + GtFrame (for the simulated VLM sensor model
//! only) + the last ActionMsg → long-term goal, false-target marks, planner override, helper
//! counters.
//!
//! The policy is called every step: it re-checks the target every step and evaluates frontiers
//! on the `num_local_steps` cadence and on helper events itself (reference-code.md §10), so the
//! caller need not know which steps are global.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::{FalseTargetMarks, PlannerOverride, PolicyStats};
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

/// Wraps [`GlobalPolicy`].
pub struct PolicyStage {
    policy: GlobalPolicy,
    episode: Option<u64>,
}

impl PolicyStage {
    pub fn new(cfg: &AppConfig) -> Result<PolicyStage, StageError> {
        Ok(PolicyStage {
            policy: GlobalPolicy::new(cfg.policy.clone())?,
            episode: None,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.policy.reset(start.goal, start.episode);
        self.episode = Some(start.episode);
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
        let inp = StepInput {
            step: map.step,
            map,
            last_action: last.map(|a| a.action()),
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
        let c = self.policy.stats().counters();
        out.set(self.episode.unwrap_or(0), c.iter().map(|(k, v)| (k.as_str(), *v)))?;
        Ok(())
    }

    /// This episode's helper counters by name.
    pub fn counters(&self) -> std::collections::BTreeMap<String, u64> {
        self.policy.stats().counters()
    }
}
