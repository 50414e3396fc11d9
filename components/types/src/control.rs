//! Scheduler control messages: the step command and the per-stage report.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The pipeline stages, in data-flow order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum StageId {
    Environment = 0,
    Perception = 1,
    Mapping = 2,
    Policy = 3,
    Planner = 4,
}

impl StageId {
    pub const ALL: [StageId; 5] = [
        StageId::Environment,
        StageId::Perception,
        StageId::Mapping,
        StageId::Policy,
        StageId::Planner,
    ];

    pub fn from_u8(v: u8) -> Option<StageId> {
        Self::ALL.get(v as usize).copied()
    }

    pub fn name(self) -> &'static str {
        match self {
            StageId::Environment => "environment",
            StageId::Perception => "perception",
            StageId::Mapping => "mapping",
            StageId::Policy => "policy",
            StageId::Planner => "planner",
        }
    }
}

/// What a step command asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StepKind {
    /// Run one pipeline step.
    Step = 0,
    /// Start episode `episode` (stages clear their per-episode state).
    Reset = 1,
    /// Finish and exit cleanly.
    Shutdown = 2,
}

impl StepKind {
    /// The kind a command's byte names, if any.
    pub fn from_u8(v: u8) -> Option<StepKind> {
        match v {
            0 => Some(StepKind::Step),
            1 => Some(StepKind::Reset),
            2 => Some(StepKind::Shutdown),
            _ => None,
        }
    }
}

/// Sent by the scheduler to release one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::StepCommand.v1")]
pub struct StepCommand {
    pub episode: u64,
    pub step: u32,
    /// [`StepKind`] as u8.
    pub kind: u8,
    /// 1 on a global-policy step (the 10-step cadence or a helper event).
    pub global_step: u8,
    pub _pad: [u8; 2],
    /// CLOCK_MONOTONIC ns: release time and the step's deadline.
    pub t_release_ns: u64,
    pub t_deadline_ns: u64,
}

/// Sent by a stage when it finished its part of a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::StageReport.v1")]
pub struct StageReport {
    pub episode: u64,
    pub step: u32,
    /// [`StageId`] as u8.
    pub stage: u8,
    /// 0 ok, 1 error (see `code`).
    pub status: u8,
    pub _pad: [u8; 2],
    pub pid: u32,
    pub code: u32,
    pub t_start_ns: u64,
    pub t_done_ns: u64,
}
