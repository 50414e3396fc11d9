//! `trihelper eval`: evaluate one method on the embedded world (the main job).

use crate::eval::analysis::LookAlikes;
use crate::eval::harness::{
    make_runner, run_eval, run_eval_parallel, EvalJob, RunIdentity, Shard, Transport, DEFAULT_TRANSPORT,
};
use crate::eval::pictures::{PlainTopDown, TopDown, WorldTopDown};
use crate::eval::Summary;
use std::path::PathBuf;
use trihelper_runtime::config::{
    method_name, parse_method, AppConfig, ConfigSources, Mode, WorldBackendKind,
};

/// Default number of episodes: the most that finish in about 15 minutes on a 2-core machine
/// (see docs/eval.md for the measurement).
pub const DEFAULT_EPISODES: u64 = 100;
/// Default episode seed.
pub const DEFAULT_SEED: u64 = 7;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Scene and episode preset of the embedded world.
    #[arg(long, default_value = "hm3d-v2")]
    pub preset: String,
    /// Seed of the episode list.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Episodes to evaluate (indices 0..N of the episode list) [default: 100 for eval, 200 for
    /// ablate].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub episodes: Option<u64>,
    /// Method: random, fbe, l3mvn (no helper), collision, exploration, detection, trihelper.
    #[arg(long, default_value = "trihelper", value_parser = parse_method_arg)]
    pub method: String,
    /// Config file (any subset of the sections of config/*.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Scheduler mode.
    #[arg(long, value_parser = ["lockstep", "realtime"])]
    pub mode: Option<String>,
    /// Camera resolution WxH (at most 640x480).
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Output folder; an existing one is resumed.
    #[arg(long, default_value = "out/eval")]
    pub out: PathBuf,
    /// Run only the episodes with index % N == K-1 (job arrays); combine with `trihelper merge`.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Runtime: sequential (reference), inproc (thread per stage) or ipc (process per stage;
    /// the default, the full multi-process runtime).
    #[arg(long, value_enum)]
    pub transport: Option<Transport>,
    /// Frontier scorer: the distilled prior table (default), the live MiniLM model (a build with
    /// `--features th-policy/minilm` and the model from scripts/fetch_models.sh), or an HTTP LLM.
    #[arg(long, value_parser = ["table", "minilm", "http"])]
    pub scorer: Option<String>,
    /// Answer cache of the LLM/VLM endpoints: off, read, readwrite (default: `[policy]
    /// llm_cache`, readwrite). The cache lives in `OUT/llm_cache` unless `policy.llm_cache_dir`
    /// names a shared folder.
    #[arg(long, value_parser = ["off", "read", "readwrite"])]
    pub llm_cache: Option<String>,
    /// Perception: simulated (the sensor model over ground truth) or coco (the real detector of
    /// `[perception.coco]`; needs `bash scripts/fetch_models.sh --detector` once).
    #[arg(long, value_parser = ["simulated", "coco"])]
    pub perception: Option<String>,
    /// Furniture: auto (the Sweet Home 3D catalog with the coco detector, else procedural),
    /// procedural or sweethome3d.
    #[arg(long, value_parser = ["auto", "procedural", "sweethome3d"])]
    pub furniture: Option<String>,
    /// Extra config overrides, `section.key=value` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Episodes run at a time, each by its own pipeline (default 1). Results are the same as
    /// with one worker; on a machine with C cores, C / (cores one pipeline keeps busy) is the
    /// useful most (docs/eval.md).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub jobs: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub rec: super::record_args::RecordArgs,
    #[command(flatten)]
    pub scenes: super::scene_args::SceneArgs,
    /// Environment: embedded (the built-in world) or external (an outside process over iceoryx2,
    /// docs/contract.md; needs --perception coco).
    #[arg(long, value_parser = ["embedded", "external"])]
    pub env: Option<String>,
}

impl Args {
    /// `--episodes`, or the default of `eval`.
    pub fn episodes(&self) -> u64 {
        self.episodes.unwrap_or(DEFAULT_EPISODES)
    }
}

fn parse_method_arg(s: &str) -> Result<String, String> {
    parse_method(s).map(method_name).ok_or_else(|| {
        format!("unknown method `{s}`; use one of random, fbe, l3mvn, collision, exploration, detection, trihelper")
    })
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("bad resolution `{s}`: write WxH, e.g. 320x240, at most 640x480");
    let (w, h) = s
        .to_ascii_lowercase()
        .split_once('x')
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .ok_or_else(bad)?;
    let (w, h): (u32, u32) = (
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    );
    if w == 0 || h == 0 || w as usize > th_types::MAX_WIDTH || h as usize > th_types::MAX_HEIGHT {
        return Err(bad());
    }
    Ok((w, h))
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse::<Shard>().map_err(|e| e.to_string())
}

