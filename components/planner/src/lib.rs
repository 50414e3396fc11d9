//! Local policy of TriHelper (paper §IV-C-2): a Fast Marching (Sethian 1996) planner on a window
//! of the semantic map around the agent, a collision map, and action selection.
//!
//! * [`fmm::FmmSolver`]: the eikonal solver (first or second order; the narrow band is a
//!   bucket queue: "untidy" buckets of 1/32 cell by default (Yatziv et al. 2006), or exactly
//!   ordered on request, i.e. the same pop order as a binary heap).
//! * [`LocalPlanner`]: traversible map + goal region + FMM + short-term goal + action, per step.
//! * `bench` (feature `bench`, off by default): the `trihelper bench fmm` benchmark.
//!
//! Where this differs from the released L3MVN/TriHelper code (the released L3MVN/TriHelper code
//! §8-§9), on purpose:
//! * the camera-tilt probe uses radians (the released code feeds degrees to sin/cos, §15.3);
//! * the proximity ("around") cost is computed locally around the agent with Euclidean
//!   distances and the kernel's maximum, not from a second map-wide FMM (same shape, far cheaper);
//! * the goal map is dilated once (disk(10)), not a second time inside the planner;
//! * no-descent steps inside the goal's reach do not count as replans (there is no descent at
//!   the goal by construction); the replan counter resets there;
//! * the collision test also runs on new-goal steps (the released code skips them because it
//!   re-centres its local map then; our global cells are stable);
//! * when the agent cell is unreachable but a ring cell is reachable, the agent heads for it
//!   (`no_path` is still reported) instead of turning in place.

pub mod action;
#[cfg(feature = "bench")]
pub mod bench;
pub mod collision;
pub mod config;
pub mod error;
pub mod fmm;
pub mod goal;
pub mod grid;
pub mod gridgen;
pub mod pgm;
pub mod planner;
pub mod traversible;

pub use config::{FmmOrder, PlannerConfig};
pub use error::PlannerError;
pub use fmm::{FmmSolver, FmmStats};
pub use planner::{LocalPlanner, PlanInfo, SAFE_ACTION};
pub use traversible::PlanWindow;
