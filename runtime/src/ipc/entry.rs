//! Entry point of a stage process (`trihelper stage <name> ...`).

use super::error::{IpcError, IpcResult};
use super::stage_io::StageLogic;
use super::stage_main::{run_stage_process, Fault};
use super::synthetic::{SyntheticSpec, SyntheticStage};
use std::path::PathBuf;
use th_types::StageId;

/// What a stage process is told on its command line.
#[derive(Debug, Clone)]
pub struct StageArgs {
    pub stage: StageId,
    pub prefix: String,
    /// Synthetic stand-in (JSON [`SyntheticSpec`]) instead of the real adapter.
    pub synthetic: Option<SyntheticSpec>,
    /// The run's TOML config (real adapters).
    pub config: Option<PathBuf>,
    pub fault: Option<Fault>,
    /// Environment only: serve this log's frames instead of a world (`trihelper replay`).
    pub replay: Option<PathBuf>,
}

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
    let logic: Box<dyn StageLogic> = match (&args.synthetic, &args.config) {
        _ if args.stage == StageId::Environment && args.replay.is_some() => {
            let path = args.replay.as_deref().unwrap_or(std::path::Path::new(""));
            Box::new(
                crate::recording::replay_env::ReplayEnv::open(path).map_err(|e| IpcError::Stage {
                    stage: "environment",
                    detail: e.to_string(),
                })?,
            )
        }
        (Some(spec), _) => Box::new(SyntheticStage::new(args.stage, *spec)),
        (None, Some(path)) => super::real::build(args.stage, path)?,
        (None, None) => {
            return Err(IpcError::Protocol(
                "a stage needs --synthetic <json> or --config <file>".into(),
            ))
        }
    };
    run_stage_process(&args.prefix, logic, args.fault, &crate::supervisor::signals::STOP)
}
