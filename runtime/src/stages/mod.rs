//! The five pipeline stages as plain structs, built from the composed [`AppConfig`], with no
//! transport: the sequential runner, the crossbeam runtime and the iceoryx2 processes all call
//! the same `reset` / `step` methods, so every transport computes the same actions.
//!
//! Data flow of one step (paper §IV-A): environment → perception → mapping → policy → planner
//! → environment.

pub mod env;
pub mod error;
pub mod mapping;
pub mod perception;
pub mod planner;
pub mod policy;
pub mod second_look;
pub mod world;

pub use env::{build_world, EnvStage, WorldBackend};
pub use error::StageError;
pub use mapping::MappingStage;
pub use perception::PerceptionStage;
pub use planner::PlannerStage;
pub use policy::{PolicyOutput, PolicyStage};

use th_types::Category;

/// What every stage learns at the start of an episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStart {
    /// Index in the world's episode list.
    pub index: usize,
    /// Episode id of the messages (unique per index).
    pub episode: u64,
    pub goal: Category,
    pub max_steps: u32,
    pub scene_seed: u64,
}
