//! `trihelper replay FILE.mcap` and `trihelper bench replay FILE.mcap`: a recording's frames fed
//! to the agent's stages, each in its own process as in a live run; the replay compares every
//! downstream message with the recording, the benchmark prints the deadline report.

use anyhow::Context;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use trihelper_runtime::config::{AppConfig, Mode};
use trihelper_runtime::recording::{compare_logs, scan, LogIndex, LogReader, RecordOptions, RunInfo, Topic};
use trihelper_runtime::supervisor::{run_multi_process, DeadlineReport, RunOptions, Schedule, StageSet};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The recording (from `trihelper run --record` or `trihelper eval --record`).
    pub file: PathBuf,
    /// Replay only the first N complete episodes.
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Scheduler mode of the replay (default lockstep; only lockstep replays of lockstep
    /// recordings are compared bit for bit).
    #[arg(long, value_parser = ["lockstep", "realtime"], default_value = "lockstep")]
    pub mode: String,
    /// Keep the replay's own recording here (default: a temporary file, removed afterwards).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Do not replay: compare FILE with this other recording (record A == record B).
    #[arg(long, value_name = "OTHER.mcap")]
    pub against: Option<PathBuf>,
    /// Do not replay: print what the recording holds (run information, episodes, messages per
    /// channel) as JSON.
    #[arg(long)]
    pub info: bool,
}

#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// The recording.
    pub file: PathBuf,
    /// Scheduler mode.
    #[arg(long, value_parser = ["lockstep", "realtime"], default_value = "realtime")]
    pub mode: String,
    /// Step period (and step deadline), ms.
    #[arg(long, default_value_t = 100.0)]
    pub period_ms: f64,
    /// Replay only the first N complete episodes.
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Where to write the deadline report JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// A recording ready to be replayed: its run information, what it holds and the episodes to run.
struct Prepared {
    info: RunInfo,
    index: LogIndex,
    episodes: Vec<usize>,
    numbers: BTreeSet<u64>,
    cfg: AppConfig,
}

fn prepare(file: &Path, limit: Option<usize>) -> anyhow::Result<Prepared> {
    let (info, index) = scan(file)?;
    trihelper_runtime::recording::replay_env::check_replayable(&info, file)?;
    if let Some(t) = &index.truncated {
        eprintln!("note: {t}");
    }
    anyhow::ensure!(
        !info.config.is_empty(),
        "{}: recorded with synthetic stages, which have nothing to replay into",
        file.display()
    );
    let cfg = AppConfig::from_toml_str(&info.config, &format!("{} (recorded config)", file.display()))?;
    let complete: Vec<_> = index.episodes.iter().filter(|e| e.complete).collect();
    let dropped = index.episodes.len() - complete.len();
    if dropped > 0 {
        eprintln!("note: {dropped} episode(s) did not end in the recording and are not replayed");
    }
    let complete: Vec<_> = complete.into_iter().take(limit.unwrap_or(usize::MAX)).collect();
    anyhow::ensure!(
        !complete.is_empty(),
        "{}: no complete episode to replay (the recording ended during its first episode)",
        file.display()
    );
    Ok(Prepared {
        episodes: complete.iter().map(|e| e.index).collect(),
        numbers: complete.iter().map(|e| e.episode).collect(),
        info,
        index,
        cfg,
    })
}

fn replay_run(
    file: &Path,
    p: &Prepared,
    mode: Mode,
    period_ms: Option<f64>,
    record: Option<RecordOptions>,
    report_path: Option<PathBuf>,
) -> anyhow::Result<DeadlineReport> {
    let prefix = trihelper_runtime::ipc::domain::unique_prefix();
    let cfg_path = std::env::temp_dir().join(format!("{prefix}config.toml"));
    std::fs::write(&cfg_path, &p.info.config).with_context(|| format!("write {}", cfg_path.display()))?;
    let mut schedule = Schedule::from_config(&p.cfg).map_err(anyhow::Error::msg)?;
    schedule.mode = mode;
    if let Some(ms) = period_ms {
        anyhow::ensure!(
            ms.is_finite() && ms > 0.0,
            "--period-ms must be a positive number"
        );
        schedule.step_period_ms = ms;
        schedule.step_deadline_ms = ms;
    }
    let opts = RunOptions {
        prefix: Some(prefix),
        exe: std::env::current_exe()?,
        stages: StageSet::Real {
            config: cfg_path.clone(),
        },
        schedule,
        episodes: p.episodes.clone(),
        faults: Vec::new(),
        kills: Vec::new(),
        chaos: Default::default(),
        report_path,
        record,
        env_replay: Some(file.to_path_buf()),
        keep_step_times: false,
    };
    let r = run_multi_process(&opts, &mut |rec| {
        eprintln!(
            "episode {} ({}): {} steps, success {}",
            rec.index, rec.episode_id, rec.metrics.steps, rec.metrics.success
        );
        std::ops::ControlFlow::Continue(())
    });
    let _ = std::fs::remove_file(&cfg_path);
    Ok(r?)
}

