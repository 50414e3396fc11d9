//! The stage graph (data, `config/graph.toml`) and the scheduler core every runner drives.

pub mod core;
pub mod graph;

pub use self::core::{Core, CoreError, DecisionState, Outcome, StepEnd, Transport, WorldOutcome, STEP_SLACK};
pub use graph::{Graph, GraphError, Role, Stream};
