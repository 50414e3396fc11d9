//! `[runtime]`: the scheduler's step clock, per-stage budgets and overrun policies (issue 6 §3),
//! shared by the in-process and the multi-process runtime.

use serde::{Deserialize, Serialize};
use th_types::StageId;

/// How the scheduler paces steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Wait for every stage each step; misses are counted, never acted on (fully deterministic).
    Lockstep,
    /// Fixed step rate; a stage past its budget gets its overrun policy.
    Realtime,
}

/// What the scheduler does when a stage misses its budget (realtime mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OverrunPolicy {
    /// Continue with the stage's previous output (for the policy: keep following the previous
    /// long-term goal).
    ReuseLast,
    /// Skip the rest of the step and send the safe action (`TurnLeft`: turning in place never
    /// collides and keeps the view changing) with `fallback = 1`.
    SafeAction,
    /// End the episode as failed (stop reason `failed`).
    FailStop,
}

/// Whether the world shades a colour image for each observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderRgb {
    /// Only when something reads it: the COCO detector, the `http_vlm` verifier or a recording
    /// (`--record`). Otherwise the observation's colour image is all zero and the frame costs
    /// depth and labels only.
    Auto,
    /// Every frame.
    Always,
}

/// Which world the environment stage drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WorldBackendKind {
    /// th-world's embedded world (the evaluation world).
    Embedded,
    /// The runtime's one-room test world (`box_world::BoxWorld`), for fast tests. Scaffolding:
    /// building the world needs the runtime's feature `dev` (the `trihelper` binary has it);
    /// without it the environment stage fails with [`crate::stages::StageError::FeatureOff`].
    Box,
    /// An outside process over iceoryx2 (`[runtime.external]`, docs/contract.md): a robot, another
    /// simulator, the replay peer.
    External,
}

/// `[runtime.external]`: how the environment stage reaches an external peer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExternalConfig {
    /// iceoryx2 resource prefix the peer uses too (letters, digits, `_`; at most 32 bytes).
    pub prefix: String,
    /// How long a reset waits for the peer to connect, ms (also after it disconnected). Keep it
    /// below `[runtime.ipc] reset_timeout_ms` (30 s), the scheduler's own wait for a reset.
    pub connect_timeout_ms: u64,
    /// How long one command waits for the peer's answer, ms; past it the episode ends with an
    /// error and the run goes on.
    pub reply_timeout_ms: u64,
}

impl Default for ExternalConfig {
    fn default() -> Self {
        ExternalConfig {
            prefix: "trihelper_peer_".into(),
            connect_timeout_ms: 20_000,
            reply_timeout_ms: 5_000,
        }
    }
}

impl ExternalConfig {
    /// Checks the keys; the message names the one to fix.
    pub fn validate(&self) -> Result<(), String> {
        let ok = !self.prefix.is_empty()
            && self.prefix.len() <= 32
            && self
                .prefix
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'_');
        if !ok {
            return Err(format!(
                "[runtime.external] prefix `{}` must be 1..=32 letters, digits or `_`",
                self.prefix
            ));
        }
        if self.connect_timeout_ms == 0 || self.reply_timeout_ms == 0 {
            return Err("[runtime.external] connect_timeout_ms and reply_timeout_ms must be >= 1".into());
        }
        Ok(())
    }
}

/// One value per pipeline stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageTable<T> {
    pub environment: T,
    pub perception: T,
    pub mapping: T,
    pub policy: T,
    pub planner: T,
}

/// A [`StageTable`] that names only some stages (a layer that sets one budget keeps the
/// defaults of the others).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialStageTable<T> {
    environment: Option<T>,
    perception: Option<T>,
    mapping: Option<T>,
    policy: Option<T>,
    planner: Option<T>,
}

impl<T> PartialStageTable<T> {
    fn over(self, d: StageTable<T>) -> StageTable<T> {
        StageTable {
            environment: self.environment.unwrap_or(d.environment),
            perception: self.perception.unwrap_or(d.perception),
            mapping: self.mapping.unwrap_or(d.mapping),
            policy: self.policy.unwrap_or(d.policy),
            planner: self.planner.unwrap_or(d.planner),
        }
    }
}

fn budgets_over_defaults<'de, D: serde::Deserializer<'de>>(d: D) -> Result<StageTable<f64>, D::Error> {
    Ok(PartialStageTable::deserialize(d)?.over(RuntimeConfig::default().budgets_ms))
}

fn overruns_over_defaults<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<StageTable<OverrunPolicy>, D::Error> {
    Ok(PartialStageTable::deserialize(d)?.over(RuntimeConfig::default().overrun))
}

impl<T: Copy> StageTable<T> {
    pub fn get(&self, s: StageId) -> T {
        match s {
            StageId::Environment => self.environment,
            StageId::Perception => self.perception,
            StageId::Mapping => self.mapping,
            StageId::Policy => self.policy,
            StageId::Planner => self.planner,
        }
    }
}

