//! `trihelper run`: one OS process per stage under the scheduler/supervisor; prints one JSON line
//! per episode and, last, the JSON deadline report.

use anyhow::Context;
use std::path::PathBuf;
use th_types::StageId;
use trihelper_runtime::config::{AppConfig, ConfigSources, Mode};
use trihelper_runtime::ipc::entry::parse_stage;
use trihelper_runtime::ipc::stage_main::Fault;
use trihelper_runtime::ipc::synthetic::SyntheticSpec;
use trihelper_runtime::supervisor::{run_multi_process, KillAt, RunOptions, Schedule, StageSet};

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Config file (any subset of the sections of config/*.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Config overrides, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Perception: simulated or coco (the real detector; see `trihelper eval --help`).
    #[arg(long, value_parser = ["simulated", "coco"])]
    pub perception: Option<String>,
    /// Furniture: auto, procedural or sweethome3d.
    #[arg(long, value_parser = ["auto", "procedural", "sweethome3d"])]
    pub furniture: Option<String>,
    /// Episodes to run (indices 0..N).
    #[arg(long, default_value_t = 1)]
    pub episodes: usize,
    /// Scheduler mode (overrides runtime.mode).
    #[arg(long, value_parser = ["lockstep", "realtime"])]
    pub mode: Option<String>,
    /// Synthetic stand-in stages (runtime tests and overhead benchmarks) instead of the real ones.
    #[arg(long)]
    pub synthetic: bool,
    /// Image width, pixels: `world.width` (640) for every world, the external peer's camera
    /// included; 160 with --synthetic. Wins over `--set world.width=...`.
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height, pixels: `world.height` (480); 120 with --synthetic.
    #[arg(long)]
    pub height: Option<u32>,
    /// Step limit of every episode: `world.max_steps` (500) for every world, the external
    /// peer's included (its commands carry it); 40 with --synthetic. Wins over `--set
    /// world.max_steps=...`.
    #[arg(long)]
    pub max_steps: Option<u32>,
    /// Where to write the deadline report JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// iceoryx2 prefix (default: a fresh unique one).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Test only: `stage:ms[:from_step[:steps]]`, the stage sleeps `ms` before those steps.
    #[arg(long = "fault-sleep", value_name = "STAGE:MS[:FROM[:STEPS]]")]
    pub fault_sleep: Vec<String>,
    /// Test only: `stage:step[:episode_pos[:idle]]`, SIGKILL the stage right after that step's
    /// command (`idle`: just before it, so the stage dies between commands within the step).
    #[arg(long = "kill", value_name = "STAGE:STEP[:EPISODE[:idle]]")]
    pub kill: Vec<String>,
    #[command(flatten)]
    pub rec: super::record_args::RecordArgs,
    #[command(flatten)]
    pub scenes: super::scene_args::SceneArgs,
    /// Environment: embedded (the built-in world) or external (an outside process over iceoryx2,
    /// docs/contract.md; needs --perception coco).
    #[arg(long, value_parser = ["embedded", "external"])]
    pub env: Option<String>,
}

fn num<T: std::str::FromStr>(s: Option<&str>, what: &str) -> anyhow::Result<Option<T>> {
    s.map(|v| v.parse::<T>().map_err(|_| anyhow::anyhow!("bad {what} `{v}`")))
        .transpose()
}

fn parse_fault(s: &str) -> anyhow::Result<(StageId, Fault)> {
    let mut it = s.split(':');
    let stage = parse_stage(it.next().unwrap_or_default())?;
    let sleep_ms = num(it.next(), "sleep ms")?.context("--fault-sleep needs STAGE:MS")?;
    let from_step = num(it.next(), "from step")?.unwrap_or(0);
    let steps = num(it.next(), "steps")?.unwrap_or(0);
    Ok((
        stage,
        Fault {
            sleep_ms,
            from_step,
            steps,
        },
    ))
}

fn parse_kill(s: &str) -> anyhow::Result<KillAt> {
    let mut it = s.split(':');
    let stage = parse_stage(it.next().unwrap_or_default())?;
    let step = num(it.next(), "step")?.context("--kill needs STAGE:STEP")?;
    let episode_pos = num(it.next(), "episode")?.unwrap_or(0);
    let idle = match it.next() {
        None => false,
        Some("idle") => true,
        Some(m) => anyhow::bail!("bad --kill mode `{m}`: the only mode is `idle`"),
    };
    Ok(KillAt {
        stage,
        episode_pos,
        step,
        idle,
    })
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut src = ConfigSources {
        file: a.config.clone(),
        ..Default::default()
    };
    a.scenes.apply(&mut src);
    if let Some(e) = &a.env {
        src.set("runtime.world_backend", e.as_str());
    }
    for s in &a.set {
        src.push_override_str(s)?;
    }
    if let Some(m) = &a.mode {
        src.set("runtime.mode", m.as_str());
    }
    if let Some(p) = &a.perception {
        src.set("perception.backend", p.as_str());
    }
    if let Some(f) = &a.furniture {
        src.set("world.furniture", f.as_str());
    }
    // The real stages' world (embedded or external) takes the image size and step limit from
    // [world]; the synthetic stages take them from their spec below.
    if !a.synthetic {
        for (key, v) in [
            ("world.width", a.width),
            ("world.height", a.height),
            ("world.max_steps", a.max_steps),
        ] {
            if let Some(v) = v {
                src.set(key, v as i64);
            }
        }
    }
    let mut cfg = AppConfig::load(&src)?;
    if a.rec.options()?.is_some() {
        // The log carries the camera.
        cfg.runtime.render_rgb = trihelper_runtime::config::RenderRgb::Always;
    }
    let mut schedule = Schedule::from_config(&cfg).map_err(anyhow::Error::msg)?;
    if let Some(m) = &a.mode {
        schedule.mode = if m == "realtime" {
            Mode::Realtime
        } else {
            Mode::Lockstep
        };
    }
    let prefix = a
        .prefix
        .clone()
        .unwrap_or_else(trihelper_runtime::ipc::domain::unique_prefix);
    let cfg_path = std::env::temp_dir().join(format!("{prefix}config.toml"));
    let stages = if a.synthetic {
        StageSet::Synthetic(SyntheticSpec {
            width: a.width.unwrap_or(160),
            height: a.height.unwrap_or(120),
            max_steps: a.max_steps.unwrap_or(40),
            ..SyntheticSpec::default()
        })
    } else {
        std::fs::write(&cfg_path, cfg.to_toml_string())
            .with_context(|| format!("write {}", cfg_path.display()))?;
        StageSet::Real {
            config: cfg_path.clone(),
        }
    };
    let opts = RunOptions {
        prefix: Some(prefix),
        exe: std::env::current_exe()?,
        stages,
        schedule,
        episodes: (0..a.episodes).collect(),
        faults: a
            .fault_sleep
            .iter()
            .map(|s| parse_fault(s))
            .collect::<anyhow::Result<_>>()?,
        kills: a
            .kill
            .iter()
            .map(|s| parse_kill(s))
            .collect::<anyhow::Result<_>>()?,
        chaos: Default::default(),
        report_path: a.report.clone(),
        record: a.rec.options()?,
        env_replay: None,
        keep_step_times: false,
    };
    let r = run_multi_process(&opts, &mut |rec| {
        println!("{}", serde_json::to_string(&rec).unwrap_or_default());
        std::ops::ControlFlow::Continue(())
    });
    let _ = std::fs::remove_file(&cfg_path);
    match r {
        Ok(report) => {
            if let Some(r) = &report.recording {
                let steps = report.steps.max(1);
                eprintln!(
                    "recorded {} steps to {}: {:.1} MiB, {:.0} KiB per step, {} messages dropped",
                    report.steps,
                    r.path.display(),
                    r.bytes as f64 / (1 << 20) as f64,
                    r.bytes as f64 / 1024.0 / steps as f64,
                    r.dropped
                );
            }
            println!("{}", serde_json::to_string(&report)?);
            Ok(())
        }
        Err(trihelper_runtime::ipc::IpcError::Interrupted) => {
            eprintln!("interrupted: stages stopped, shared memory removed");
            std::process::exit(130);
        }
        Err(e) => Err(e.into()),
    }
}
