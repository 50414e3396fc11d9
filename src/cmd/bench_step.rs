//! `trihelper bench step`: the whole pipeline's step latency per stage and end to end, with every
//! stage in its own process (iceoryx2) and in one process (a thread per stage), each in lockstep
//! and realtime mode, on the embedded world (default) or the runtime's box world. With
//! `--steps N` each configuration runs episodes until at least N steps were taken (for long
//! zero-miss runs). Last stdout line is JSON.

use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use trihelper_runtime::config::{parse_method, AppConfig, ConfigSources, Mode, WorldBackendKind};
use trihelper_runtime::episode::EpisodeRunner;
use trihelper_runtime::inproc::ThreadedRunner;
use trihelper_runtime::latency::LatencyHistogram;
use trihelper_runtime::supervisor::{DeadlineReport, MultiProcessRunner};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// World: `embedded` (th-world, the evaluation world) or `box` (the runtime's one-room test
    /// world, a slow ray-cast camera).
    #[arg(long, default_value = "embedded", value_parser = ["embedded", "box"])]
    pub world: String,
    /// Preset of the embedded world.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// Image width and height.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Episodes per configuration (ignored with `--steps`).
    #[arg(long, default_value_t = 2)]
    pub episodes: usize,
    /// Run each configuration until at least this many steps were taken (episodes in order,
    /// in batches of `--episodes`, wrapping around the episode list).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Step limit of an episode (default: the world's, 500 for the embedded world; 100 for the
    /// box world).
    #[arg(long)]
    pub max_steps: Option<u32>,
    /// Step deadline (and realtime period), ms.
    #[arg(long, default_value_t = 100.0)]
    pub step_deadline_ms: f64,
    /// Modes to run, comma-separated.
    #[arg(long, default_value = "lockstep,realtime", value_delimiter = ',', value_parser = ["lockstep", "realtime"])]
    pub modes: Vec<String>,
    /// Skip the in-process runs.
    #[arg(long)]
    pub no_inproc: bool,
    /// Config file (any subset of the sections of config/*.toml), embedded world only.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Extra config overrides, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Another `trihelper` binary (e.g. a build of an earlier commit) to run the same benchmark
    /// with first, on the same machine in the same run; its JSON goes under `baseline` and the
    /// step figures of both are printed side by side.
    #[arg(long, value_name = "BIN")]
    pub baseline: Option<PathBuf>,
}

/// Exact quantiles (nearest rank) of every step's latency, ms.
fn exact(times: &[f32]) -> serde_json::Value {
    let mut v: Vec<f64> = times.iter().map(|&t| t as f64).collect();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| th_types::stats::quantile(&v, p).unwrap_or(0.0);
    json!({"count": v.len(), "p50_ms": q(0.5), "p99_ms": q(0.99), "p999_ms": q(0.999), "max_ms": v.last().copied()})
}

/// Runs `bin bench step` with the options an earlier build knows; returns its last stdout line.
fn run_baseline(bin: &std::path::Path, a: &Args) -> anyhow::Result<serde_json::Value> {
    let mut cmd = std::process::Command::new(bin);
    cmd.args(["bench", "step", "--world", &a.world, "--preset", &a.preset]);
    cmd.args(["--width", &a.width.to_string(), "--height", &a.height.to_string()]);
    cmd.args(["--episodes", &a.episodes.to_string()]);
    cmd.args(["--step-deadline-ms", &a.step_deadline_ms.to_string()]);
    cmd.args(["--modes", &a.modes.join(",")]);
    if let Some(s) = a.steps {
        cmd.args(["--steps", &s.to_string()]);
    }
    if let Some(m) = a.max_steps {
        cmd.args(["--max-steps", &m.to_string()]);
    }
    if a.no_inproc {
        cmd.arg("--no-inproc");
    }
    if let Some(c) = &a.config {
        cmd.arg("--config").arg(c);
    }
    for s in &a.set {
        cmd.args(["--set", s]);
    }
    eprintln!("baseline: {}", bin.display());
    let out = cmd
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| anyhow::anyhow!("cannot run the baseline {}: {e}", bin.display()))?;
    anyhow::ensure!(
        out.status.success(),
        "the baseline {} exited with {}; check that it is a trihelper binary with `bench step`",
        bin.display(),
        out.status
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or_default();
    serde_json::from_str(last)
        .map_err(|e| anyhow::anyhow!("the baseline's last stdout line is not JSON ({e}): {last}"))
}

