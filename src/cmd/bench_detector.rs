//! `trihelper bench detector`: per-category recall and precision of the shipped COCO detector
//! against the world's ground truth, mask IoU of the depth cut, and latency on 1 and 2 threads.

use crate::detector_eval::{self, frames::FrameSet, BenchSpec};
use th_perception::detector::NanodetInput;
use th_perception::{DetectorConfig, DetectorModel, EngineKind};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Detector: nanodet or centernet.
    #[arg(long, default_value = "nanodet", value_parser = ["nanodet", "centernet"])]
    model: String,
    /// Engine: auto (ONNX Runtime if present, else tract), ort or tract.
    #[arg(long, default_value = "auto", value_parser = ["auto", "ort", "tract"])]
    engine: String,
    #[command(flatten)]
    frames: FrameSetArgs,
    /// Score thresholds to report (comma-separated; the lowest also scores the masks).
    #[arg(long, default_value = "0.3,0.5", value_delimiter = ',')]
    thresholds: Vec<f32>,
    /// Thread counts to time (comma-separated; the first also gives the accuracy).
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    threads: Vec<usize>,
    /// NanoDet input normalisation: bgr_mean_std or rgb_unit.
    #[arg(long, default_value = "bgr_mean_std", value_parser = ["bgr_mean_std", "rgb_unit"])]
    nanodet_input: String,
    /// Depth cut: quantile of the box core's depths taken as the object's depth.
    #[arg(long, default_value_t = th_perception::detector::DepthCut::default().percentile)]
    depth_percentile: f32,
    /// Depth cut: half-width of the depth band, metres.
    #[arg(long, default_value_t = th_perception::detector::DepthCut::default().band_m)]
    depth_band_m: f32,
    /// Folder of the ONNX files [default: models/detector in the data folders, docs/install.md].
    #[arg(long)]
    model_dir: Option<String>,
    /// Also choose a score threshold per goal category among --thresholds: the one with the
    /// highest F-beta on these frames for this beta (docs/detection.md "Per-class thresholds"
    /// uses 0.5: a false positive can end an episode, a miss is made up by the next views).
    #[arg(long)]
    choose_thresholds: Option<f64>,
}

/// The bench frames (shared by `bench detector`, `bench verifier` and `perception calibrate`).
#[derive(clap::Args, Debug, Clone)]
pub struct FrameSetArgs {
    /// Scene preset of the houses.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// Houses (seeds first_seed, first_seed + 1, ...).
    #[arg(long, default_value_t = 25)]
    pub houses: usize,
    #[arg(long, default_value_t = 1000)]
    pub first_seed: u64,
    /// Poses 1–3.5 m from a goal instance, per house.
    #[arg(long, default_value_t = 14)]
    pub near_goal: usize,
    /// Random poses per house.
    #[arg(long, default_value_t = 6)]
    pub random: usize,
    /// Furniture: sweethome3d (the Debian catalog, the default with a real detector) or procedural.
    #[arg(long, default_value = "sweethome3d", value_parser = ["sweethome3d", "procedural"])]
    pub furniture: String,
}

impl FrameSetArgs {
    pub fn frame_set(&self) -> anyhow::Result<FrameSet> {
        Ok(FrameSet {
            preset: self.preset.clone(),
            first_seed: self.first_seed,
            houses: self.houses.max(1),
            near_goal_per_house: self.near_goal,
            random_per_house: self.random,
            furniture_dir: crate::cmd::furniture_dir(&self.furniture)?,
        })
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let spec = spec(&args)?;
    eprintln!(
        "bench detector: {} on {} frames ({} houses of {}, {} furniture), thresholds {:?}, threads {:?}",
        args.model,
        spec.set.frames(),
        spec.set.houses,
        args.frames.preset,
        args.frames.furniture,
        args.thresholds,
        args.threads
    );
    let report = detector_eval::run(&spec, None, &mut |line| eprintln!("{line}"))?;
    eprintln!("{}", detector_eval::table(&report));
    let mut json = serde_json::to_value(&report)?;
    if let Some(beta) = args.choose_thresholds {
        anyhow::ensure!(
            beta.is_finite() && beta > 0.0,
            "--choose-thresholds takes a positive beta, e.g. 0.5"
        );
        let chosen = detector_eval::choose_thresholds(&report, beta);
        eprintln!("\nper-category thresholds (highest F-beta, beta {beta}):\n\n| category | threshold | recall | precision | F-beta |\n|---|---|---|---|---|");
        let mut line = String::from("class_score_thresholds = { ");
        for (c, (t, r, p, f1)) in &chosen {
            eprintln!("| {c} | {t:.2} | {r:.2} | {p:.2} | {f1:.2} |");
            line += &format!("{c} = {t:.2}, ");
        }
        eprintln!("\n[perception.coco]\n{} }}", line.trim_end_matches(", "));
        json["chosen_thresholds"] = serde_json::to_value(&chosen)?;
    }
    println!("{}", serde_json::to_string(&json)?);
    Ok(())
}

/// The bench's frames and detector from the command line.
pub fn spec(args: &Args) -> anyhow::Result<BenchSpec> {
    anyhow::ensure!(
        !args.thresholds.is_empty() && args.thresholds.iter().all(|t| (0.0..=1.0).contains(t)),
        "--thresholds must be scores in [0, 1]"
    );
    anyhow::ensure!(
        !args.threads.is_empty() && args.threads.iter().all(|&t| (1..=64).contains(&t)),
        "--threads must be counts in 1..=64"
    );
    let detector = DetectorConfig {
        model: if args.model == "centernet" {
            DetectorModel::Centernet
        } else {
            DetectorModel::Nanodet
        },
        engine: match args.engine.as_str() {
            "ort" => EngineKind::Ort,
            "tract" => EngineKind::Tract,
            _ => EngineKind::Auto,
        },
        model_dir: args.model_dir.clone().unwrap_or_default(),
        nanodet_input: if args.nanodet_input == "rgb_unit" {
            NanodetInput::RgbUnit
        } else {
            NanodetInput::BgrMeanStd
        },
        depth_cut: th_perception::detector::DepthCut {
            percentile: args.depth_percentile,
            band_m: args.depth_band_m,
            ..Default::default()
        },
        ..DetectorConfig::default()
    };
    detector.validate()?;
    let spec = BenchSpec {
        set: args.frames.frame_set()?,
        detector,
        thresholds: args.thresholds.clone(),
        threads: args.threads.clone(),
    };
    Ok(spec)
}
