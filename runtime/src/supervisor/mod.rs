//! The supervisor of a multi-process run: starts one OS process per stage, schedules steps
//! (lockstep or realtime, with per-stage budgets, the step deadline and the 10-step policy
//! cadence), restarts crashed stages, and writes the JSON deadline report. Nothing is left in
//! `/dev/shm` afterwards, also after SIGINT/SIGTERM.

mod chaos;
pub mod child;
pub mod episode;
pub mod hog;
pub mod options;
mod recover;
pub mod report;
pub mod runner;
pub(crate) mod scheduler;
pub mod signals;

pub use options::{Chaos, KillAt, Mode, OverrunPolicy, RunOptions, Schedule, StageSet};
pub use report::{DeadlineReport, MissEvent, MissKind, StageStats};
pub use runner::MultiProcessRunner;

use crate::ipc::control::{names, qos, shm_bytes_needed, Command, EnvStatus};
use crate::ipc::domain::{self, check_shm_space, config_for, create_node, unique_prefix};
use crate::ipc::error::{ice, IpcError, IpcResult};
use crate::ipc::topic::{Receiver, Sender};
use crate::messages::{EpisodeEnd, PolicyStats};
use crate::record::EpisodeRecord;
use child::{ChildSpec, StageChild};
use iceoryx2::prelude::*;
use scheduler::Sched;
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Duration;
use th_types::{ActionMsg, StageId, StageReport};

/// The arguments of `trihelper stage <name> ...` for one stage of this run.
pub fn stage_args(opts: &RunOptions, prefix: &str, stage: StageId) -> Vec<String> {
    let mut a = vec![
        "stage".into(),
        stage.name().into(),
        "--prefix".into(),
        prefix.into(),
    ];
    match &opts.stages {
        #[cfg(feature = "dev")]
        StageSet::Synthetic(spec) => {
            a.push("--synthetic".into());
            a.push(serde_json::to_string(spec).unwrap_or_default());
        }
        StageSet::Real { config } => {
            a.push("--config".into());
            a.push(config.display().to_string());
        }
    }
    if let (StageId::Environment, Some(log)) = (stage, &opts.env_replay) {
        a.push("--replay".into());
        a.push(log.display().to_string());
    }
    for (s, f) in &opts.faults {
        if *s == stage {
            a.extend([
                "--fault-sleep-ms".into(),
                f.sleep_ms.to_string(),
                "--fault-from".into(),
                f.from_step.to_string(),
                "--fault-steps".into(),
                f.steps.to_string(),
            ]);
        }
    }
    a
}

/// Runs `opts.episodes` with every stage in its own process. Each finished episode goes to
/// `on_episode`, which may stop the run early by returning `Break`; the deadline report is returned (and written to `opts.report_path`). On
/// SIGINT/SIGTERM the run stops, and the error is [`IpcError::Interrupted`] after the report was
/// written. The run's shared memory is removed in every case.
pub fn run_multi_process(
    opts: &RunOptions,
    on_episode: &mut dyn FnMut(EpisodeRecord) -> ControlFlow<()>,
) -> IpcResult<DeadlineReport> {
    signals::install();
    opts.schedule.validate().map_err(IpcError::Protocol)?;
    let prefix = opts.prefix.clone().unwrap_or_else(unique_prefix);
    domain::check_prefix(&prefix)?;
    let stale = domain::clean_dead_runs();
    if !stale.is_empty() {
        tracing::info!(?stale, "removed leftovers of earlier crashed runs");
    }
    check_shm_space(shm_bytes_needed())?;
    let result = run_inner(opts, &prefix, on_episode);
    let removed = domain::remove_leftovers(&prefix);
    tracing::debug!(removed, "run leftovers removed");
    let (report, err) = match result {
        Ok((r, e)) => (r, e),
        Err(e) => return Err(e),
    };
    if let Some(p) = &opts.report_path {
        let json = serde_json::to_string_pretty(&report).unwrap_or_default();
        std::fs::write(p, json).map_err(|e| IpcError::Os {
            what: format!("write deadline report {}", p.display()),
            source: e,
        })?;
    }
    match err {
        Some(e) => Err(e),
        None => Ok(report),
    }
}

type Inner = (DeadlineReport, Option<IpcError>);

