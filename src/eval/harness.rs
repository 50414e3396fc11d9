//! The evaluation loop: which episodes to run (shards, resume), the runner, the crash-safe
//! results file, the progress bar, and the final outputs (summary, tables, pictures).

use super::analysis::LookAlikes;
use super::breakdown_chart::write_breakdown_chart;
use super::chart::write_sr_bar_chart;
use super::line::{read_lines, storage_hint, write_atomic, EpisodeLine, ResultsError, ResultsFile};
use super::pictures::{draw_samples, TopDown};
use super::summary::{render_tables, Summary};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use trihelper_runtime::config::{AppConfig, EvalConfig};
use trihelper_runtime::episode::{EpisodeRunner, RunError};
use trihelper_runtime::inproc::{SequentialRunner, ThreadedRunner};

/// Why an evaluation could not run or finish.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Results(#[from] ResultsError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("cannot {what} {}: {source}{}", path.display(), storage_hint(source, path))]
    Io {
        what: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{out} holds results of a different run ({theirs}; this run: {ours}); use another --out or \
         delete that folder"
    )]
    OtherRun {
        out: PathBuf,
        theirs: String,
        ours: String,
    },
    #[error("bad --shard `{0}`: write K/N with 1 <= K <= N, e.g. --shard 2/4")]
    Shard(String),
    #[error("{0}")]
    Usage(String),
}

/// Which runtime runs the episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Transport {
    /// One thread, stages in order (the determinism reference).
    Sequential,
    /// One thread per stage over crossbeam channels.
    Inproc,
    /// One OS process per stage over iceoryx2 (the multi-process runtime).
    Ipc,
}

/// The transport `trihelper eval` uses when `--transport` is not given.
pub const DEFAULT_TRANSPORT: Transport = Transport::Ipc;

/// `--shard K/N`: this job runs the episodes with `index % N == K - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { k: 1, n: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = EvalError;
    fn from_str(s: &str) -> Result<Shard, EvalError> {
        let bad = || EvalError::Shard(s.to_string());
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: usize = k.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

impl Shard {
    /// The episode indices of this shard among `0..episodes`.
    pub fn indices(&self, episodes: usize) -> Vec<usize> {
        (0..episodes).filter(|i| i % self.n == self.k - 1).collect()
    }
}

/// What identifies a run: results of two runs with different identities never mix.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunIdentity {
    pub method: String,
    pub preset: String,
    pub seed: u64,
    pub resolution: String,
    pub mode: String,
    /// The scene, mapping and dataset files of a run on real buildings, with their hashes (empty
    /// for procedural houses): a changed file is another run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scenes: Vec<SceneRef>,
}

impl std::fmt::Display for RunIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "method {}, preset {}, seed {}, resolution {}, mode {}",
            self.method, self.preset, self.seed, self.resolution, self.mode
        )?;
        for s in &self.scenes {
            write!(
                f,
                ", {} {} (sha256 {})",
                s.role,
                s.path,
                s.sha256.get(..12).unwrap_or(&s.sha256)
            )?;
        }
        Ok(())
    }
}

/// One evaluation job.
#[derive(Debug, Clone)]
pub struct EvalJob {
    pub out: PathBuf,
    pub identity: RunIdentity,
    pub episodes: usize,
    pub shard: Shard,
    pub progress: bool,
    /// The composed config, written to `OUT/config.toml` once the identity check passed.
    pub config_toml: Option<String>,
    /// The detector's look-alike pairs, for the failure analysis.
    pub look_alikes: LookAlikes,
}

pub use super::summary::SceneRef;

