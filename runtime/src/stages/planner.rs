//! The local-planner stage: MapView + LongTermGoal (+ the policy's override) → ActionMsg.
//!
//! Until the first long-term goal arrives the goal has kind `None` and the planner turns in
//! place. A planner error is not fatal: the planner has already written its safe action
//! (`TurnLeft`, `no_path = 1`), which is executed and counted.
//! The override (untrap routine, random-action baseline) replaces any action except STOP, so a
//! forced or deliberate STOP always ends the episode. It applies at its own step or, when the
//! policy's decision landed after the planner ran (realtime), at the next one, once.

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
    /// Step of the last override applied (each override is applied once).
    override_applied: Option<u32>,
}

impl PlannerStage {
    pub fn new(cfg: &AppConfig) -> Result<PlannerStage, StageError> {
        Ok(PlannerStage {
            planner: LocalPlanner::new(cfg.planner.clone())?,
            episode: None,
            errors: 0,
            override_applied: None,
        })
    }

    pub fn reset(&mut self, start: &EpisodeStart) {
        let (solves, reuses) = self.planner.field_reuse();
        tracing::debug!(solves, reuses, "planner distance fields so far (solved, reused)");
        self.planner.reset();
        self.episode = Some(start.episode);
        self.errors = 0;
        self.override_applied = None;
    }

    /// Planner errors this episode.
    pub fn errors(&self) -> u64 {
        self.errors
    }

    /// (plans that ran the FMM, plans that reused the previous distance field) so far.
    pub fn field_reuse(&self) -> (u64, u64) {
        self.planner.field_reuse()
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
        // An override is for its own step, or (realtime: the policy's decision landed after
        // the planner ran) the next one; each is applied once.
        let fresh = ovr.step == map.step || ovr.step.checked_add(1) == Some(map.step);
        let unused = self.override_applied.is_none_or(|s| ovr.step > s);
        if let Some(a) = ovr.action()?.filter(|_| fresh && unused) {
            if out.action() != Ok(Action::Stop) && a != Action::Stop {
                out.action = a as u8;
                self.planner.set_last_action(a);
                self.override_applied = Some(ovr.step);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use th_types::map_view::MAP_BIT_EXPLORED;
    use th_types::{MapGeometry, Pose, WINDOW_SIZE};

    fn view(step: u32) -> Box<MapView> {
        let mut v = MapView::new_boxed();
        v.episode = 3;
        v.step = step;
        v.size = WINDOW_SIZE as u32;
        v.origin_row = 240;
        v.origin_col = 240;
        v.geometry = MapGeometry::default();
        v.cells.fill(MAP_BIT_EXPLORED);
        let (row, col) = (480, 480);
        let (x, y) = v.geometry.cell_centre(row as usize, col as usize);
        v.agent = Pose::new(x, y, 0.0);
        v.agent_row = row;
        v.agent_col = col;
        v
    }

    fn ovr(step: u32, a: Action) -> PlannerOverride {
        PlannerOverride {
            episode: 3,
            step,
            active: 1,
            action: a as u8,
            new_goal: 0,
            _pad: 0,
        }
    }

    #[test]
    fn an_override_applies_at_its_step_or_the_next_one_once() {
        let mut st = PlannerStage::new(&AppConfig::default()).expect("planner");
        st.reset(&EpisodeStart {
            index: 0,
            episode: 3,
            goal: th_types::Category::Chair,
            max_steps: 500,
            scene_seed: 1,
        });
        // No long-term goal yet: the planner's own choice is to turn left.
        let goal = LongTermGoal::new_boxed();
        let mut run = |step: u32, o: &PlannerOverride| {
            let mut out = ActionMsg::default();
            st.step(&view(step), &goal, o, &mut out).expect("step");
            out.action().expect("a valid action")
        };
        assert_eq!(run(0, &PlannerOverride::default()), Action::TurnLeft);
        // On time.
        assert_eq!(run(1, &ovr(1, Action::MoveForward)), Action::MoveForward);
        // Still the latest sample a step later: already applied, not again.
        assert_eq!(run(2, &ovr(1, Action::MoveForward)), Action::TurnLeft);
        // Landed after the planner of its step ran (realtime): applied at the next step.
        assert_eq!(run(4, &ovr(3, Action::TurnRight)), Action::TurnRight);
        // Two steps old: stale.
        assert_eq!(run(7, &ovr(5, Action::MoveForward)), Action::TurnLeft);
    }
}