fn run_inner(
    opts: &RunOptions,
    prefix: &str,
    on_episode: &mut dyn FnMut(EpisodeRecord) -> ControlFlow<()>,
) -> IpcResult<Inner> {
    let config = config_for(prefix)?;
    domain::janitor(&config)?;
    let node = create_node(&config, "scheduler")?;
    // The recorder's taps exist before any stage starts (so no first message is missed) and
    // before the scheduler's own ports (so every stream has its extra subscriber slot).
    let recorder = match &opts.record {
        Some(r) => Some(crate::recording::Recorder::create(
            &node,
            r,
            &run_info(opts, r),
            opts.schedule.mode == options::Mode::Lockstep,
        )?),
        None => None,
    };
    let cmd_tx = StageId::ALL
        .iter()
        .map(|s| Sender::<Command>::create(&node, &names::cmd(*s), qos::CMD))
        .collect::<IpcResult<Vec<_>>>()?;
    let report_rx = Receiver::<StageReport>::create(&node, names::REPORT, qos::REPORT)?;
    let mut status_rx = Receiver::<EnvStatus>::create(&node, names::ENV_STATUS, qos::ENV_STATUS)?;
    let mut action_rx = Receiver::<ActionMsg>::create(&node, names::ACTION, qos::ACTION)?;
    let mut end_rx = Receiver::<EpisodeEnd>::create(&node, names::END, qos::END)?;
    let mut stats_rx = Receiver::<PolicyStats>::create(&node, names::STATS, qos::STATS)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ice("create waitset"))?;
    let report_rx_listener = report_rx.listener();
    let _guard = waitset
        .attach_notification(&*report_rx_listener)
        .map_err(ice("attach report listener"))?;
    // The run's stage graph (the config's; the built-in one for synthetic stages).
    let graph = match &opts.stages {
        StageSet::Real { config } => {
            let cfg = crate::ipc::real::load_config(config)?;
            crate::schedule::Graph::load(&cfg.runtime.graph)
        }
        #[cfg(feature = "dev")]
        StageSet::Synthetic(_) => crate::schedule::Graph::builtin().cloned(),
    }
    .map_err(|e| IpcError::Protocol(e.to_string()))?;
    let mut children = Vec::new();
    for s in StageId::ALL {
        let spec = ChildSpec {
            exe: opts.exe.clone(),
            args: stage_args(opts, prefix, s),
        };
        children.push(StageChild::spawn(s, spec)?);
    }
    let mut sched = Sched::new(
        opts,
        &node,
        &cmd_tx,
        &report_rx,
        &mut status_rx,
        &mut action_rx,
        &mut end_rx,
        &mut stats_rx,
        &waitset,
        children,
        graph,
    );
    sched.rec = recorder;
    let timeout = Duration::from_millis(opts.schedule.reset_timeout_ms);
    let mut err = sched.wait_ready(&StageId::ALL, timeout).err();
    // Memory at the end of the first episode: the stages' buffers are all allocated by then, so
    // growth from there on is what a long run adds.
    let mut rss_start = None;
    let mut episodes = 0;
    if err.is_none() {
        for (pos, &index) in opts.episodes.iter().enumerate() {
            match sched.run_episode(pos, index) {
                Ok(rec) => {
                    episodes += 1;
                    if rss_start.is_none() {
                        rss_start = Some(stage_rss(&sched));
                    }
                    if on_episode(rec).is_break() {
                        break;
                    }
                    if let Some(e) = sched.rec.as_ref().and_then(|r| r.failure()) {
                        err = Some(IpcError::Protocol(format!(
                            "{e}; the finished episodes are saved; free disk space or record fewer streams"
                        )));
                        break;
                    }
                }
                Err(e) => {
                    err = Some(e);
                    break;
                }
            }
        }
    }
    let rss_end = stage_rss(&sched);
    let rss_start = rss_start.unwrap_or(rss_end);
    sched.shutdown();
    let mut report = build_report(&sched, episodes, matches!(err, Some(IpcError::Interrupted)));
    if let Some(rec) = sched.rec.take() {
        match rec.finish() {
            Ok(s) => report.recording = Some(s),
            Err(e) => {
                err.get_or_insert(IpcError::Protocol(format!("recording: {e}")));
            }
        }
    }
    for (k, st) in StageId::ALL.iter().enumerate() {
        report
            .stage_rss_kib
            .insert(st.name().to_string(), [rss_start[k], rss_end[k]]);
    }
    Ok((report, err))
}

/// The first message of a recording.
fn run_info(opts: &RunOptions, r: &crate::recording::RecordOptions) -> crate::recording::RunInfo {
    let config = match &opts.stages {
        StageSet::Real { config } => std::fs::read_to_string(config).unwrap_or_default(),
        #[cfg(feature = "dev")]
        StageSet::Synthetic(_) => String::new(),
    };
    crate::recording::RunInfo {
        format: crate::recording::layout::FORMAT_VERSION,
        build: format!("trihelper {}", env!("CARGO_PKG_VERSION")),
        mode: format!("{:?}", opts.schedule.mode).to_lowercase(),
        step_period_ms: opts.schedule.step_period_ms,
        config,
        episodes: opts.episodes.clone(),
        streams: r.topics.iter().map(|t| t.key().to_string()).collect(),
        compression: r.compression,
        map_image_every: r.map_image_every,
        subsample: r.subsample.max(1),
    }
}

/// Resident memory of each stage process now, KiB (0 for a stage not running).
fn stage_rss(s: &Sched<'_>) -> [u64; 5] {
    StageId::ALL.map(|st| s.children[st as usize].rss_kib().unwrap_or(0))
}

fn build_report(s: &Sched<'_>, episodes: usize, interrupted: bool) -> DeadlineReport {
    let sch = s.schedule();
    let mut stages = BTreeMap::new();
    let mut restarts = BTreeMap::new();
    for st in StageId::ALL {
        stages.insert(
            st.name().to_string(),
            StageStats::from_hist(&s.hist[st as usize], sch.budgets_ms[st as usize]),
        );
        restarts.insert(st.name().to_string(), s.children[st as usize].restarts);
    }
    DeadlineReport {
        mode: format!("{:?}", sch.mode).to_lowercase(),
        transport: "iceoryx2".into(),
        episodes,
        steps: s.steps,
        stages,
        step: StageStats::from_hist(&s.step_hist, sch.step_deadline_ms),
        misses: s.misses,
        restarts,
        events: s.events.clone(),
        interrupted,
        kills_injected: s.chaos.kills_injected,
        stalls_injected: s.chaos.stalls_injected,
        stage_rss_kib: BTreeMap::new(),
        recording: None,
        step_times_ms: s.step_times.clone(),
    }
}
