//! `trihelper bench step`: the whole pipeline's step latency per stage and end to end, with every
//! stage in its own process (iceoryx2) and in one process (a thread per stage), each in lockstep
//! and realtime mode. Last stdout line is JSON.

use serde_json::json;
use std::collections::BTreeMap;
use trihelper_runtime::config::{AppConfig, Mode};
use trihelper_runtime::episode::EpisodeRunner;
use trihelper_runtime::inproc::ThreadedRunner;
use trihelper_runtime::latency::LatencyHistogram;
use trihelper_runtime::supervisor::{DeadlineReport, MultiProcessRunner};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Image width and height.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Episodes per configuration and their step limit (the box world).
    #[arg(long, default_value_t = 2)]
    pub episodes: usize,
    #[arg(long, default_value_t = 100)]
    pub max_steps: u32,
    /// Step deadline (and realtime period), ms.
    #[arg(long, default_value_t = 100.0)]
    pub step_deadline_ms: f64,
    /// Skip the in-process runs.
    #[arg(long)]
    pub no_inproc: bool,
}

fn summary(hists: &BTreeMap<String, LatencyHistogram>) -> serde_json::Value {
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

fn run_mode(
    runner: &mut dyn EpisodeRunner,
    episodes: usize,
) -> anyhow::Result<(BTreeMap<String, LatencyHistogram>, u64)> {
    let mut hists: BTreeMap<String, LatencyHistogram> = BTreeMap::new();
    let mut misses = 0u64;
    let idx: Vec<usize> = (0..episodes.min(runner.num_episodes())).collect();
    runner.run(&idx, &mut |rec| {
        for (k, h) in &rec.latency {
            hists.entry(k.clone()).or_default().merge(h);
        }
        misses += rec.deadline_misses.values().map(|v| *v as u64).sum::<u64>();
        Ok(())
    })?;
    Ok((hists, misses))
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

pub fn run(a: Args) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("th_bench_step_{}", std::process::id()));
    let mut cfg: AppConfig = trihelper_runtime::testing::tiny_config(&dir, a.episodes, a.max_steps)?;
    cfg.world.width = a.width;
    cfg.world.height = a.height;
    cfg.runtime.step_deadline_ms = a.step_deadline_ms;
    let mut out = serde_json::Map::new();
    let mut top = (0.0, 0.0, 0u64);
    for mode in [Mode::Lockstep, Mode::Realtime] {
        cfg.runtime.mode = mode;
        let name = if mode == Mode::Lockstep {
            "lockstep"
        } else {
            "realtime"
        };
        let mut mp = MultiProcessRunner::new(&cfg)?;
        let (hists, misses) = run_mode(&mut mp, a.episodes)?;
        let step = hists.get("step").cloned().unwrap_or_default();
        eprintln!(
            "multi-process {name}: step p50 {:.2} ms, p99 {:.2} ms, misses {misses}",
            step.quantile_us(0.5) / 1e3,
            step.quantile_us(0.99) / 1e3
        );
        if mode == Mode::Lockstep {
            top.0 = step.quantile_us(0.5) / 1e3;
            top.1 = step.quantile_us(0.99) / 1e3;
        } else {
            top.2 = misses;
        }
        let rep = mp.last_report.as_ref().map(report_json).unwrap_or_default();
        out.insert(
            format!("multi_process_{name}"),
            json!({"stages": summary(&hists), "misses": misses, "report": rep}),
        );
        if !a.no_inproc {
            let mut ip = ThreadedRunner::new(&cfg)?;
            let (hists, misses) = run_mode(&mut ip, a.episodes)?;
            out.insert(
                format!("in_process_{name}"),
                json!({"stages": summary(&hists), "misses": misses}),
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    out.insert("width".into(), json!(a.width));
    out.insert("height".into(), json!(a.height));
    out.insert("step_median_ms".into(), json!(top.0));
    out.insert("step_p99_ms".into(), json!(top.1));
    out.insert("misses".into(), json!(top.2));
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}
