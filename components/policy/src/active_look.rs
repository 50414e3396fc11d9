//! The active second look (`[policy.active_look]`, docs/detection.md "The active second look"):
//! when target-centric fusion holds an object it cannot decide on (the verifier was unsure, or
//! its confidence lies between release and commit), the policy may walk towards it to look again
//! from closer, then return to exploration.
//!
//! A look makes the object's centroid the long-term goal ([`th_types::GoalKind::Verify`]; the
//! planner never stops there). It ends when the object is decided (committed or rejected), when
//! the verifier answered about it from within `view_distance_m`, or after `step_budget` steps.
//! Each object gets at most `max_looks_per_object` looks, and an object farther than the budget
//! can walk (`step_budget` forward steps in a straight line) gets none, so looks cannot loop.
//! After CogNav's candidate-checking state (2025): confirm a candidate before committing to it.

use crate::fusion::TargetFusion;
use crate::fusion_config::FusionConfig;
use crate::goal_state::cell_dist;
use crate::stats::HelperStats;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use th_types::MapView;

/// `[policy.active_look]`. All values are our choice (no paper value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActiveLookConfig {
    /// Off = undecided objects wait for the exploration to pass by them again.
    pub enabled: bool,
    /// Looks one object may get in an episode, count.
    pub max_looks_per_object: u32,
    /// Steps a look may take, count >= 1.
    pub step_budget: u32,
    /// An answer from within this distance of the object ends the look, metres; objects nearer
    /// than this get no look (the agent is already there).
    pub view_distance_m: f32,
    /// Forward step length used to tell whether an object is within the budget, metres.
    pub step_m: f32,
}

impl Default for ActiveLookConfig {
    fn default() -> Self {
        ActiveLookConfig {
            enabled: false,
            max_looks_per_object: 2,
            step_budget: 40,
            view_distance_m: 1.2,
            step_m: 0.25,
        }
    }
}

impl ActiveLookConfig {
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.step_budget >= 1
            && self.view_distance_m.is_finite()
            && self.view_distance_m > 0.0
            && self.step_m.is_finite()
            && self.step_m > 0.0;
        if ok {
            Ok(())
        } else {
            Err("active_look: step_budget must be >= 1, view_distance_m and step_m positive metres".into())
        }
    }
}

/// What a look asks of the policy this step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LookDecision {
    /// No look on: go on as usual.
    Idle,
    /// Walk towards this global cell (the object's centroid).
    Go(i32, i32),
    /// A look just ended: re-evaluate the frontiers now.
    Ended,
}

#[derive(Debug, Clone, Copy)]
struct Look {
    object: u32,
    started: u32,
    answers_at_start: u32,
}

/// The active look's state over one episode.
#[derive(Debug, Clone, Default)]
pub struct ActiveLook {
    current: Option<Look>,
    used: HashMap<u32, u32>,
}

impl ActiveLook {
    pub fn reset(&mut self) {
        *self = ActiveLook::default();
    }

    /// Whether a look is on.
    pub fn active(&self) -> bool {
        self.current.is_some()
    }

    /// One step: continues, ends or starts a look.
    pub fn step(
        &mut self,
        step: u32,
        map: &MapView,
        fusion: &TargetFusion,
        fcfg: &FusionConfig,
        cfg: &ActiveLookConfig,
        stats: &mut HelperStats,
    ) -> LookDecision {
        let dist_m = |cell: (i32, i32)| {
            cell_dist(map.agent_row, map.agent_col, cell.0, cell.1) * map.geometry.resolution_m
        };
        if let Some(look) = self.current {
            let centre = fusion.centroid(look.object);
            let decided = !fusion.undecided(look.object, fcfg);
            let answered_close = fusion.object(look.object).is_some_and(|o| {
                o.answers > look.answers_at_start && centre.is_some_and(|c| dist_m(c) <= cfg.view_distance_m)
            });
            let expired = step >= look.started.saturating_add(cfg.step_budget);
            match centre {
                Some(c) if !decided && !answered_close && !expired => {
                    stats.active_look_steps += 1;
                    return LookDecision::Go(c.0, c.1);
                }
                _ => {
                    self.current = None;
                    if decided {
                        stats.active_looks_decided += 1;
                    } else if expired {
                        stats.active_looks_expired += 1;
                    }
                    return LookDecision::Ended;
                }
            }
        }
        let reach_m = cfg.step_budget as f32 * cfg.step_m;
        let pick = fusion.look_candidates(fcfg).into_iter().find(|&(id, c)| {
            let d = dist_m(c);
            self.used.get(&id).copied().unwrap_or(0) < cfg.max_looks_per_object
                && d > cfg.view_distance_m
                && d <= reach_m
        });
        let Some((id, c)) = pick else {
            return LookDecision::Idle;
        };
        *self.used.entry(id).or_default() += 1;
        self.current = Some(Look {
            object: id,
            started: step,
            answers_at_start: fusion.object(id).map_or(0, |o| o.answers),
        });
        stats.active_looks += 1;
        stats.active_look_steps += 1;
        LookDecision::Go(c.0, c.1)
    }
}
