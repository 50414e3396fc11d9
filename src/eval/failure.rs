//! Failure classes of an episode: mutually exclusive, decided in this order (released code's
//! taxonomy, released L3MVN `main_llm_zeroshot.py`plus the "ended stuck" extension of issue 7):
//!
//! 1. `success`: habitat success (STOP with DTG < 0.1 m).
//! 2. `collision`: STOP forced by the planner's replan limit (`replan_count > 50`, TriHelper;
//!    26 for L3MVN), or the step limit was reached while the agent had made no progress over the
//!    last `no_progress_steps` steps (stayed within `no_progress_radius_m` of its final spot).
//! 3. `detection`: the agent called STOP on its own, but not at a goal viewpoint.
//! 4. `exploration`: the step limit was reached without STOP (and not stuck). An episode the
//!    world ended on its own (`env_ended`: an external peer's own step limit, say) is classed
//!    as one that reached the step limit, `collision` when stuck at its end.
//! 5. `error`: a stage failed (fail-stop overrun policy or a stage error); not a navigation
//!    failure, reported separately.

use serde::{Deserialize, Serialize};
use trihelper_runtime::config::EvalConfig;
use trihelper_runtime::record::{EpisodeRecord, StopReason};

/// The class of one finished episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureClass {
    Success,
    Collision,
    Detection,
    Exploration,
    Error,
}

impl FailureClass {
    pub const ALL: [FailureClass; 5] = [
        FailureClass::Success,
        FailureClass::Collision,
        FailureClass::Detection,
        FailureClass::Exploration,
        FailureClass::Error,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FailureClass::Success => "success",
            FailureClass::Collision => "collision",
            FailureClass::Detection => "detection",
            FailureClass::Exploration => "exploration",
            FailureClass::Error => "error",
        }
    }
}

/// Classifies a finished episode (see the module docs for the rules).
pub fn classify(rec: &EpisodeRecord, cfg: &EvalConfig) -> FailureClass {
    classify_parts(
        rec.metrics.success,
        rec.stop_reason,
        rec.steps_without_progress,
        cfg,
    )
}

/// [`classify`] on the deciding fields.
pub fn classify_parts(success: bool, stop: StopReason, still_steps: u32, cfg: &EvalConfig) -> FailureClass {
    if success {
        return FailureClass::Success;
    }
    match stop {
        StopReason::Failed => FailureClass::Error,
        StopReason::ReplanLimit => FailureClass::Collision,
        StopReason::AgentStop => FailureClass::Detection,
        StopReason::StepLimit | StopReason::EnvEnded if still_steps >= cfg.no_progress_steps => {
            FailureClass::Collision
        }
        StopReason::StepLimit | StopReason::EnvEnded => FailureClass::Exploration,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_are_exclusive_and_ordered() {
        let c = EvalConfig::default();
        use FailureClass as F;
        use StopReason as S;
        assert_eq!(classify_parts(true, S::AgentStop, 999, &c), F::Success);
        assert_eq!(classify_parts(false, S::ReplanLimit, 0, &c), F::Collision);
        assert_eq!(classify_parts(false, S::AgentStop, 999, &c), F::Detection);
        assert_eq!(
            classify_parts(false, S::StepLimit, c.no_progress_steps, &c),
            F::Collision
        );
        assert_eq!(
            classify_parts(false, S::StepLimit, c.no_progress_steps - 1, &c),
            F::Exploration
        );
        assert_eq!(classify_parts(false, S::Failed, 0, &c), F::Error);
        assert_eq!(classify_parts(false, S::EnvEnded, 0, &c), F::Exploration);
        assert_eq!(
            classify_parts(false, S::EnvEnded, c.no_progress_steps, &c),
            F::Collision
        );
    }
}
