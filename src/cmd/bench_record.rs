//! `trihelper bench record`: what `--record` costs the deadlines it measures. Realtime runs of
//! the multi-process runtime with and without recording, interleaved (off, on, off, on, ...) on
//! the same episodes so that the machine's drift hits both alike; per-stage and end-to-end
//! latency, misses, and the bytes written per step. Last stdout line is JSON.

use super::bench_step::{config, run_mode, summary, ModeRun};
use serde_json::json;
use std::path::PathBuf;
use th_types::stats::quantile;
use trihelper_runtime::config::Mode;
use trihelper_runtime::recording::{LogCompression, RecordOptions};
use trihelper_runtime::supervisor::MultiProcessRunner;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Preset of the embedded world.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Steps per configuration (each split over the rounds).
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Rounds; each runs without and then with recording.
    #[arg(long, default_value_t = 2)]
    pub rounds: u64,
    /// Step period (and deadline), ms.
    #[arg(long, default_value_t = 100.0)]
    pub period_ms: f64,
    /// Chunk compression of the recordings: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    pub compression: String,
    /// Where the recordings go (removed afterwards unless `--keep`).
    #[arg(long, default_value = "out/bench-record")]
    pub out: PathBuf,
    #[arg(long)]
    pub keep: bool,
}

/// Exact quantiles of the step latencies (the histograms' buckets are 12 % wide, too coarse
/// to resolve a 10 % difference).
fn exact(times: &mut [f64]) -> (f64, f64, f64, f64) {
    times.sort_by(f64::total_cmp);
    let q = |p| quantile(times, p).unwrap_or(0.0);
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    (q(0.5), q(0.99), times.last().copied().unwrap_or(0.0), mean)
}

fn stats(r: &ModeRun, times: &mut [f64]) -> serde_json::Value {
    let (p50, p99, max, mean) = exact(times);
    json!({
        "steps": r.steps, "episodes": r.episodes, "misses": r.misses,
        "step_p50_ms": p50, "step_p99_ms": p99, "step_max_ms": max, "step_mean_ms": mean,
        "stages": summary(&r.hists),
    })
}

fn merge(into: &mut ModeRun, r: ModeRun) {
    for (k, h) in &r.hists {
        into.hists.entry(k.clone()).or_default().merge(h);
    }
    into.misses += r.misses;
    into.steps += r.steps;
    into.episodes += r.episodes;
}

pub fn run(a: Args) -> anyhow::Result<()> {
    anyhow::ensure!(a.rounds >= 1, "--rounds must be at least 1");
    let compression: LogCompression = a.compression.parse()?;
    std::fs::create_dir_all(&a.out)?;
    let step_args = super::bench_step::Args {
        world: "embedded".into(),
        preset: a.preset.clone(),
        width: a.width,
        height: a.height,
        episodes: 2,
        steps: None,
        max_steps: None,
        step_deadline_ms: a.period_ms,
        modes: vec!["realtime".into()],
        no_inproc: true,
        config: None,
        set: Vec::new(),
        baseline: None,
    };
    let mut cfg = config(&step_args, &a.out)?;
    cfg.runtime.mode = Mode::Realtime;
    let per_round = a.steps.div_ceil(a.rounds);
    let (mut off, mut on) = (ModeRun::default(), ModeRun::default());
    let (mut bytes, mut dropped, mut files) = (0u64, 0u64, Vec::new());
    let (mut t_off, mut t_on): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut capture = (0.0f64, 0.0f64, 0.0f64);
    for round in 0..a.rounds {
        let mut plain = MultiProcessRunner::new(&cfg)?;
        plain.keep_step_times = true;
        let r = run_mode(
            &mut plain,
            2,
            Some(per_round),
            &format!("round {} without --record", round + 1),
        )?;
        merge(&mut off, r);
        t_off.extend(plain.step_times_ms.iter().map(|&t| t as f64));
        let mut rec = MultiProcessRunner::new(&cfg)?;
        rec.keep_step_times = true;
        let mut o = RecordOptions::new(a.out.join(format!("round{}.mcap", round + 1)));
        o.compression = compression;
        o.overwrite = true;
        rec.record = Some(o);
        let r = run_mode(
            &mut rec,
            2,
            Some(per_round),
            &format!("round {} with --record", round + 1),
        )?;
        merge(&mut on, r);
        t_on.extend(rec.step_times_ms.iter().map(|&t| t as f64));
        for s in &rec.recorded {
            bytes += s.bytes;
            dropped += s.dropped;
            files.push(s.path.clone());
            capture.0 = capture.0.max(s.capture_p50_us);
            capture.1 = capture.1.max(s.capture_p99_us);
            capture.2 = capture.2.max(s.capture_max_us);
        }
    }
    if !a.keep {
        for f in &files {
            let _ = std::fs::remove_file(f);
        }
    }
    let (off_stats, on_stats) = (stats(&off, &mut t_off), stats(&on, &mut t_on));
    let p99 = |v: &serde_json::Value| v["step_p99_ms"].as_f64().unwrap_or(0.0);
    let (p_off, p_on) = (p99(&off_stats), p99(&on_stats));
    let added = (p_on - p_off) / p_off.max(1e-9) * 100.0;
    let per_step = bytes as f64 / on.steps.max(1) as f64;
    eprintln!(
        "without --record: {} steps, step p99 {:.2} ms, {} misses",
        off.steps, p_off, off.misses
    );
    eprintln!(
        "with --record ({}): {} steps, step p99 {:.2} ms ({added:+.1} %), {} misses, {:.0} KiB per step, {dropped} dropped",
        a.compression,
        on.steps,
        p_on,
        on.misses,
        per_step / 1024.0
    );
    println!(
        "{}",
        json!({
            "preset": a.preset, "width": a.width, "height": a.height, "period_ms": a.period_ms,
            "rounds": a.rounds, "compression": a.compression,
            "without_record": off_stats, "with_record": on_stats,
            "capture_p50_us": capture.0, "capture_p99_us": capture.1, "capture_max_us": capture.2,
            "added_p99_percent": added, "added_misses": on.misses as i64 - off.misses as i64,
            "bytes": bytes, "bytes_per_step": per_step, "dropped_messages": dropped,
        })
    );
    Ok(())
}
