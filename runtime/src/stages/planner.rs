//! The local-planner stage: MapView + LongTermGoal (+ the policy's override) → ActionMsg.
//!
//! Until the first long-term goal arrives the goal has kind `None` and the planner turns in
//! place. A planner error is not fatal: the planner has already written its safe action
//! (`TurnLeft`, `no_path = 1`), which is executed and counted.
//! The override (untrap routine, random-action baseline) replaces any action except STOP, so a
//! forced or deliberate STOP always ends the episode.

use super::{EpisodeStart, StageError};
use crate::config::AppConfig;
use crate::messages::PlannerOverride;
use th_planner::LocalPlanner;
use th_types::{Action, ActionMsg, LongTermGoal, MapView};

/// Wraps [`LocalPlanner`].
pub struct PlannerStage {
    planner: LocalPlanner,
    episode: Option<u64>,
    /// Planner errors this episode (each one executed the safe action).
    errors: u64,
}

impl PlannerStage {
    pub fn new(cfg: &AppConfig) -> Result<PlannerStage, StageError> {
        Ok(PlannerStage {
            planner: LocalPlanner::new(cfg.planner.clone())?,
            episode: None,
            errors: 0,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        self.planner.reset();
        self.episode = Some(start.episode);
        self.errors = 0;
    }

    /// Planner errors this episode.
    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// Plans one step into `out` (in place).
    pub fn step(
        &mut self,
        map: &MapView,
        goal: &LongTermGoal,
        ovr: &PlannerOverride,
        out: &mut ActionMsg,
    ) -> Result<(), StageError> {
        if self.episode.is_none() {
            return Err(StageError::NotReset {
                stage: th_types::StageId::Planner,
            });
        }
        if let Err(e) = self.planner.plan(map, goal, out) {
            self.errors += 1;
            tracing::debug!(step = map.step, error = %e, "planner fell back to the safe action");
        }
        if let Some(a) = ovr.action().filter(|_| ovr.step == map.step) {
            if out.action() != Action::Stop && a != Action::Stop {
                out.action = a as u8;
                self.planner.set_last_action(a);
            }
        }
        Ok(())
    }
}
