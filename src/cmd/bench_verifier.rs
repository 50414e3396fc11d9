//! `trihelper bench verifier`: the second look on the first detector's goal-class candidates,
//! split by what each candidate really is, with the simulated VLM's rates fitted to it.

use crate::detector_eval::verifier::{self, VerifierSpec};
use trihelper_runtime::config::{AppConfig, ConfigSources};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Config file whose [perception.coco] and [perception.second_look] are used (defaults otherwise).
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    #[command(flatten)]
    frames: crate::cmd::bench_detector::FrameSetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let src = ConfigSources {
        file: args.config.clone(),
        ..Default::default()
    };
    let cfg = AppConfig::load(&src)?;
    let spec = VerifierSpec {
        set: args.frames.frame_set()?,
        detector: cfg.perception.coco.clone(),
        second_look: cfg.perception.second_look.clone(),
        look_alikes: trihelper_runtime::stages::second_look::look_alikes(&cfg),
    };
    eprintln!(
        "bench verifier: {} then a second look with {} on {} frames ({} houses of {}, {} furniture)",
        spec.detector.model.name(),
        spec.second_look.model.name(),
        spec.set.frames(),
        spec.set.houses,
        args.frames.preset,
        args.frames.furniture
    );
    let report = verifier::run(&spec, &mut |line| eprintln!("{line}"))?;
    eprintln!("{}", verifier::table(&report));
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
