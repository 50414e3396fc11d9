//! What a multi-process run is told: the schedule (mode, budgets, cadence, overrun policies), the
//! stages to run and the test-only fault injection.

use crate::ipc::stage_main::Fault;
#[cfg(feature = "dev")]
use crate::ipc::synthetic::SyntheticSpec;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::time::Duration;
use th_types::{Action, StageId};

pub use crate::config::{Mode, OverrunPolicy};

/// The schedule of a run (all times in milliseconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub mode: Mode,
    /// Realtime step period (the fixed rate).
    pub step_period_ms: f64,
    /// Deadline of one step after its release.
    pub step_deadline_ms: f64,
    /// Per-stage budget, indexed by `StageId as usize`. The policy's is per decision.
    pub budgets_ms: [f64; 5],
    /// Per-stage overrun policy, indexed by `StageId as usize`.
    pub overrun: [OverrunPolicy; 5],
    /// The global policy runs every `cadence` steps (paper: 10).
    pub cadence: u32,
    /// Realtime: the policy's decision may take up to this many steps.
    pub policy_deadline_steps: u32,
    /// Action sent on a `SafeAction` overrun.
    pub safe_action: Action,
    /// How long a reset may take.
    pub reset_timeout_ms: u64,
    /// Lockstep: a stage silent for this long is treated as hung (killed and restarted).
    pub hang_timeout_ms: u64,
    /// Restarts allowed per stage and run before the run fails.
    pub max_restarts: u32,
    /// First restart backoff; doubles per restart of the same stage, capped at 2 s.
    pub restart_backoff_ms: u64,
    /// `[eval] no_progress_radius_m`, for the record's `steps_without_progress`.
    pub no_progress_radius_m: f32,
}

impl Default for Schedule {
    fn default() -> Self {
        Schedule {
            mode: Mode::Lockstep,
            step_period_ms: 100.0,
            step_deadline_ms: 100.0,
            budgets_ms: [20.0, 20.0, 20.0, 500.0, 20.0],
            overrun: [
                OverrunPolicy::ReuseLast,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::SafeAction,
            ],
            cadence: 10,
            policy_deadline_steps: 10,
            safe_action: Action::TurnLeft,
            reset_timeout_ms: 30_000,
            hang_timeout_ms: 30_000,
            max_restarts: 5,
            restart_backoff_ms: 20,
            no_progress_radius_m: 0.25,
        }
    }
}

impl Schedule {
    /// The schedule of an [`crate::config::AppConfig`]: `[runtime]` budgets, deadline (also the
    /// realtime period), overrun policies and mode, the policy cadence, and
    /// `[runtime.ipc]` keys `reset_timeout_ms`, `hang_timeout_ms`, `max_restarts`,
    /// `restart_backoff_ms` when given.
    pub fn from_config(cfg: &crate::config::AppConfig) -> Result<Schedule, String> {
        let rt = &cfg.runtime;
        let mut s = Schedule {
            mode: rt.mode,
            step_period_ms: rt.step_deadline_ms,
            step_deadline_ms: rt.step_deadline_ms,
            budgets_ms: StageId::ALL.map(|st| rt.budget_ms(st)),
            overrun: StageId::ALL.map(|st| rt.overrun.get(st)),
            cadence: cfg.cadence(),
            policy_deadline_steps: rt.policy_deadline_steps,
            no_progress_radius_m: cfg.eval.no_progress_radius_m,
            ..Schedule::default()
        };
        for (k, v) in &rt.ipc {
            let n = v
                .as_integer()
                .filter(|n| *n >= 0)
                .ok_or_else(|| format!("runtime.ipc.{k} must be a non-negative integer"))?
                as u64;
            match k.as_str() {
                "reset_timeout_ms" => s.reset_timeout_ms = n,
                "hang_timeout_ms" => s.hang_timeout_ms = n,
                "max_restarts" => s.max_restarts = n as u32,
                "restart_backoff_ms" => s.restart_backoff_ms = n,
                _ => {
                    return Err(format!(
                        "unknown key runtime.ipc.{k}; known: reset_timeout_ms, hang_timeout_ms, \
                         max_restarts, restart_backoff_ms"
                    ))
                }
            }
        }
        s.validate()?;
        Ok(s)
    }
}

