//! Messages only the multi-process runtime needs (the stage payloads live in th-types), the
//! service names and the stream topology.

use super::topic::Qos;
use iceoryx2::prelude::*;
use th_types::{ActionMsg, StageId, StepCommand};

/// `StageReport::status` values. th-types defines 0 = ok and 1 = error; the runtime adds the
/// start-up handshake and the "skipped a superseded command" answer.
pub const STATUS_OK: u8 = 0;
pub const STATUS_ERROR: u8 = 1;
/// Sent once after start-up when all of a stage's ports exist and its consumers are attached.
pub const STATUS_READY: u8 = 2;
/// The stage dropped this step because a newer one was already queued (realtime overrun).
pub const STATUS_SKIPPED: u8 = 3;
/// Step number carried by READY reports.
pub const READY_STEP: u32 = u32::MAX;

/// The scheduler's command to one stage (wraps th-types' [`StepCommand`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::ipc::Command.v1")]
pub struct Command {
    pub cmd: StepCommand,
    /// Episode index in the episode list (for the environment's reset).
    pub episode_index: u32,
    /// 1: the environment replays this step to re-sync after a restart and publishes nothing.
    pub replay: u8,
    /// 1 when `action` holds the action executed at the previous step (policy) or the action to
    /// apply now (environment).
    pub has_action: u8,
    /// Episode start (filled on Reset commands from the environment's reset): goal id.
    pub goal: u8,
    pub _pad: u8,
    pub max_steps: u32,
    /// Explicit padding (the layout has no implicit gaps: recordings compare every other byte).
    pub _pad2: u32,
    pub scene_seed: u64,
    /// The action (with planner status) the environment applies / the policy saw last.
    pub action: ActionMsg,
}

impl Command {
    /// The episode start carried by a Reset command.
    pub fn episode_start(&self) -> Result<crate::stages::EpisodeStart, String> {
        let goal =
            th_types::Category::from_id(self.goal).ok_or_else(|| format!("bad goal id {}", self.goal))?;
        Ok(crate::stages::EpisodeStart {
            index: self.episode_index as usize,
            episode: self.cmd.episode,
            goal,
            max_steps: self.max_steps,
            scene_seed: self.scene_seed,
        })
    }
}

/// Longest episode id an [`EnvStatus`] carries, bytes.
pub const MAX_EPISODE_ID: usize = 64;

/// `EpisodeMetrics` as a fixed-size message: the one defined with the other stage messages.
pub use crate::messages::MetricsMsg;

/// What the environment stage reports with each observation, besides the observation itself.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::ipc::EnvStatus.v1")]
pub struct EnvStatus {
    pub episode: u64,
    pub step: u32,
    pub episode_index: u32,
    /// 1 when the episode ended with this step.
    pub done: u8,
    /// 1 when the last move_forward was blocked.
    pub collided: u8,
    /// Goal category id.
    pub goal: u8,
    pub _pad: u8,
    pub max_steps: u32,
    pub metrics: MetricsMsg,
    /// Ground-truth agent position (world frame, metres), for trajectories only.
    pub position: [f32; 2],
    pub _pad2: u32,
    /// Stable scene seed of the episode (for the record).
    pub scene_seed: u64,
    /// Episode id (UTF-8, NUL-padded), e.g. `hm3d-v2/s7/e12`.
    pub episode_id: [u8; MAX_EPISODE_ID],
}

impl Default for EnvStatus {
    fn default() -> Self {
        EnvStatus {
            episode: 0,
            step: 0,
            episode_index: 0,
            done: 0,
            collided: 0,
            goal: 0,
            _pad: 0,
            max_steps: 0,
            metrics: MetricsMsg::default(),
            position: [0.0; 2],
            _pad2: 0,
            scene_seed: 0,
            episode_id: [0; MAX_EPISODE_ID],
        }
    }
}

