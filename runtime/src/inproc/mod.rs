//! The in-process runtime: the same five stages in one process.
//!
//! * [`SequentialRunner`]: one thread, stages called in data-flow order each step: the reference
//!   for determinism.
//! * [`ThreadedRunner`]: one thread per stage over crossbeam channels, driven by a scheduler in
//!   lockstep (waits for every stage, counts misses) or realtime mode (fixed rate, overrun
//!   policies applied).

pub mod sequential;
mod stage_threads;
#[cfg(test)]
mod tests;
pub mod threaded;
mod worker;

pub use sequential::SequentialRunner;
pub use threaded::ThreadedRunner;

use crate::config::AppConfig;
use crate::stages::{
    EnvStage, MappingStage, PerceptionStage, PlannerStage, PolicyStage, StageError, WorldBackend,
};

/// All five stages, built from one config.
pub struct Stages {
    pub env: EnvStage,
    pub perception: PerceptionStage,
    pub mapping: MappingStage,
    pub policy: PolicyStage,
    pub planner: PlannerStage,
}

impl Stages {
    /// The configured world and stages.
    pub fn new(cfg: &AppConfig) -> Result<Stages, StageError> {
        Self::with_world(crate::stages::build_world(cfg)?, cfg)
    }

    /// The stages around a given world.
    pub fn with_world(world: Box<dyn WorldBackend>, cfg: &AppConfig) -> Result<Stages, StageError> {
        Ok(Stages {
            env: EnvStage::with_world(world, cfg),
            perception: PerceptionStage::new(cfg)?,
            mapping: MappingStage::new(cfg)?,
            policy: PolicyStage::new(cfg)?,
            planner: PlannerStage::new(cfg)?,
        })
    }
}
