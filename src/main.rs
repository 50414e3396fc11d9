//! `trihelper`: the TriHelper-RT command-line tool.

#![forbid(unsafe_code)]

mod cmd;
mod detector_eval;
mod eval;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "trihelper",
    version,
    about = "TriHelper-RT: a real-time zero-shot ObjectNav agent runtime"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate a method on the embedded world (the main job).
    Eval(cmd::eval::Args),
    /// Run every method on the same episodes and print the ablation table (paper Table II).
    Ablate(cmd::ablate::Args),
    /// Paired differences of finished runs against the first (ΔSR, ΔSPL, failure shares, McNemar).
    Compare(cmd::compare::Args),
    /// Combine the output folders of `eval --shard K/N` jobs into one summary.
    Merge(cmd::merge::Args),
    /// Render a scene: top-down map and the first frames of an episode.
    Scene(cmd::scene::Args),
    /// Benchmarks (last stdout line is a JSON object).
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Language prior table.
    #[command(subcommand)]
    Prior(PriorCommand),
    /// Perception tools.
    #[command(subcommand)]
    Perception(PerceptionCommand),
    /// Run episodes with every stage in its own process (iceoryx2), with deadlines and supervision.
    Run(cmd::run::Args),
    /// A long multi-process run under optional contention and chaos; checks memory, file
    /// descriptors and shared memory at the end.
    Soak(cmd::soak::Args),
    /// Replay a recording through the agent's stages (separate processes) and compare every
    /// downstream message with it; exits 1 at the first divergence.
    Replay(cmd::replay::Args),
    /// The external-environment message contract as this binary lays it out (docs/contract.md).
    Contract(cmd::contract::Args),
    /// Check and print the stage graph (config/graph.toml) with its budgets and overrun policies.
    Graph(cmd::graph::Args),
    /// Internal: one stage process of `trihelper run`.
    #[command(hide = true)]
    Stage(cmd::stage::Args),
    /// Internal: one busy-looping CPU hog process (`bench ipc --hog`, `soak --hog`).
    #[command(hide = true)]
    Hog,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Rasterizer speed: RGB + depth + instance + class per frame.
    Render(cmd::bench_render::Args),
    /// Semantic-map update and frontier extraction speed.
    Map(cmd::bench_map::Args),
    /// Fast Marching solve speed on a grid.
    Fmm(cmd::bench_fmm::Args),
    /// Observation hand-off between processes: iceoryx2 vs a Unix socket.
    Ipc(cmd::bench_ipc::Args),
    /// Whole-pipeline step latency, multi-process and in-process, lockstep and realtime.
    Step(cmd::bench_step::Args),
    /// A recording replayed through the real stages under deadlines (realtime) at a given rate.
    Replay(cmd::replay::BenchArgs),
    /// What `--record` costs: realtime step latency with and without recording, interleaved.
    Record(cmd::bench_record::Args),
    /// How the cost grows with the work: image size, map size, grid size; memory per stage.
    Scaling(cmd::bench_scaling::Args),
    /// The COCO detector against the world's ground truth: recall, precision, mask IoU, latency.
    Detector(cmd::bench_detector::Args),
    /// The second-look verifier on the detector's candidates, and the simulated VLM fitted to it.
    Verifier(cmd::bench_verifier::Args),
    /// An external environment (the Python peer) against the built-in world, per step.
    Bridge(cmd::bench_bridge::Args),
}

#[derive(Subcommand, Debug)]
enum PerceptionCommand {
    /// Fit the simulated detector to the real COCO detector on the bench frames.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Fit the detector's miss model (target fusion's weight of a missed object) on the bench frames.
    FitMissModel(cmd::fit_miss::FitMissArgs),
}

#[derive(Subcommand, Debug)]
enum PriorCommand {
    /// Build the distilled prior table from the MiniLM model.
    Build(cmd::prior::BuildArgs),
}

/// The log filter when `TRIHELPER_LOG` is not set: errors, and the world's warnings (what loading
/// a scene or dataset lost: goal categories, episodes, nodes the mapping ignored), which the user
/// must see.
const DEFAULT_LOG: &str = "error,th_world=warn";

fn main() {
    let filter = std::env::var("TRIHELPER_LOG").unwrap_or_else(|_| DEFAULT_LOG.to_string());
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::builder()
                .with_default_directive(tracing_subscriber::filter::LevelFilter::ERROR.into())
                .parse_lossy(filter),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(a) => cmd::eval::run(a),
        Command::Ablate(a) => cmd::ablate::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Scene(a) => cmd::scene::run(a),
        Command::Contract(a) => cmd::contract::run(a),
        Command::Graph(a) => cmd::graph::run(a),
        Command::Bench(BenchCommand::Render(a)) => cmd::bench_render::run(a),
        Command::Bench(BenchCommand::Map(a)) => cmd::bench_map::run(a),
        Command::Bench(BenchCommand::Fmm(a)) => cmd::bench_fmm::run(a),
        Command::Bench(BenchCommand::Ipc(a)) => cmd::bench_ipc::run(a),
        Command::Bench(BenchCommand::Step(a)) => cmd::bench_step::run(a),
        Command::Bench(BenchCommand::Replay(a)) => cmd::replay::bench(a),
        Command::Bench(BenchCommand::Record(a)) => cmd::bench_record::run(a),
        Command::Bench(BenchCommand::Scaling(a)) => cmd::bench_scaling::run(a),
        Command::Bench(BenchCommand::Detector(a)) => cmd::bench_detector::run(a),
        Command::Bench(BenchCommand::Verifier(a)) => cmd::bench_verifier::run(a),
        Command::Bench(BenchCommand::Bridge(a)) => cmd::bench_bridge::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Stage(a) => cmd::stage::run(a),
        Command::Soak(a) => cmd::soak::run(a),
        Command::Hog => trihelper_runtime::supervisor::hog::spin(),
        Command::Prior(PriorCommand::Build(a)) => cmd::prior::build(a),
        Command::Perception(PerceptionCommand::Calibrate(a)) => cmd::calibrate::run(a),
        Command::Perception(PerceptionCommand::FitMissModel(a)) => cmd::fit_miss::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_chain(&e));
        std::process::exit(2);
    }
}

/// The error and its causes, each cause left out when the message before already says it (many
/// of the project's errors quote their source).
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if !text.contains(&c) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&c);
        }
    }
    text
}
