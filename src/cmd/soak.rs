//! `trihelper soak`: a long multi-process run (every stage its own process) on the embedded world,
//! optionally under a CPU hog and with random stage kills and stalls, that checks what a long
//! deployment needs: every episode ends with a recorded outcome, every miss is in the deadline
//! report, resident memory per stage does not grow past a bound, file descriptors are back to
//! their start values, and the run's own `/dev/shm` and iceoryx2 entries (those named with its
//! prefix) are gone. Entries of other iceoryx2 users are counted apart and reported, never
//! checked: another agent starting or ending beside the soak does not fail it. Progress on
//! stderr; the last stdout line is JSON; the exit status is non-zero when a check failed.

use anyhow::Context;
use serde_json::json;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Instant;
use trihelper_runtime::config::{parse_method, AppConfig, ConfigSources, Mode};
use trihelper_runtime::ipc::domain::{leftovers, ICEORYX_ROOT, SHM_DIR};
use trihelper_runtime::supervisor::hog::{cores, CpuHog};
use trihelper_runtime::supervisor::{run_multi_process, Chaos, RunOptions, Schedule, StageSet};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Steps to run (whole episodes, in order, wrapping around the episode list).
    #[arg(long, default_value_t = 20_000)]
    pub steps: u64,
    /// Scheduler mode.
    #[arg(long, default_value = "realtime", value_parser = ["lockstep", "realtime"])]
    pub mode: String,
    /// Preset of the embedded world.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// CPU hog processes (four per core, each busy 3 ms of every 4) for the whole soak.
    #[arg(long)]
    pub hog: bool,
    /// SIGKILL a random stage every N steps.
    #[arg(long, default_value_t = 0)]
    pub kill_every: u64,
    /// Stop (SIGSTOP) a random stage every N steps for `--stall-ms`, then continue it.
    #[arg(long, default_value_t = 0)]
    pub stall_every: u64,
    /// Length of a stall, ms (default: 3 step periods, well past every per-frame budget).
    #[arg(long, default_value_t = 300)]
    pub stall_ms: u64,
    /// Seed of the chaos picks.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Largest allowed growth of a stage's resident memory from start to end, MiB.
    #[arg(long, default_value_t = 64)]
    pub rss_bound_mib: u64,
    /// Config file (any subset of the sections of config/*.toml).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Config overrides, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Where to write the full deadline report JSON (with every miss event).
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
}

fn count_dir(path: &str) -> usize {
    std::fs::read_dir(path).map_or(0, |d| d.count())
}

/// Top-level entries of `/dev/shm` and the iceoryx2 root, split into this run's own (named with
/// `prefix`) and everyone else's. `leftovers` also finds own files in subfolders, so `own` can
/// exceed what the top-level count holds; `foreign` saturates at zero.
fn shm_entries(prefix: &str) -> (usize, usize) {
    let own = leftovers(prefix).len();
    let all = count_dir(SHM_DIR) + count_dir(ICEORYX_ROOT);
    (own, all.saturating_sub(own))
}