fn mode_of(s: &str) -> Mode {
    if s == "realtime" {
        Mode::Realtime
    } else {
        Mode::Lockstep
    }
}

fn print_comparison(cmp: &trihelper_runtime::recording::Comparison, episodes: usize) {
    for (stream, (n, eq)) in &cmp.compared {
        eprintln!("  {stream:<26} {eq:>7} / {n:<7} equal");
    }
    match &cmp.first {
        None if cmp.exact => eprintln!(
            "identical: every compared message equals the recording ({} messages)",
            cmp.compared.values().map(|c| c.0).sum::<u64>()
        ),
        None => eprintln!("compared what can be compared (see above)"),
        Some(d) => eprintln!("first divergence: {d}"),
    }
    println!(
        "{}",
        serde_json::json!({
            "identical": cmp.first.is_none(), "exact": cmp.exact, "compared": cmp.compared,
            "first_divergence": cmp.first, "episodes": episodes,
        })
    );
}

pub fn run(a: Args) -> anyhow::Result<()> {
    if a.info {
        let (info, index) = scan(&a.file)?;
        let mut info = serde_json::to_value(&info)?;
        if let Some(o) = info.as_object_mut() {
            o.remove("config");
        }
        println!("{}", serde_json::json!({"run": info, "log": index}));
        return Ok(());
    }
    if let Some(b) = &a.against {
        let mode = |p: &Path| -> anyhow::Result<String> { Ok(LogReader::open(p)?.info.mode) };
        let exact = mode(&a.file)? == "lockstep" && mode(b)? == "lockstep";
        let cmp = compare_logs(&a.file, b, exact, None)?;
        print_comparison(&cmp, 0);
        if exact && cmp.first.is_some() {
            std::process::exit(1);
        }
        return Ok(());
    }
    let p = prepare(&a.file, a.episodes)?;
    let mode = mode_of(&a.mode);
    let exact = p.info.mode == "lockstep" && mode == Mode::Lockstep;
    eprintln!(
        "{}: {} recording by {}, {} episode(s) to replay, {} messages",
        a.file.display(),
        p.info.mode,
        p.info.build,
        p.episodes.len(),
        p.index.messages.values().sum::<u64>()
    );
    if !exact {
        eprintln!(
            "note: a {} recording replayed in {} mode is not bit-exact (stages may have skipped or \
             reused steps); messages are matched by stream, episode and step and counted",
            p.info.mode, a.mode
        );
    }
    let temp = a.out.is_none();
    let out = a.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!(
            "{}replay.mcap",
            trihelper_runtime::ipc::domain::unique_prefix()
        ))
    });
    let mut rec = RecordOptions::new(&out);
    rec.topics.remove(&Topic::MapImage);
    rec.overwrite = true;
    let result = replay_run(&a.file, &p, mode, None, Some(rec), None)
        .and_then(|_| Ok(compare_logs(&a.file, &out, exact, Some(&p.numbers))?));
    if temp {
        let _ = std::fs::remove_file(&out);
    }
    let cmp = result?;
    print_comparison(&cmp, p.episodes.len());
    if exact && cmp.first.is_some() {
        std::process::exit(1);
    }
    Ok(())
}

pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    let p = prepare(&a.file, a.episodes)?;
    let report = replay_run(
        &a.file,
        &p,
        mode_of(&a.mode),
        Some(a.period_ms),
        None,
        a.report.clone(),
    )?;
    eprintln!(
        "{} steps of {} episode(s) from {} at a {} ms period ({}):",
        report.steps,
        report.episodes,
        a.file.display(),
        a.period_ms,
        report.mode
    );
    for (name, s) in report.stages.iter().chain([(&"step".to_string(), &report.step)]) {
        eprintln!(
            "  {name:<12} p50 {:>7.2} ms  p99 {:>7.2} ms  max {:>7.2} ms  misses {}",
            s.p50_ms, s.p99_ms, s.max_ms, s.misses
        );
    }
    let mut actions: std::collections::BTreeMap<String, u64> = Default::default();
    for e in &report.events {
        *actions.entry(e.policy.clone()).or_insert(0) += 1;
    }
    println!(
        "{}",
        serde_json::json!({
            "file": a.file, "mode": report.mode, "period_ms": a.period_ms, "steps": report.steps,
            "episodes": report.episodes, "step": report.step, "stages": report.stages,
            "misses": report.misses, "overrun_actions": actions,
        })
    );
    Ok(())
}