pub const EPISODES_FILE: &str = "episodes.jsonl";
pub const SUMMARY_FILE: &str = "summary.json";
pub const RUN_FILE: &str = "run.json";
pub const CHART_FILE: &str = "sr_per_category.png";
pub const PICTURES_DIR: &str = "trajectories";
/// The failure breakdown figure (one bar per method; `ablate` draws all methods in one).
pub const BREAKDOWN_FILE: &str = "failure_breakdown.png";
/// The LLM/VLM answer cache folder inside OUT (unless `policy.llm_cache_dir` is set).
pub const CACHE_DIR: &str = "llm_cache";
/// The endpoints' call log inside OUT (unless `policy.llm_call_log` is set).
pub const CALL_LOG: &str = "endpoint_calls.jsonl";

fn io<'a>(what: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> EvalError + 'a {
    move |source| EvalError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

/// Builds the runner for a transport.
pub fn make_runner(cfg: &AppConfig, transport: Transport) -> Result<Box<dyn EpisodeRunner>, EvalError> {
    match transport {
        Transport::Sequential => Ok(Box::new(SequentialRunner::new(cfg).map_err(RunError::from)?)),
        Transport::Inproc => Ok(Box::new(ThreadedRunner::new(cfg)?)),
        Transport::Ipc => Ok(Box::new(trihelper_runtime::supervisor::MultiProcessRunner::new(
            cfg,
        )?)),
    }
}

/// Checks (or writes) `run.json` so that a resumed run has the same identity.
fn check_identity(out: &Path, id: &RunIdentity) -> Result<(), EvalError> {
    let p = out.join(RUN_FILE);
    match std::fs::read_to_string(&p) {
        Ok(text) => {
            let theirs: RunIdentity = serde_json::from_str(&text).map_err(|e| EvalError::Io {
                what: "parse",
                path: p.clone(),
                source: std::io::Error::other(e),
            })?;
            if &theirs != id {
                return Err(EvalError::OtherRun {
                    out: out.to_path_buf(),
                    theirs: theirs.to_string(),
                    ours: id.to_string(),
                });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(id).unwrap_or_default();
            write_atomic(&p, text.as_bytes()).map_err(io("write", &p))
        }
        Err(e) => Err(io("read", &p)(e)),
    }
}

/// Runs (or resumes) one evaluation on one runner: skips finished episodes, appends each new
/// one, then writes the summary, chart and pictures. Returns the summary and the printed tables.
pub fn run_eval(
    runner: &mut dyn EpisodeRunner,
    eval_cfg: &EvalConfig,
    job: &EvalJob,
    top: &mut dyn TopDown,
) -> Result<(Summary, String), EvalError> {
    let available = runner.num_episodes();
    run_eval_with(available, eval_cfg, job, top, |todo, sink, _bars| {
        Ok(runner.run(todo, sink)?)
    })
}

/// [`run_eval`] with `jobs` workers, each with its own runner from `make` (built in the
/// worker's thread): the episodes still to do are dealt round-robin, each worker runs its list
/// in order, and the finished episodes are appended in the order they finish. Every episode is
/// deterministic on its own, so the results equal one worker's (`tests.rs`).
pub fn run_eval_parallel(
    make: &(dyn Fn() -> Result<Box<dyn EpisodeRunner>, EvalError> + Sync),
    available: usize,
    jobs: usize,
    eval_cfg: &EvalConfig,
    job: &EvalJob,
    top: &mut dyn TopDown,
) -> Result<(Summary, String), EvalError> {
    run_eval_with(available, eval_cfg, job, top, |todo, sink, bars| {
        if todo.is_empty() {
            // Everything is done (a resumed or merged run): no pipeline to build.
            return Ok(());
        }
        if jobs <= 1 {
            let mut runner = make()?;
            return Ok(runner.run(todo, sink)?);
        }
        Ok(super::workers::run_workers(make, jobs, todo, sink, bars)?)
    })
}

/// The progress display: the overall bar and, with several workers, one line per worker.
pub struct Bars {
    pub multi: MultiProgress,
    pub total: ProgressBar,
    pub on: bool,
}

impl Bars {
    /// A line under the overall bar for one worker (hidden when the display is off).
    pub fn worker_line(&self) -> ProgressBar {
        if !self.on {
            return ProgressBar::hidden();
        }
        let b = self.multi.add(ProgressBar::new_spinner());
        b.set_style(
            ProgressStyle::with_template("  {msg}").unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b
    }
}

/// Where a finished episode goes.
pub type Sink<'s> = dyn FnMut(trihelper_runtime::record::EpisodeRecord) -> Result<(), RunError> + 's;

fn run_eval_with(
    available: usize,
    eval_cfg: &EvalConfig,
    job: &EvalJob,
    top: &mut dyn TopDown,
    mut exec: impl FnMut(&[usize], &mut Sink<'_>, &Bars) -> Result<(), EvalError>,
) -> Result<(Summary, String), EvalError> {
    std::fs::create_dir_all(&job.out).map_err(io("create", &job.out))?;
    check_identity(&job.out, &job.identity)?;
    if let Some(text) = &job.config_toml {
        let p = job.out.join("config.toml");
        write_atomic(&p, text.as_bytes()).map_err(io("write", &p))?;
    }
    let path = job.out.join(EPISODES_FILE);
    let (mut lines, good) = read_lines(&path)?;
    let wanted = job.shard.indices(job.episodes);
    let wanted_set: BTreeSet<usize> = wanted.iter().copied().collect();
    let done: BTreeSet<usize> = lines.iter().map(|l| l.index).collect();
    let todo: Vec<usize> = wanted.iter().copied().filter(|i| !done.contains(i)).collect();
    if todo.iter().any(|&i| i >= available) {
        return Err(EvalError::Usage(format!(
            "the world has {available} episodes, fewer than --episodes {}",
            job.episodes
        )));
    }
    let mut file = ResultsFile::open(&path, good)?;
    let bars = progress_bars(job.progress, wanted.len() as u64);
    let bar = bars.total.clone();
    let mut counted: Vec<bool> = lines
        .iter()
        .filter(|l| wanted_set.contains(&l.index))
        .map(|l| l.success)
        .collect();
    bar.set_position(counted.len() as u64);
    bar.set_message(sr_message(&counted));
    if !todo.is_empty() && !done.is_empty() {
        bar.println(format!(
            "resuming: {} of {} episodes already done",
            counted.len(),
            wanted.len()
        ));
    }
    bar.reset_eta();
    let mut write_err: Option<ResultsError> = None;
    let run = {
        let mut sink = |rec: trihelper_runtime::record::EpisodeRecord| -> Result<(), RunError> {
            let line = EpisodeLine::from_record(&rec, eval_cfg, &job.look_alikes);
            if let Err(e) = file.append(&line) {
                let msg = e.to_string();
                write_err = Some(e);
                return Err(RunError::Sink(msg));
            }
            counted.push(line.success);
            bar.inc(1);
            bar.set_message(sr_message(&counted));
            lines.push(line);
            Ok(())
        };
        exec(&todo, &mut sink, &bars)
    };
    bars.total.finish_and_clear();
    let _ = bars.multi.clear();
    if let Some(e) = write_err {
        // The results file could not take an episode: that error, with what to do, not the
        // runner's wrapper of it.
        return Err(e.into());
    }
    run?;
    let mine: Vec<EpisodeLine> = lines
        .into_iter()
        .filter(|l| wanted_set.contains(&l.index))
        .collect();
    finalize(&job.out, &job.identity.method, &mine, eval_cfg, top)
}

fn sr_message(successes: &[bool]) -> String {
    if successes.is_empty() {
        return "SR -".into();
    }
    let s = successes.iter().filter(|&&b| b).count();
    format!(
        "SR {:.1}% ({s}/{})",
        100.0 * s as f64 / successes.len() as f64,
        successes.len()
    )
}

fn progress_bars(on: bool, len: u64) -> Bars {
    let multi = MultiProgress::with_draw_target(if on {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let bar = multi.add(ProgressBar::new(len));
    let style =
        ProgressStyle::with_template("{bar:30} {pos}/{len} episodes  {msg}  elapsed {elapsed}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    Bars {
        multi,
        total: bar,
        on,
    }
}

/// Writes `summary.json`, the chart and the pictures for `lines`; returns the summary and the
/// tables text.
pub fn finalize(
    out: &Path,
    method: &str,
    lines: &[EpisodeLine],
    cfg: &EvalConfig,
    top: &mut dyn TopDown,
) -> Result<(Summary, String), EvalError> {
    let mut summary = Summary::from_lines(method, lines, cfg);
    if let Some(id) = std::fs::read_to_string(out.join(RUN_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<RunIdentity>(&t).ok())
    {
        summary.scenes = id.scenes;
    }
    summary.add_endpoint_calls(&th_policy::CallLog::read(&out.join(CALL_LOG)));
    let p = out.join(SUMMARY_FILE);
    let text = serde_json::to_string_pretty(&summary).map_err(|e| EvalError::Io {
        what: "encode",
        path: p.clone(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&p, text.as_bytes()).map_err(io("write", &p))?;
    let chart = out.join(CHART_FILE);
    write_sr_bar_chart(&summary, &chart).map_err(|e| EvalError::Io {
        what: "write",
        path: chart.clone(),
        source: std::io::Error::other(e),
    })?;
    let fig = out.join(BREAKDOWN_FILE);
    write_breakdown_chart(&[&summary], &fig).map_err(|e| EvalError::Io {
        what: "write",
        path: fig.clone(),
        source: std::io::Error::other(e),
    })?;
    let dir = out.join(PICTURES_DIR);
    draw_samples(lines, cfg, &dir, top).map_err(io("write pictures into", &dir))?;
    let tables = render_tables(&[&summary]);
    Ok((summary, tables))
}

/// Combines shard folders into one: lines deduplicated by index (first wins), then finalized.
pub fn merge_dirs(
    dirs: &[PathBuf],
    out: &Path,
    cfg: &EvalConfig,
    top: &mut dyn TopDown,
) -> Result<(Summary, String), EvalError> {
    let mut all: Vec<EpisodeLine> = Vec::new();
    let mut seen = BTreeSet::new();
    let mut identity: Option<RunIdentity> = None;
    for d in dirs {
        let idp = d.join(RUN_FILE);
        let text = std::fs::read_to_string(&idp).map_err(io("read", &idp))?;
        let id: RunIdentity = serde_json::from_str(&text).map_err(|e| EvalError::Io {
            what: "parse",
            path: idp.clone(),
            source: std::io::Error::other(e),
        })?;
        if let Some(first) = &identity {
            if first != &id {
                return Err(EvalError::OtherRun {
                    out: d.clone(),
                    theirs: id.to_string(),
                    ours: first.to_string(),
                });
            }
        }
        identity = Some(id);
        let (lines, _) = read_lines(&d.join(EPISODES_FILE))?;
        for l in lines {
            if seen.insert(l.index) {
                all.push(l);
            }
        }
    }
    let id = identity.ok_or_else(|| EvalError::Usage("merge needs at least one folder".into()))?;
    std::fs::create_dir_all(out).map_err(io("create", out))?;
    all.sort_by_key(|l| l.index);
    let p = out.join(EPISODES_FILE);
    let mut text = String::new();
    for l in &all {
        text.push_str(&serde_json::to_string(l).unwrap_or_default());
        text.push('\n');
    }
    write_atomic(&p, text.as_bytes()).map_err(io("write", &p))?;
    let idp = out.join(RUN_FILE);
    let id_text = serde_json::to_string_pretty(&id).unwrap_or_default();
    write_atomic(&idp, id_text.as_bytes()).map_err(io("write", &idp))?;
    finalize(out, &id.method, &all, cfg, top)
}