/// `[runtime]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// Lockstep or realtime (issue 6 §3).
    pub mode: Mode,
    /// Step period and end-to-end deadline of one step, ms (issue 6 §7: 100 ms budget).
    pub step_deadline_ms: f64,
    /// How many steps a global-policy decision may take before it is a miss (issue 6 §3: up to
    /// the 10-step cadence).
    pub policy_deadline_steps: u32,
    /// Per-stage budgets, ms (our choice; they sum to below the step deadline; the policy's
    /// budget is per step, its decisions may take `policy_deadline_steps`).
    #[serde(deserialize_with = "budgets_over_defaults")]
    pub budgets_ms: StageTable<f64>,
    /// Perception budget when a real detector reads the frames (`perception.backend = "coco"`),
    /// ms: `budgets_ms.perception` is raised to it (our choice: NanoDet's p99 on one thread,
    /// 57 ms in `trihelper bench detector`, plus a margin).
    pub perception_budget_detector_ms: f64,
    /// Per-stage overrun policies (our choice: perception, mapping and policy reuse their last
    /// output; the planner falls back to the safe action; the world is always waited for:
    /// `fail_stop` ends the episode on its miss, anything else only counts it).
    #[serde(deserialize_with = "overruns_over_defaults")]
    pub overrun: StageTable<OverrunPolicy>,
    /// Frontier path costs from a Fast Marching field around the agent on global steps (paper
    /// Eq. 1: C(F_i) is a path cost), computed by the policy stage on its decision deadline;
    /// false = Euclidean always.
    pub geodesic_frontier_cost: bool,
    /// World behind the environment stage (`embedded` = th-world; `box` = the runtime's test room).
    pub world_backend: WorldBackendKind,
    /// Colour rendering: `auto` (only when a stage or the recorder reads it) or `always`.
    pub render_rgb: RenderRgb,
    /// The stage graph file (`config/graph.toml` layout); empty = the built-in graph.
    pub graph: String,
    /// Settings of the multi-process transport (parsed by the ipc runtime).
    pub ipc: toml::Table,
    /// The external environment peer (`world_backend = "external"`).
    pub external: ExternalConfig,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        RuntimeConfig {
            mode: Mode::Lockstep,
            step_deadline_ms: 100.0,
            policy_deadline_steps: 10,
            budgets_ms: StageTable {
                environment: 25.0,
                perception: 15.0,
                mapping: 25.0,
                policy: 15.0,
                planner: 20.0,
            },
            perception_budget_detector_ms: 65.0,
            overrun: StageTable {
                environment: OverrunPolicy::SafeAction,
                perception: OverrunPolicy::ReuseLast,
                mapping: OverrunPolicy::ReuseLast,
                policy: OverrunPolicy::ReuseLast,
                planner: OverrunPolicy::SafeAction,
            },
            geodesic_frontier_cost: true,
            world_backend: WorldBackendKind::Embedded,
            render_rgb: RenderRgb::Auto,
            graph: String::new(),
            ipc: toml::Table::new(),
            external: ExternalConfig::default(),
        }
    }
}

impl RuntimeConfig {
    /// Checks ranges; the message names the key to fix.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.step_deadline_ms) {
            return Err("step_deadline_ms must be a positive number of milliseconds".into());
        }
        if !ok(self.perception_budget_detector_ms) {
            return Err("perception_budget_detector_ms must be a positive number of milliseconds".into());
        }
        if self.policy_deadline_steps == 0 {
            return Err("policy_deadline_steps must be >= 1".into());
        }
        for s in StageId::ALL {
            if !ok(self.budgets_ms.get(s)) {
                return Err(format!(
                    "budgets_ms.{} must be a positive number of milliseconds",
                    s.name()
                ));
            }
        }
        crate::schedule::Graph::load(&self.graph).map_err(|e| e.to_string())?;
        if self.overrun.environment == OverrunPolicy::ReuseLast {
            return Err(
                "overrun.environment cannot be reuse_last (the world must step); use fail_stop or \
                 safe_action"
                    .into(),
            );
        }
        Ok(())
    }

    /// Budget of a stage in ms.
    pub fn budget_ms(&self, s: StageId) -> f64 {
        self.budgets_ms.get(s)
    }

    /// Latency past which a stage's answer counts as a miss, ms: its budget, except for the
    /// global policy, whose decision may take up to `policy_deadline_steps` steps (issue 6 §3;
    /// its budget is only how long a realtime step waits for it before going on).
    pub fn miss_budget_ms(&self, s: StageId) -> f64 {
        match s {
            StageId::Policy => self
                .budget_ms(s)
                .max(self.policy_deadline_steps as f64 * self.step_deadline_ms),
            _ => self.budget_ms(s),
        }
    }
}