pub(crate) fn summary(hists: &BTreeMap<String, LatencyHistogram>) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for (k, h) in hists {
        m.insert(
            k.clone(),
            json!({
                "count": h.total, "p50_ms": h.quantile_us(0.5) / 1e3, "p99_ms": h.quantile_us(0.99) / 1e3,
                "p999_ms": h.quantile_us(0.999) / 1e3, "max_ms": h.max_us / 1e3, "misses": h.misses,
            }),
        );
    }
    serde_json::Value::Object(m)
}

/// What one configuration measured.
#[derive(Default)]
pub(crate) struct ModeRun {
    pub hists: BTreeMap<String, LatencyHistogram>,
    pub misses: u64,
    pub steps: u64,
    pub episodes: usize,
}

/// Runs batches of `batch` episodes (wrapping around the list) until `target` steps (or one
/// batch when `target` is `None`).
pub(crate) fn run_mode(
    runner: &mut dyn EpisodeRunner,
    batch: usize,
    target: Option<u64>,
    label: &str,
) -> anyhow::Result<ModeRun> {
    let n = runner.num_episodes();
    anyhow::ensure!(n > 0, "the world has no episodes");
    let batch = batch.clamp(1, n);
    let mut run = ModeRun::default();
    let t0 = Instant::now();
    let mut next = 0usize;
    loop {
        let idx: Vec<usize> = (0..batch).map(|k| (next + k) % n).collect();
        next = (next + batch) % n;
        runner.run(&idx, &mut |rec| {
            for (k, h) in &rec.latency {
                run.hists.entry(k.clone()).or_default().merge(h);
            }
            run.misses += rec.deadline_misses.values().map(|v| *v as u64).sum::<u64>();
            run.steps += rec.metrics.steps as u64;
            run.episodes += 1;
            Ok(())
        })?;
        match target {
            Some(t) if run.steps < t => eprintln!(
                "{label}: {} / {t} steps, {} misses, {:.0} s",
                run.steps,
                run.misses,
                t0.elapsed().as_secs_f64()
            ),
            _ => break,
        }
    }
    Ok(run)
}

fn report_json(r: &DeadlineReport) -> serde_json::Value {
    serde_json::to_value(r)
        .map(|mut v| {
            if let Some(o) = v.as_object_mut() {
                o.remove("events");
            }
            v
        })
        .unwrap_or_default()
}

