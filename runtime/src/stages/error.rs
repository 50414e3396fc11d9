//! Errors of the stage adapters.

use th_types::{BadEnum, CapacityError, EnvError, StageId};

/// A stage could not be built or could not run a step.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("environment: {0}")]
    Env(#[from] EnvError),
    #[error("perception: {0}")]
    Perception(#[from] th_perception::PerceptionError),
    #[error("mapping: {0}")]
    Mapping(#[from] th_mapping::MappingError),
    #[error("policy: {0}")]
    Policy(#[from] th_policy::PolicyError),
    #[error("planner: {0}")]
    Planner(#[from] th_planner::PlannerError),
    #[error("a message from another stage is malformed: {0}")]
    BadMessage(#[from] BadEnum),
    #[error("message capacity: {0}")]
    Capacity(#[from] CapacityError),
    #[error("{stage:?} stage: step called before reset; call reset(episode start) first")]
    NotReset { stage: StageId },
    #[error("world: {0}")]
    World(String),
    /// The config asks for test scaffolding that this build of the runtime leaves out.
    #[error("{what} needs trihelper-runtime built with feature \"{feature}\" ({gives})")]
    FeatureOff {
        /// What the config asked for, e.g. `world_backend = "box"`.
        what: &'static str,
        feature: &'static str,
        /// What the feature brings, e.g. `the test world`.
        gives: &'static str,
    },
    #[error("{0}")]
    Schedule(#[from] crate::schedule::CoreError),
}
