//! Entry point of a stage process (`trihelper stage <name> ...`).

use super::error::{IpcError, IpcResult};
use super::stage_io::StageLogic;
use super::stage_main::{run_stage_process, Fault};
#[cfg(feature = "dev")]
use super::synthetic::{SyntheticSpec, SyntheticStage};
use std::path::PathBuf;
use th_types::StageId;

/// What a stage process is told on its command line.
#[derive(Debug, Clone)]
pub struct StageArgs {
    pub stage: StageId,
    pub prefix: String,
    /// Synthetic stand-in (JSON [`SyntheticSpec`]) instead of the real adapter (feature `dev`).
    #[cfg(feature = "dev")]
    pub synthetic: Option<SyntheticSpec>,
    /// The run's TOML config (real adapters).
    pub config: Option<PathBuf>,
    pub fault: Option<Fault>,
    /// Environment only: serve this log's frames instead of a world (`trihelper replay`).
    pub replay: Option<PathBuf>,
}

impl StageArgs {
    /// Whether the stage runs a synthetic stand-in (never without the feature `dev`).
    pub fn is_synthetic(&self) -> bool {
        #[cfg(feature = "dev")]
        return self.synthetic.is_some();
        #[cfg(not(feature = "dev"))]
        return false;
    }
}

/// The synthetic stand-in the arguments ask for, if any.
#[cfg(feature = "dev")]
fn synthetic_logic(args: &StageArgs) -> Option<Box<dyn StageLogic>> {
    let spec = args.synthetic?;
    Some(Box::new(SyntheticStage::new(args.stage, spec)))
}

/// Synthetic stages are scaffolding (feature `dev`); this build has none.
#[cfg(not(feature = "dev"))]
fn synthetic_logic(_: &StageArgs) -> Option<Box<dyn StageLogic>> {
    None
}

/// What a stage is missing when it is told neither a config nor a stand-in.
const NEEDS_LOGIC: &str = if cfg!(feature = "dev") {
    "a stage needs --synthetic <json> or --config <file>"
} else {
    "a stage needs --config <file>"
};

/// Parses a stage name (`environment`, `perception`, `mapping`, `policy`, `planner`).
pub fn parse_stage(name: &str) -> IpcResult<StageId> {
    StageId::ALL
        .into_iter()
        .find(|s| s.name() == name)
        .ok_or_else(|| {
            IpcError::Protocol(format!(
                "unknown stage {name:?}: use environment, perception, mapping, policy or planner"
            ))
        })
}

/// Builds the stage's logic and runs the stage loop until shutdown.
pub fn stage_main(args: StageArgs) -> IpcResult<()> {
    crate::supervisor::signals::install();
    let logic: Box<dyn StageLogic> = if let (StageId::Environment, Some(path)) = (args.stage, &args.replay) {
        Box::new(
            crate::recording::replay_env::ReplayEnv::open(path).map_err(|e| IpcError::Stage {
                stage: "environment",
                detail: e.to_string(),
            })?,
        )
    } else if let Some(logic) = synthetic_logic(&args) {
        logic
    } else if let Some(path) = &args.config {
        super::real::build(args.stage, path)?
    } else {
        return Err(IpcError::Protocol(NEEDS_LOGIC.into()));
    };
    // The run's graph (the built-in one for synthetic stages and replays without a config).
    let graph = match &args.config {
        Some(path) if !args.is_synthetic() => {
            let cfg = super::real::load_config(path)?;
            crate::schedule::Graph::load(&cfg.runtime.graph).map_err(|e| IpcError::Protocol(e.to_string()))?
        }
        _ => crate::schedule::Graph::builtin()
            .map_err(|e| IpcError::Protocol(e.to_string()))?
            .clone(),
    };
    run_stage_process(
        &args.prefix,
        &graph,
        logic,
        args.fault,
        &crate::supervisor::signals::STOP,
    )
}