/// The composed config of an eval run (flags become overrides of the config layers).
pub fn load_config(a: &Args) -> anyhow::Result<AppConfig> {
    let mut src = ConfigSources {
        file: a.config.clone(),
        method: parse_method(&a.method),
        ..ConfigSources::default()
    };
    src.set("world.preset", a.preset.clone());
    src.set("world.seed", a.seed as i64);
    src.set("world.episodes", a.episodes() as i64);
    if let Some((w, h)) = a.resolution {
        src.set("world.width", w as i64);
        src.set("world.height", h as i64);
    }
    if let Some(m) = &a.mode {
        src.set("runtime.mode", m.clone());
    }
    if let Some(sc) = &a.scorer {
        src.set("policy.scorer", sc.clone());
    }
    if let Some(c) = &a.llm_cache {
        src.set("policy.llm_cache", c.clone());
    }
    if let Some(p) = &a.perception {
        src.set("perception.backend", p.clone());
    }
    if let Some(f) = &a.furniture {
        src.set("world.furniture", f.clone());
    }
    a.scenes.apply(&mut src);
    if let Some(e) = &a.env {
        src.set("runtime.world_backend", e.clone());
    }
    for s in &a.set {
        src.push_override_str(s)?;
    }
    let mut cfg = AppConfig::load(&src)?;
    // The endpoints' answer cache and call log go with the results unless set elsewhere.
    if cfg.policy.llm_cache_dir.is_empty() {
        cfg.policy.llm_cache_dir = a.out.join(crate::eval::harness::CACHE_DIR).display().to_string();
    }
    if cfg.policy.llm_call_log.is_empty() {
        cfg.policy.llm_call_log = a.out.join(crate::eval::harness::CALL_LOG).display().to_string();
    }
    Ok(cfg)
}

/// Runs one evaluation and returns its summary and tables.
pub fn evaluate(a: &Args) -> anyhow::Result<(Summary, String)> {
    let cfg = load_config(a)?;
    let transport = a.transport.unwrap_or(DEFAULT_TRANSPORT);
    let mode = match cfg.runtime.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let res = format!("{}x{}", cfg.world.width, cfg.world.height);
    let job = EvalJob {
        out: a.out.clone(),
        identity: RunIdentity {
            method: a.method.clone(),
            preset: a.preset.clone(),
            seed: a.seed,
            resolution: res,
            mode: mode.into(),
            scenes: super::scene_args::scene_refs(&cfg.world)?,
        },
        episodes: a.episodes() as usize,
        shard: a.shard.unwrap_or_default(),
        progress: !a.quiet,
        config_toml: Some(cfg.to_toml_string()),
        look_alikes: LookAlikes::from_confusions(&cfg.perception.simulated.confusion),
    };
    let mut top = top_down_for(&cfg);
    match a.rec.options()? {
        None => {
            let make = || make_runner(&cfg, transport);
            let available = cfg.world.episodes;
            Ok(run_eval_parallel(
                &make,
                available,
                a.jobs as usize,
                &cfg.eval,
                &job,
                top.as_mut(),
            )?)
        }
        Some(rec) => {
            anyhow::ensure!(
                transport == Transport::Ipc,
                "--record records the multi-process runtime: use it with --transport ipc (the default)"
            );
            anyhow::ensure!(
                a.jobs == 1,
                "--record writes one log of one pipeline: run it with --jobs 1"
            );
            let mut r = trihelper_runtime::supervisor::MultiProcessRunner::new(&cfg)?;
            r.record = Some(rec);
            Ok(run_eval(&mut r, &cfg.eval, &job, top.as_mut())?)
        }
    }
}

/// The picture source for a config: the embedded world's own top-down map, else plain paths.
pub fn top_down_for(cfg: &AppConfig) -> Box<dyn TopDown> {
    match cfg.runtime.world_backend {
        WorldBackendKind::Embedded => Box::new(WorldTopDown::new(cfg.world.clone())),
        WorldBackendKind::Box | WorldBackendKind::External => Box::new(PlainTopDown),
    }
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let (summary, tables) = evaluate(&a)?;
    println!("{tables}");
    println!(
        "{} episodes; SR {:.1}%  SPL {:.1}%  DTG {:.2} m  SoftSPL {:.1}%; results in {}",
        summary.episodes,
        summary.sr * 100.0,
        summary.spl * 100.0,
        summary.dtg,
        summary.soft_spl * 100.0,
        a.out.display()
    );
    Ok(())
}