pub(crate) fn config(a: &Args, dir: &std::path::Path) -> anyhow::Result<AppConfig> {
    let mut cfg = if a.world == "box" {
        anyhow::ensure!(
            a.config.is_none() && a.set.is_empty(),
            "--config and --set apply to the embedded world only"
        );
        let mut c = trihelper_runtime::testing::tiny_config(dir, a.episodes, a.max_steps.unwrap_or(100))?;
        c.runtime.world_backend = WorldBackendKind::Box;
        c
    } else {
        let mut src = ConfigSources {
            file: a.config.clone(),
            method: parse_method("trihelper"),
            ..ConfigSources::default()
        };
        src.set("world.preset", a.preset.clone());
        if let Some(m) = a.max_steps {
            src.set("world.max_steps", m as i64);
        }
        for s in &a.set {
            src.push_override_str(s)?;
        }
        let mut c = AppConfig::load(&src)?;
        c.runtime.world_backend = WorldBackendKind::Embedded;
        c
    };
    cfg.world.width = a.width;
    cfg.world.height = a.height;
    cfg.runtime.step_deadline_ms = a.step_deadline_ms;
    Ok(cfg)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("th_bench_step_{}", std::process::id()));
    let result = run_in(&a, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn run_in(a: &Args, dir: &std::path::Path) -> anyhow::Result<()> {
    let mut cfg = config(a, dir)?;
    let mut out = serde_json::Map::new();
    let baseline = match &a.baseline {
        Some(bin) => Some(run_baseline(bin, a)?),
        None => None,
    };
    let (mut step_median, mut step_p99, mut rt_misses, mut rt_steps) = (None, None, None, None);
    for mode_name in &a.modes {
        let mode = if mode_name == "lockstep" {
            Mode::Lockstep
        } else {
            Mode::Realtime
        };
        cfg.runtime.mode = mode;
        let mut mp = MultiProcessRunner::new(&cfg)?;
        mp.keep_step_times = true;
        let label = format!("multi-process {mode_name}");
        let r = run_mode(&mut mp, a.episodes, a.steps, &label)?;
        let step_exact = exact(&mp.step_times_ms);
        let step = r.hists.get("step").cloned().unwrap_or_default();
        eprintln!(
            "{label}: {} steps in {} episodes, step p50 {:.2} ms, p99 {:.2} ms, misses {}",
            r.steps,
            r.episodes,
            step.quantile_us(0.5) / 1e3,
            step.quantile_us(0.99) / 1e3,
            r.misses
        );
        match mode {
            Mode::Lockstep => {
                step_median = Some(step.quantile_us(0.5) / 1e3);
                step_p99 = Some(step.quantile_us(0.99) / 1e3);
            }
            Mode::Realtime => {
                rt_misses = Some(r.misses);
                rt_steps = Some(r.steps);
            }
        }
        let rep = mp.last_report.as_ref().map(report_json).unwrap_or_default();
        out.insert(
            format!("multi_process_{mode_name}"),
            json!({"stages": summary(&r.hists), "misses": r.misses, "steps": r.steps,
                   "episodes": r.episodes, "step_exact": step_exact, "last_report": rep}),
        );
        if !a.no_inproc {
            let mut ip = ThreadedRunner::new(&cfg)?;
            let label = format!("in-process {mode_name}");
            let r = run_mode(&mut ip, a.episodes, a.steps, &label)?;
            out.insert(
                format!("in_process_{mode_name}"),
                json!({"stages": summary(&r.hists), "misses": r.misses, "steps": r.steps, "episodes": r.episodes}),
            );
        }
    }
    out.insert("world".into(), json!(a.world));
    if a.world == "embedded" {
        out.insert("preset".into(), json!(a.preset));
    }
    out.insert("width".into(), json!(a.width));
    out.insert("height".into(), json!(a.height));
    out.insert("step_deadline_ms".into(), json!(a.step_deadline_ms));
    out.insert("step_median_ms".into(), json!(step_median));
    out.insert("step_p99_ms".into(), json!(step_p99));
    out.insert("misses".into(), json!(rt_misses));
    out.insert("realtime_steps".into(), json!(rt_steps));
    if let Some(b) = baseline {
        print_comparison(&b, &out);
        out.insert("baseline".into(), b);
    }
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}

/// Step p50/p99 and misses of the baseline and this build, per configuration (stderr).
fn print_comparison(base: &serde_json::Value, new: &serde_json::Map<String, serde_json::Value>) {
    eprintln!(
        "{:<26} {:>14} {:>14} {:>9}",
        "configuration", "p50 ms", "p99 ms", "misses"
    );
    for (k, v) in new {
        let Some(stages) = v.get("stages") else { continue };
        let f =
            |s: &serde_json::Value, q: &str| s.get("step").and_then(|x| x.get(q)).and_then(|x| x.as_f64());
        let b = base.get(k);
        let bs = b.and_then(|b| b.get("stages"));
        let show = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.2}"));
        eprintln!(
            "{:<26} {:>6} -> {:<6} {:>6} -> {:<6} {:>3} -> {}",
            k,
            show(bs.and_then(|s| f(s, "p50_ms"))),
            show(f(stages, "p50_ms")),
            show(bs.and_then(|s| f(s, "p99_ms"))),
            show(f(stages, "p99_ms")),
            b.and_then(|b| b.get("misses"))
                .and_then(|m| m.as_u64())
                .map_or("-".into(), |m| m.to_string()),
            v.get("misses").and_then(|m| m.as_u64()).unwrap_or(0)
        );
    }
}
