//! What a finished episode leaves behind: metrics, helper counters, latencies, trajectory.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use th_types::EpisodeMetrics;

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum StopReason {
    /// The agent called STOP on its own.
    AgentStop = 0,
    /// The planner's replan limit forced STOP (released code: replan_count > 50).
    ReplanLimit = 1,
    /// The episode's step limit (`world.max_steps`, 500) was reached without STOP.
    StepLimit = 2,
    /// A stage failed and the overrun policy was fail-stop.
    Failed = 3,
    /// The world ended the episode on its own: it reported `done` before the step limit to an
    /// action other than STOP (an external peer's own step limit, an emergency stop, an
    /// operator; `docs/contract.md`, "Episodes").
    EnvEnded = 4,
}

impl StopReason {
    /// From the `u8` of an [`crate::messages::EpisodeEnd`]; unknown values read as `Failed`.
    pub fn from_u8(v: u8) -> StopReason {
        match v {
            0 => StopReason::AgentStop,
            1 => StopReason::ReplanLimit,
            2 => StopReason::StepLimit,
            4 => StopReason::EnvEnded,
            _ => StopReason::Failed,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            StopReason::AgentStop => "agent_stop",
            StopReason::ReplanLimit => "replan_limit",
            StopReason::StepLimit => "step_limit",
            StopReason::Failed => "failed",
            StopReason::EnvEnded => "env_ended",
        }
    }
}

/// One finished episode, as the evaluation harness stores it (one line of `episodes.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Index in the generated episode list.
    pub index: usize,
    /// Stable id, e.g. `hm3d-v2/s7/e12`.
    pub episode_id: String,
    pub scene_seed: u64,
    /// Goal category name.
    pub category: String,
    pub metrics: EpisodeMetrics,
    pub stop_reason: StopReason,
    /// Steps at the end of the episode during which the agent made no progress (moved less than
    /// 0.25 m in total over a trailing window): input to the "collision" failure class.
    pub steps_without_progress: u32,
    /// How often each helper fired (collision_states, sleeps, verifications_yes, ...).
    pub helpers: BTreeMap<String, u64>,
    /// Deadline misses per stage name.
    pub deadline_misses: BTreeMap<String, u32>,
    /// Per-stage latency histogram of this episode (stage name -> histogram).
    pub latency: BTreeMap<String, crate::latency::LatencyHistogram>,
    /// Ground-truth agent positions (world frame, metres) per step, for pictures only.
    pub trajectory: Vec<[f32; 2]>,
    /// Action ids per step (habitat ids), for determinism checks.
    pub actions: Vec<u8>,
    /// Ground truth about where the episode ended (failure analysis).
    #[serde(default)]
    pub analysis: th_types::EndAnalysis,
}
