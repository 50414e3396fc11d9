//! Discrete actions (habitat ObjectNav action space) and the planner's status.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Habitat ObjectNav actions, with habitat's ids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Action {
    Stop = 0,
    MoveForward = 1,
    TurnLeft = 2,
    TurnRight = 3,
    LookUp = 4,
    LookDown = 5,
}

impl Action {
    pub const ALL: [Action; 6] = [
        Action::Stop,
        Action::MoveForward,
        Action::TurnLeft,
        Action::TurnRight,
        Action::LookUp,
        Action::LookDown,
    ];

    pub fn from_u8(v: u8) -> Option<Action> {
        Self::ALL.get(v as usize).copied()
    }

    pub fn name(self) -> &'static str {
        match self {
            Action::Stop => "stop",
            Action::MoveForward => "move_forward",
            Action::TurnLeft => "turn_left",
            Action::TurnRight => "turn_right",
            Action::LookUp => "look_up",
            Action::LookDown => "look_down",
        }
    }
}

/// A byte of a message that names no value of its enum: the sender is another build or the
/// message is corrupt. Read from another process, that is an error, never another value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("`{field}` is {value}, which is no {what}; the sender is another build or the message is corrupt")]
pub struct BadEnum {
    pub field: &'static str,
    pub what: &'static str,
    pub value: u8,
}

/// Local-planner status reported with each action (feeds the Collision Helper).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::PlannerStatus.v1")]
pub struct PlannerStatus {
    /// 1 when the agent cell is unreachable from the goal or the field has no descent.
    pub no_path: u8,
    /// 1 when the planner considers the goal reached.
    pub reached: u8,
    pub _pad: [u8; 2],
    /// Consecutive steps without descent (L3MVN `replan_count`).
    pub replan_count: u32,
    /// Collision-map stamps so far this episode.
    pub collisions: u32,
    /// Geodesic distance from the agent to the goal region, metres (inf if unreachable).
    pub goal_distance_m: f32,
}

/// The action the local planner chose for a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::ActionMsg.v1")]
pub struct ActionMsg {
    pub episode: u64,
    pub step: u32,
    /// [`Action`] as u8.
    pub action: u8,
    /// 1 when this is a fallback (safe) action chosen by the scheduler's overrun policy.
    pub fallback: u8,
    pub _pad: [u8; 2],
    pub status: PlannerStatus,
}

impl ActionMsg {
    /// The action, or an error for a byte that names none.
    pub fn action(&self) -> Result<Action, BadEnum> {
        Action::from_u8(self.action).ok_or(BadEnum {
            field: "ActionMsg.action",
            what: "action (0 stop .. 5 look_down)",
            value: self.action,
        })
    }
}
