//! Deadline misses as events, and the JSON deadline report written at the end of every run.

use crate::latency::LatencyHistogram;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Why a stage missed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissKind {
    /// Finished after its budget (lockstep) or not by its deadline (realtime).
    Late,
    /// The process died during the step.
    Crash,
    /// The stage reported an error.
    Error,
    /// Lockstep: silent past the hang timeout (killed and restarted).
    Hung,
}

/// One deadline miss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissEvent {
    pub stage: String,
    pub episode: u64,
    pub step: u32,
    pub kind: MissKind,
    /// How far past the budget it finished, ms (0 while unknown: never finished).
    pub lateness_ms: f64,
    /// The overrun policy applied (realtime), or "none" (lockstep: output used).
    pub policy: String,
}

/// Latency summary of one stage or of the whole step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageStats {
    pub count: u64,
    pub p50_ms: f64,
    pub p99_ms: f64,
    pub p999_ms: f64,
    pub max_ms: f64,
    pub misses: u64,
    pub budget_ms: f64,
}

impl StageStats {
    pub fn from_hist(h: &LatencyHistogram, budget_ms: f64) -> StageStats {
        StageStats {
            count: h.total,
            p50_ms: h.quantile_us(0.5) / 1000.0,
            p99_ms: h.quantile_us(0.99) / 1000.0,
            p999_ms: h.quantile_us(0.999) / 1000.0,
            max_ms: h.max_us / 1000.0,
            misses: h.misses,
            budget_ms,
        }
    }
}

/// Most miss events kept in the report (all are counted).
pub const MAX_EVENTS: usize = 1000;

/// The end-of-run deadline report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeadlineReport {
    pub mode: String,
    pub transport: String,
    pub episodes: usize,
    pub steps: u64,
    /// Per stage, by name.
    pub stages: BTreeMap<String, StageStats>,
    /// End to end: step release to action.
    pub step: StageStats,
    /// Total misses over all stages.
    pub misses: u64,
    pub restarts: BTreeMap<String, u32>,
    pub events: Vec<MissEvent>,
    /// Whether the run was stopped by SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Chaos kills and stalls injected (soaks; 0 otherwise).
    #[serde(default)]
    pub kills_injected: u64,
    #[serde(default)]
    pub stalls_injected: u64,
    /// Resident memory per stage process, KiB: `[after the first episode, before shutdown]` (the process
    /// alive then; a restarted stage's new process at the end).
    #[serde(default)]
    pub stage_rss_kib: BTreeMap<String, [u64; 2]>,
    /// What `--record` wrote (absent without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<crate::recording::LogSummary>,
    /// Every step's end-to-end latency, ms (only with `RunOptions::keep_step_times`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub step_times_ms: Vec<f32>,
}
