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
    /// Also choose per-target [yes_score, unsure_score] on these frames (docs/detection.md
    /// "Per-class thresholds"): the largest true-yes minus false-yes rate, for targets with at
    /// least 20 positive and 20 negative candidates.
    #[arg(long)]
    choose_thresholds: bool,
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
    let mut json = serde_json::to_value(&report)?;
    if args.choose_thresholds {
        let chosen = verifier::choose_scores(&report, &spec.second_look, 20);
        eprintln!("\nper-target scores (largest true-yes minus false-yes rate):\n\n| target | yes / unsure | true-yes rate | false-yes rate | positives | negatives |\n|---|---|---|---|---|---|");
        let mut toml_line = String::from("class_scores = { ");
        for (c, (y, u, tp, fp, p, n)) in &chosen {
            eprintln!("| {c} | {y:.2} / {u:.3} | {tp:.2} | {fp:.2} | {p} | {n} |");
            toml_line += &format!("{c} = [{y:.2}, {u:.3}], ");
        }
        eprintln!(
            "\n[perception.second_look]\n{} }}",
            toml_line.trim_end_matches(", ")
        );
        json["chosen_scores"] = serde_json::to_value(&chosen)?;
    }
    println!("{}", serde_json::to_string(&json)?);
    Ok(())
}
