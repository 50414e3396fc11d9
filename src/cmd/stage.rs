//! `trihelper stage <name>` (hidden): runs one pipeline stage as a process of a `trihelper run`.

use std::path::PathBuf;
use trihelper_runtime::ipc::entry::{parse_stage, stage_main, StageArgs};
use trihelper_runtime::ipc::stage_main::Fault;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// environment, perception, mapping, policy or planner.
    pub name: String,
    /// The run's iceoryx2 prefix.
    #[arg(long)]
    pub prefix: String,
    /// The run's config file (real stages).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Synthetic stand-in, as JSON (`SyntheticSpec`).
    #[arg(long)]
    pub synthetic: Option<String>,
    /// Test only: sleep this long before steps `fault_from .. fault_from + fault_steps`.
    #[arg(long)]
    pub fault_sleep_ms: Option<u64>,
    #[arg(long, default_value_t = 0)]
    pub fault_from: u32,
    #[arg(long, default_value_t = 0)]
    pub fault_steps: u32,
    /// Environment only: serve this recording's frames (`trihelper replay`).
    #[arg(long)]
    pub replay: Option<PathBuf>,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let synthetic = a
        .synthetic
        .as_deref()
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| anyhow::anyhow!("bad --synthetic JSON: {e}"))?;
    let fault = a.fault_sleep_ms.map(|sleep_ms| Fault {
        sleep_ms,
        from_step: a.fault_from,
        steps: a.fault_steps,
    });
    stage_main(StageArgs {
        stage: parse_stage(&a.name)?,
        prefix: a.prefix,
        synthetic,
        config: a.config,
        fault,
        replay: a.replay,
    })?;
    Ok(())
}