fn own_rss_kib() -> u64 {
    trihelper_runtime::supervisor::child::rss_kib(std::process::id()).unwrap_or(0)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut src = ConfigSources {
        file: a.config.clone(),
        method: parse_method("trihelper"),
        ..ConfigSources::default()
    };
    src.set("world.preset", a.preset.clone());
    src.set("runtime.mode", a.mode.as_str());
    for s in &a.set {
        src.push_override_str(s)?;
    }
    let cfg = AppConfig::load(&src)?;
    let mut schedule = Schedule::from_config(&cfg).map_err(anyhow::Error::msg)?;
    schedule.mode = if a.mode == "realtime" {
        Mode::Realtime
    } else {
        Mode::Lockstep
    };
    // Every injected kill is a restart: the soak's restart allowance is its kill count plus the
    // configured allowance for genuine crashes.
    let kills_planned = a.steps.checked_div(a.kill_every).map_or(0, |n| n + 1);
    schedule.max_restarts = schedule
        .max_restarts
        .saturating_add(u32::try_from(kills_planned).unwrap_or(u32::MAX));
    let num_episodes = trihelper_runtime::stages::build_world(&cfg)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .num_episodes();
    anyhow::ensure!(num_episodes > 0, "the world has no episodes");
    let exe = std::env::current_exe()?;
    let prefix = trihelper_runtime::ipc::domain::unique_prefix();
    let cfg_path = std::env::temp_dir().join(format!("{prefix}config.toml"));
    std::fs::write(&cfg_path, cfg.to_toml_string())
        .with_context(|| format!("write {}", cfg_path.display()))?;

    let fds_start = count_dir("/proc/self/fd");
    let (own_start, foreign_start) = shm_entries(&prefix);
    let rss_self_start = own_rss_kib();
    let hog = if a.hog {
        Some(CpuHog::start(&exe, cores())?)
    } else {
        None
    };
    // Enough episodes for the steps even if each took one step; the sink stops at the target.
    let episodes: Vec<usize> = (0..a.steps.max(1) as usize).map(|i| i % num_episodes).collect();
    let opts = RunOptions {
        prefix: Some(prefix.clone()),
        exe,
        stages: StageSet::Real {
            config: cfg_path.clone(),
        },
        schedule,
        episodes,
        faults: Vec::new(),
        kills: Vec::new(),
        chaos: Chaos {
            kill_every: a.kill_every,
            stall_every: a.stall_every,
            stall_ms: a.stall_ms,
            seed: a.seed,
        },
        report_path: a.report.clone(),
        record: None,
        env_replay: None,
        keep_step_times: false,
    };
    let t0 = Instant::now();
    let (mut steps, mut episodes_done, mut successes) = (0u64, 0u64, 0u64);
    let mut outcomes: BTreeMap<String, u64> = BTreeMap::new();
    let mut episode_misses = 0u64;
    // The run's own entries while it runs (after its first episode): shows that the prefix
    // finds them, so that "none left at the end" is not true for want of looking.
    let mut own_during = 0usize;
    let target = a.steps;
    let r = run_multi_process(&opts, &mut |rec| {
        steps += rec.metrics.steps as u64;
        episodes_done += 1;
        if episodes_done == 1 {
            own_during = leftovers(&prefix).len();
        }
        successes += rec.metrics.success as u64;
        *outcomes.entry(rec.stop_reason.name().to_string()).or_default() += 1;
        episode_misses += rec.deadline_misses.values().map(|v| *v as u64).sum::<u64>();
        if episodes_done.is_multiple_of(5) || steps >= target {
            eprintln!(
                "soak: {steps} / {target} steps, {episodes_done} episodes, {:.0} s",
                t0.elapsed().as_secs_f64()
            );
        }
        if steps >= target {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let _ = std::fs::remove_file(&cfg_path);
    let hog_processes = hog.as_ref().map_or(0, |h| h.processes());
    drop(hog);
    let report = r.map_err(|e| anyhow::anyhow!("the soak's run failed after {steps} steps: {e}"))?;
    // Stage processes are gone and shared memory removed by now; give the kernel a moment to
    // close the last descriptors of reaped children.
    std::thread::sleep(std::time::Duration::from_millis(200));
    let fds_end = count_dir("/proc/self/fd");
    let (own_end, foreign_end) = shm_entries(&prefix);
    let rss_self_end = own_rss_kib();
    let bound_kib = a.rss_bound_mib * 1024;
    let rss_ok = report
        .stage_rss_kib
        .values()
        .all(|[s, e]| *s == 0 || *e == 0 || e.saturating_sub(*s) <= bound_kib);
    let restarts: u64 = report.restarts.values().map(|v| *v as u64).sum();
    let checks = json!({
        "steps_reached": steps >= target,
        "every_episode_recorded": report.episodes as u64 == episodes_done,
        "misses_in_report": report.misses >= episode_misses,
        "rss_within_bound": rss_ok,
        "fds_back": fds_end <= fds_start,
        "own_shm_seen_during_run": own_during > 0,
        "own_shm_gone": own_end == 0,
    });
    let ok = checks
        .as_object()
        .is_some_and(|m| m.values().all(|v| v == &json!(true)));
    let misses_by_kind = report
        .events
        .iter()
        .fold(BTreeMap::<String, u64>::new(), |mut m, e| {
            *m.entry(format!("{:?}", e.kind).to_lowercase()).or_default() += 1;
            m
        });
    let out = json!({
        "ok": ok, "checks": checks,
        "mode": a.mode, "preset": a.preset, "hog_processes": hog_processes,
        "kill_every": a.kill_every, "stall_every": a.stall_every, "stall_ms": a.stall_ms,
        "wall_s": t0.elapsed().as_secs_f64(),
        "steps": steps, "episodes": episodes_done, "successes": successes, "outcomes": outcomes,
        "misses": report.misses, "misses_by_kind_first_events": misses_by_kind,
        "step_p50_ms": report.step.p50_ms, "step_p99_ms": report.step.p99_ms, "step_max_ms": report.step.max_ms,
        "restarts": report.restarts, "restarts_total": restarts,
        "kills_injected": report.kills_injected, "stalls_injected": report.stalls_injected,
        "stage_rss_kib": report.stage_rss_kib, "rss_bound_mib": a.rss_bound_mib,
        "supervisor_rss_kib": [rss_self_start, rss_self_end],
        "fds": [fds_start, fds_end], "own_shm_entries": [own_start, own_during, own_end],
        "foreign_shm_entries": [foreign_start, foreign_end],
    });
    println!("{out}");
    anyhow::ensure!(ok, "a soak check failed: {checks}");
    Ok(())
}
