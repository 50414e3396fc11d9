//! Shared data types of TriHelper-RT.
//!
//! Every stage (environment, perception, mapping, global policy, local planner) meets the others
//! only through the types in this crate. They are fixed-size and `#[repr(C)]` so that the runtime
//! can send them as zero-copy iceoryx2 payloads; this crate itself holds no IPC code.
//!
//! Large types (images, maps) must never be built on the stack: use their `new_boxed()`
//! constructors, or write them in place into a loaned sample.
//!
//! Conventions (the *episode frame*): the origin is the agent's start position, `x` points along
//! the start heading, `y` to the left of it, yaw is counter-clockwise from `x` in radians. Map
//! cells are `(row, col)` with `row = centre_row + y / resolution` and
//! `col = centre_col + x / resolution` (see [`MapGeometry`]).

#![forbid(unsafe_code)]

pub mod action;
pub mod category;
pub mod clock;
pub mod control;
pub mod data_files;
pub mod env;
pub mod geometry;
pub mod goal;
pub mod map_view;
pub mod observation;
pub mod oracle;
pub mod segmentation;
pub mod stats;

pub use action::{Action, ActionMsg, BadEnum, PlannerStatus};
pub use category::{Category, ObjectClass, NUM_CATEGORIES, NUM_GOAL_CATEGORIES};
pub use control::{StageId, StageReport, StepCommand, StepKind};
pub use env::{EndAnalysis, EnvError, Environment, EpisodeInfo, EpisodeMetrics, Oracle, StepInfo};
pub use geometry::{CameraIntrinsics, MapGeometry, Pose};
pub use goal::{GoalKind, LongTermGoal};
pub use map_view::{Frontier, MapView, MAP_BITS_FALSE_TARGET, MAX_FRONTIERS, WINDOW_CELLS, WINDOW_SIZE};
pub use observation::{Observation, MAX_HEIGHT, MAX_PIXELS, MAX_WIDTH};
pub use oracle::GtFrame;
pub use segmentation::{Detection, Segmentation, MAX_DETECTIONS, NO_CATEGORY};

/// An input that exceeds one of the fixed capacities of these types.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CapacityError {
    #[error(
        "{what} is {got}, over the capacity {max}; lower the resolution or raise the constant in th-types"
    )]
    Exceeded {
        what: &'static str,
        got: usize,
        max: usize,
    },
}