impl EnvStatus {
    /// Sets the episode id; longer ids are an error, not a silent truncation.
    pub fn set_episode_id(&mut self, id: &str) -> Result<(), th_types::CapacityError> {
        let b = id.as_bytes();
        if b.len() > MAX_EPISODE_ID {
            return Err(th_types::CapacityError::Exceeded {
                what: "episode id length",
                got: b.len(),
                max: MAX_EPISODE_ID,
            });
        }
        self.episode_id = [0; MAX_EPISODE_ID];
        self.episode_id[..b.len()].copy_from_slice(b);
        Ok(())
    }

    pub fn episode_id(&self) -> String {
        let n = self
            .episode_id
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(MAX_EPISODE_ID);
        String::from_utf8_lossy(&self.episode_id[..n]).into_owned()
    }
}

/// Service names (within the run's prefix).
pub mod names {
    pub const REPORT: &str = "th/report";
    pub const OBS: &str = "th/obs";
    pub const GT: &str = "th/gt";
    pub const ENV_STATUS: &str = "th/env_status";
    pub const SEG: &str = "th/seg";
    pub const MAP: &str = "th/map";
    pub const GOAL: &str = "th/goal";
    pub const ACTION: &str = "th/action";
    pub const END: &str = "th/episode_end";
    pub const MARKS: &str = "th/false_target_marks";
    pub const OVERRIDE: &str = "th/planner_override";
    pub const STATS: &str = "th/policy_stats";
    /// Per-stage command stream name.
    pub fn cmd(stage: th_types::StageId) -> String {
        format!("th/cmd/{}", stage.name())
    }
}

/// QoS of every stream (one place, so producer and consumers agree; the iceoryx2 0.10 documentation).
pub mod qos {
    use super::*;
    /// Commands: scheduler -> one stage. A queue of 4 so a Reset followed by a Step is never
    /// overwritten; safe overflow so a hung stage never blocks the scheduler.
    pub const CMD: Qos = Qos {
        buffer: 4,
        ..Qos::stream(1)
    };
    /// Reports: 5 stages (+ restarted ones) -> scheduler.
    pub const REPORT: Qos = Qos::fan_in(12, 32);
    /// Observation: environment -> perception, mapping, policy.
    pub const OBS: Qos = Qos::stream(3);
    /// Ground-truth frame: environment -> perception and policy (named sensor models only).
    pub const GT: Qos = Qos::stream(2);
    /// Environment status and episode-end summary: environment -> scheduler.
    pub const ENV_STATUS: Qos = Qos::stream(1);
    pub const END: Qos = Qos::stream(1);
    /// Policy -> mapping (false-target marks), -> planner (override), -> scheduler (counters).
    pub const MARKS: Qos = Qos::stream(1);
    pub const OVERRIDE: Qos = Qos::stream(1);
    pub const STATS: Qos = Qos::stream(1);
    /// Segmentation: perception -> mapping, policy.
    pub const SEG: Qos = Qos::stream(2);
    /// Map window: mapping -> policy, planner.
    pub const MAP: Qos = Qos::stream(2);
    /// Long-term goal: policy -> planner (every step); history for a restarted planner.
    pub const GOAL: Qos = Qos::state(1);
    /// Action: planner -> scheduler (which hands it to the environment and, as the last action,
    /// to the policy).
    pub const ACTION: Qos = Qos::stream(1);
}

/// Rough total of shared memory one run preallocates (all publishers, one spare publisher per
/// large stream for a restart), for the start-up `/dev/shm` check.
pub fn shm_bytes_needed() -> u64 {
    use th_types::*;
    let large = 2
        * (qos::OBS.bytes::<Observation>()
            + qos::GT.bytes::<GtFrame>()
            + qos::SEG.bytes::<Segmentation>()
            + qos::MAP.bytes::<MapView>()
            + qos::GOAL.bytes::<LongTermGoal>());
    large + 2 * qos::MARKS.bytes::<crate::messages::FalseTargetMarks>() + (8 << 20)
}

/// Who consumes each stage's commands (one subscriber per command stream).
pub fn cmd_consumers(_stage: StageId) -> usize {
    1
}