impl Schedule {
    pub fn budget(&self, s: StageId) -> Duration {
        ms(self.budgets_ms[s as usize])
    }
    /// Latency past which an answer is a miss: the budget, except for the global policy, whose
    /// decision may take `policy_deadline_steps` steps (as `RuntimeConfig::miss_budget_ms`).
    pub fn miss_budget(&self, s: StageId) -> Duration {
        match s {
            StageId::Policy => self
                .budget(s)
                .max(ms(self.step_deadline_ms * self.policy_deadline_steps as f64)),
            _ => self.budget(s),
        }
    }
    pub fn overrun(&self, s: StageId) -> OverrunPolicy {
        self.overrun[s as usize]
    }
    pub fn period(&self) -> Duration {
        ms(self.step_period_ms)
    }
    pub fn step_deadline(&self) -> Duration {
        ms(self.step_deadline_ms)
    }
    /// Checks the numbers; the error says which one is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{what} must be a positive number of milliseconds, got {v}"
                ))
            }
        };
        pos(self.step_period_ms, "step_period_ms")?;
        pos(self.step_deadline_ms, "step_deadline_ms")?;
        for s in StageId::ALL {
            pos(self.budgets_ms[s as usize], &format!("budget of {}", s.name()))?;
        }
        if self.cadence == 0 || self.policy_deadline_steps == 0 {
            return Err("cadence and policy_deadline_steps must be at least 1".into());
        }
        Ok(())
    }
}

fn ms(v: f64) -> Duration {
    Duration::from_secs_f64((v.max(0.0)) / 1000.0)
}

/// Which stage implementation the stage processes run.
#[derive(Debug, Clone, PartialEq)]
pub enum StageSet {
    /// Synthetic stand-ins (tests and runtime-overhead benchmarks; feature `dev`).
    #[cfg(feature = "dev")]
    Synthetic(SyntheticSpec),
    /// The real stage adapters, configured by this TOML file.
    Real { config: PathBuf },
}

/// Test-only: SIGKILL a stage right after its command of (episode position, step) went out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KillAt {
    pub stage: StageId,
    /// Position in `RunOptions::episodes`.
    pub episode_pos: usize,
    pub step: u32,
    /// Kill the stage *before* that command goes out and restart it at once: it dies between
    /// two commands, after its upstream already published the step's inputs (which the new
    /// process never receives).
    pub idle: bool,
}

/// Chaos injection for soaks (`trihelper soak`): every `kill_every` steps a stage picked at random
/// (seeded) is SIGKILLed right after its next command went out; every `stall_every` steps one is
/// stopped (SIGSTOP) for `stall_ms` after its next command, then continued (SIGCONT). 0 disables.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Chaos {
    pub kill_every: u64,
    pub stall_every: u64,
    pub stall_ms: u64,
    pub seed: u64,
}

impl Chaos {
    pub fn enabled(&self) -> bool {
        self.kill_every > 0 || self.stall_every > 0
    }
}

/// Everything a multi-process run needs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// iceoryx2 prefix; a fresh unique one when `None`.
    pub prefix: Option<String>,
    /// The `trihelper` binary to start the stages with (`trihelper stage ...`).
    pub exe: PathBuf,
    pub stages: StageSet,
    pub schedule: Schedule,
    /// Episode indices to run, in order.
    pub episodes: Vec<usize>,
    /// Test-only: make a stage sleep on some steps.
    pub faults: Vec<(StageId, Fault)>,
    /// Test-only: kill a stage at a step.
    pub kills: Vec<KillAt>,
    /// Soak-only: random kills and stalls.
    pub chaos: Chaos,
    /// Where to write the JSON deadline report (also returned).
    pub report_path: Option<PathBuf>,
    /// Record every message crossing a stage boundary to an MCAP file.
    pub record: Option<crate::recording::RecordOptions>,
    /// Replay: the environment stage serves this log's frames instead of a world.
    pub env_replay: Option<PathBuf>,
    /// Keep every step's end-to-end latency in the report (`step_times_ms`), for benchmarks
    /// that need exact quantiles rather than the histogram's.
    pub keep_step_times: bool,
}
