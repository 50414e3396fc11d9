//! The scheduler: owns the step clock, dispatches each stage in data-flow order, enforces the
//! per-stage budgets and the step deadline, applies the overrun policies, and (with
//! [`super::recover`]) restarts crashed stages.

use super::child::StageChild;
use super::options::{OverrunPolicy, RunOptions, Schedule};
use super::report::{MissEvent, MissKind, MAX_EVENTS};
use super::signals;
use crate::ipc::control::{Command, EnvStatus, READY_STEP, STATUS_ERROR, STATUS_READY, STATUS_SKIPPED};
use crate::ipc::error::{IpcError, IpcResult};
use crate::ipc::topic::{Receiver, Sender};
use crate::latency::LatencyHistogram;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};
use th_types::{ActionMsg, StageId, StageReport, StepCommand, StepKind};

/// Longest single WaitSet wait, so child exits and signals are noticed quickly.
const POLL: Duration = Duration::from_millis(20);

/// Steps after a restart in which a stage's failure gets its overrun policy instead of ending
/// the episode (see [`Sched::lost_inputs`]; `trihelper soak --kill-every` found chains of up to
/// three steps).
pub(crate) const RESTART_GRACE_STEPS: u32 = 5;

/// A command that went out and has not been answered yet.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pending {
    pub cmd: Command,
    pub t_dispatch: Instant,
    /// Index of the miss event recorded for it (to fill in the lateness when it finishes).
    pub miss_event: Option<usize>,
}

/// How a wait for a stage ended: `Missed` when its deadline passed (the command stays
/// pending), `Failed` when it reported an error or skipped the command.
pub(crate) use crate::schedule::Outcome;

/// The scheduler's state for a whole run.
pub(crate) struct Sched<'a> {
    pub opts: &'a RunOptions,
    /// The scheduler core and the run's stage graph.
    pub core: std::rc::Rc<crate::schedule::Core>,
    pub node: &'a Node<ipc::Service>,
    pub cmd_tx: &'a [Sender<Command>],
    pub report_rx: &'a Receiver<StageReport>,
    pub status_rx: &'a mut Receiver<EnvStatus>,
    pub action_rx: &'a mut Receiver<ActionMsg>,
    pub end_rx: &'a mut Receiver<crate::messages::EpisodeEnd>,
    pub stats_rx: &'a mut Receiver<crate::messages::PolicyStats>,
    pub waitset: &'a WaitSet<ipc::Service>,
    pub children: Vec<StageChild>,
    pub pending: [Option<Pending>; 5],
    pub done: [Option<StageReport>; 5],
    pub ready: [bool; 5],
    pub died: [bool; 5],
    /// The stage was restarted while its current command was in flight (its inputs of this
    /// step may be lost: a failure then applies the overrun policy instead of failing).
    pub recovered: [bool; 5],
    /// The stage was restarted between two of its commands in an episode: inputs its upstream
    /// published before the new process connected (this step's, or the observation the
    /// environment published at the end of the last one) never reach it, so a failure on its
    /// next step is the crash's (already counted), not a new error.
    pub fresh: [bool; 5],
    pub hist: Vec<LatencyHistogram>,
    pub ep_hist: Vec<LatencyHistogram>,
    pub step_hist: LatencyHistogram,
    pub events: Vec<MissEvent>,
    pub misses: u64,
    pub steps: u64,
    /// Per-episode latency/miss tracker (goes into the episode record).
    pub tracker: crate::latency::DeadlineTracker,
    /// The run's watch on misses (warns once per stage that misses most of its deadlines).
    pub miss_watch: crate::latency::MissWatch,
    /// The current episode's start (from the environment's reset) as carried by Reset commands.
    pub start: Command,
    /// Current episode: id, index, actions applied so far, last step the environment completed.
    pub episode: u64,
    pub episode_index: u32,
    pub episode_pos: usize,
    pub in_episode: bool,
    pub actions: Vec<ActionMsg>,
    pub env_step_done: u32,
    /// Step in progress.
    pub current_step: u32,
    reports: Vec<StageReport>,
    /// (episode position, step) of the last stage restart within an episode.
    pub last_restart: Option<(usize, u32)>,
    /// Which of `opts.kills` already fired (each fires once).
    kills_fired: Vec<bool>,
    /// Chaos injection state (soaks).
    pub chaos: super::chaos::ChaosState,
    /// The recorder of `--record` runs.
    pub rec: Option<crate::recording::Recorder>,
    /// Every step's latency, ms (only with `RunOptions::keep_step_times`).
    pub step_times: Vec<f32>,
    /// Realtime: the policy's in-flight command was sent without its inputs (see `lost_inputs`).
    pub policy_lost: bool,
}

impl<'a> Sched<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        opts: &'a RunOptions,
        node: &'a Node<ipc::Service>,
        cmd_tx: &'a [Sender<Command>],
        report_rx: &'a Receiver<StageReport>,
        status_rx: &'a mut Receiver<EnvStatus>,
        action_rx: &'a mut Receiver<ActionMsg>,
        end_rx: &'a mut Receiver<crate::messages::EpisodeEnd>,
        stats_rx: &'a mut Receiver<crate::messages::PolicyStats>,
        waitset: &'a WaitSet<ipc::Service>,
        children: Vec<StageChild>,
        graph: crate::schedule::Graph,
    ) -> Sched<'a> {
        Sched {
            core: std::rc::Rc::new(crate::schedule::Core {
                graph,
                sched: opts.schedule.clone(),
            }),
            opts,
            node,
            cmd_tx,
            report_rx,
            status_rx,
            action_rx,
            end_rx,
            stats_rx,
            waitset,
            children,
            pending: [None; 5],
            done: [None; 5],
            ready: [false; 5],
            died: [false; 5],
            recovered: [false; 5],
            fresh: [false; 5],
            hist: vec![LatencyHistogram::default(); 5],
            ep_hist: vec![LatencyHistogram::default(); 5],
            step_hist: LatencyHistogram::default(),
            events: Vec::new(),
            misses: 0,
            steps: 0,
            tracker: Default::default(),
            miss_watch: Default::default(),
            start: Command::default(),
            episode: 0,
            episode_index: 0,
            episode_pos: 0,
            in_episode: false,
            actions: Vec::new(),
            env_step_done: 0,
            current_step: 0,
            reports: Vec::with_capacity(64),
            last_restart: None,
            kills_fired: vec![false; opts.kills.len()],
            chaos: super::chaos::ChaosState::new(opts.chaos.seed),
            rec: None,
            step_times: Vec::new(),
            policy_lost: false,
        }
    }

    pub fn schedule(&self) -> &Schedule {
        &self.opts.schedule
    }

    /// A command for the current episode (with its start, and `action` when given).
    pub fn command(
        &self,
        kind: StepKind,
        step: u32,
        global: bool,
        action: Option<ActionMsg>,
        replay: bool,
    ) -> Command {
        Command {
            cmd: StepCommand {
                episode: self.episode,
                step,
                kind: kind as u8,
                global_step: global as u8,
                _pad: [0; 2],
                t_release_ns: th_types::clock::now_ns(),
                t_deadline_ns: 0,
            },
            episode_index: self.episode_index,
            replay: replay as u8,
            has_action: action.is_some() as u8,
            goal: self.start.goal,
            _pad: 0,
            max_steps: self.start.max_steps,
            _pad2: 0,
            scene_seed: self.start.scene_seed,
            action: action.unwrap_or_default(),
        }
    }

    /// Sends `cmd` to `stage` and remembers it as pending.
    pub fn dispatch(&mut self, stage: StageId, cmd: Command) -> IpcResult<()> {
        self.dispatch_at(stage, cmd, Instant::now())
    }

    pub fn dispatch_at(&mut self, stage: StageId, cmd: Command, t_dispatch: Instant) -> IpcResult<()> {
        let is_step = cmd.cmd.kind == StepKind::Step as u8 && cmd.replay == 0;
        let kill_at = self.opts.kills.iter().enumerate().position(|(n, k)| {
            !self.kills_fired[n]
                && k.stage == stage
                && k.episode_pos == self.episode_pos
                && k.step == cmd.cmd.step
                && is_step
        });
        if let Some(n) = kill_at {
            self.kills_fired[n] = true;
        }
        let kill = kill_at.map(|n| self.opts.kills[n]);
        if is_step {
            self.chaos
                .tick(&self.opts.chaos, stage, (cmd.cmd.episode, cmd.cmd.step));
        }
        if let Some(k) = kill.filter(|k| k.idle) {
            tracing::warn!(
                stage = stage.name(),
                step = k.step,
                "fault injection: SIGKILL (idle)"
            );
            self.children[stage as usize].kill();
            self.children[stage as usize].wait_exit(Duration::from_secs(3));
            self.died[stage as usize] = true;
            self.ready[stage as usize] = false;
            self.recover_died()?;
        }
        self.done[stage as usize] = None;
        self.cmd_tx[stage as usize].send_copy(cmd)?;
        if let Some(r) = self.rec.as_mut() {
            r.command(stage, &cmd);
        }
        self.pending[stage as usize] = Some(Pending {
            cmd,
            t_dispatch,
            miss_event: None,
        });
        let chaos_kill = is_step && self.chaos.take_kill(stage);
        if kill.is_some_and(|k| !k.idle) || chaos_kill {
            tracing::warn!(
                stage = stage.name(),
                step = cmd.cmd.step,
                "fault injection: SIGKILL"
            );
            self.children[stage as usize].kill();
        } else if is_step && self.chaos.take_stall(stage) {
            tracing::warn!(
                stage = stage.name(),
                step = cmd.cmd.step,
                ms = self.opts.chaos.stall_ms,
                "fault injection: SIGSTOP"
            );
            self.children[stage as usize].stall(Duration::from_millis(self.opts.chaos.stall_ms));
        }
        Ok(())
    }

    /// Waits once (at most `timeout`) on the WaitSet and processes what arrived: reports, dead
    /// nodes and exited children.
    pub fn pump(&mut self, timeout: Duration) -> IpcResult<()> {
        // An interrupted wait (signal) is fine: the callers re-check the stop flag.
        let _ = self
            .waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout);
        let dead = self.report_rx.drain_events()?;
        let mut reports = std::mem::take(&mut self.reports);
        reports.clear();
        self.report_rx.for_each(|r| reports.push(*r))?;
        for r in &reports {
            self.on_report(r);
        }
        self.reports = reports;
        if dead {
            // iceoryx2 saw a dead notifier: clean up now so peers are released (the iceoryx2 0.10 documentation).
            let _ = self.node.try_cleanup_dead_nodes();
        }
        self.reap_children();
        Ok(())
    }

    fn reap_children(&mut self) {
        for s in StageId::ALL {
            if let Some(status) = self.children[s as usize].reap() {
                tracing::warn!(stage = s.name(), %status, "stage process exited");
                let _ = self.node.try_cleanup_dead_nodes();
                self.died[s as usize] = true;
                self.ready[s as usize] = false;
            }
        }
    }

    fn on_report(&mut self, r: &StageReport) {
        let Some(stage) = StageId::from_u8(r.stage) else {
            tracing::warn!(stage = r.stage, "report from an unknown stage id");
            return;
        };
        let i = stage as usize;
        if let Some(rec) = self.rec.as_mut() {
            rec.report(r);
        }
        if r.status == STATUS_READY && r.step == READY_STEP {
            self.ready[i] = true;
            return;
        }
        let Some(p) = self.pending[i] else { return };
        if p.cmd.cmd.episode != r.episode || p.cmd.cmd.step != r.step {
            return;
        }
        let is_step = p.cmd.cmd.kind == StepKind::Step as u8 && p.cmd.replay == 0;
        if is_step && r.status != STATUS_SKIPPED {
            let lat = p.t_dispatch.elapsed();
            let us = lat.as_secs_f64() * 1e6;
            self.hist[i].record_us(us);
            self.ep_hist[i].record_us(us);
            let budget = self.schedule().miss_budget(stage);
            let over_ms = (lat.as_secs_f64() - budget.as_secs_f64()) * 1e3;
            match p.miss_event {
                Some(ev) => {
                    self.tracker.record_late_answer(stage, us / 1e3);
                    if let Some(e) = self.events.get_mut(ev) {
                        e.lateness_ms = over_ms.max(0.0);
                    }
                }
                None => {
                    self.tracker
                        .record(stage, r.step, us / 1e3, budget.as_secs_f64() * 1e3);
                    if lat > budget {
                        self.count_miss(stage, r.episode, r.step, MissKind::Late, over_ms, "none");
                    }
                }
            }
        }
        self.pending[i] = None;
        self.done[i] = Some(*r);
        if r.status != STATUS_ERROR && r.status != STATUS_SKIPPED {
            if let Some(rec) = self.rec.as_mut() {
                if let Err(e) = rec.outputs(stage, r.episode, r.step) {
                    tracing::warn!(stage = stage.name(), error = %e, "recording: could not read the stage's outputs");
                }
            }
        }
    }

    /// Records a miss without a latency sample (crash, error, realtime deadline) of the command
    /// for `(episode, step)` in the run and the episode; returns the event index. Its lateness is
    /// filled in if the late answer still arrives (`on_report`).
    pub fn record_miss(
        &mut self,
        stage: StageId,
        at: (u64, u32),
        kind: MissKind,
        policy: &str,
    ) -> Option<usize> {
        let budget_ms = self.schedule().miss_budget(stage).as_secs_f64() * 1e3;
        self.tracker.record_miss_only(stage, at.1, 0.0, budget_ms);
        self.count_miss(stage, at.0, at.1, kind, 0.0, policy)
    }

    /// Counts a miss in the run and keeps it as an event (tracing + report).
    fn count_miss(
        &mut self,
        stage: StageId,
        episode: u64,
        step: u32,
        kind: MissKind,
        lateness_ms: f64,
        policy: &str,
    ) -> Option<usize> {
        tracing::warn!(
            stage = stage.name(),
            episode,
            step,
            ?kind,
            lateness_ms,
            policy,
            "deadline miss"
        );
        self.misses += 1;
        self.hist[stage as usize].record_miss();
        self.ep_hist[stage as usize].record_miss();
        let ev = MissEvent {
            stage: stage.name().to_string(),
            episode,
            step,
            kind,
            lateness_ms: lateness_ms.max(0.0),
            policy: policy.to_string(),
        };
        if let Some(r) = self.rec.as_mut() {
            r.miss(&ev);
        }
        if self.events.len() >= MAX_EVENTS {
            return None;
        }
        self.events.push(ev);
        Some(self.events.len() - 1)
    }

    /// Waits until `stage` answered its pending command, its `deadline` passed, or (lockstep) it
    /// hung. Crashed stages are restarted and re-synced on the way.
    pub fn wait_stage(&mut self, stage: StageId, deadline: Option<Instant>) -> IpcResult<Outcome> {
        let i = stage as usize;
        loop {
            if let Some(r) = self.done[i].take() {
                return Ok(if r.status == STATUS_ERROR || r.status == STATUS_SKIPPED {
                    Outcome::Failed
                } else {
                    Outcome::Done
                });
            }
            if signals::stop_requested() {
                return Err(IpcError::Interrupted);
            }
            self.recover_died()?;
            let now = Instant::now();
            if let Some(d) = deadline {
                if now >= d {
                    return Ok(Outcome::Missed);
                }
            }
            if let Some(p) = self.pending[i] {
                if deadline.is_none()
                    && p.t_dispatch.elapsed() > Duration::from_millis(self.schedule().hang_timeout_ms)
                    && self.children[i].alive()
                {
                    tracing::error!(
                        stage = stage.name(),
                        step = p.cmd.cmd.step,
                        "stage hung: killing it"
                    );
                    self.record_miss(
                        stage,
                        (p.cmd.cmd.episode, p.cmd.cmd.step),
                        MissKind::Hung,
                        "restart",
                    );
                    self.children[i].kill();
                }
            } else if self.done[i].is_none() {
                return Err(IpcError::Protocol(format!(
                    "waiting for {} without a command",
                    stage.name()
                )));
            }
            let t = deadline
                .map_or(POLL, |d| d.saturating_duration_since(now))
                .min(POLL);
            self.pump(t)?;
        }
    }

    /// Waits until every stage sent READY (start-up or after a restart).
    pub fn wait_ready(&mut self, stages: &[StageId], timeout: Duration) -> IpcResult<()> {
        let t0 = Instant::now();
        while !stages.iter().all(|s| self.ready[*s as usize]) {
            if signals::stop_requested() {
                return Err(IpcError::Interrupted);
            }
            if let Some(s) = stages
                .iter()
                .find(|s| self.died[**s as usize] && !self.children[**s as usize].alive())
            {
                return Err(IpcError::Stage {
                    stage: s.name(),
                    detail: "exited during start-up; run `trihelper stage <name>` by hand to see why".into(),
                });
            }
            if t0.elapsed() > timeout {
                let missing: Vec<_> = stages
                    .iter()
                    .filter(|s| !self.ready[**s as usize])
                    .map(|s| s.name())
                    .collect();
                return Err(IpcError::Timeout {
                    what: format!(
                        "stage(s) {} to become ready (a slow start, e.g. loading real furniture on a busy \
                         machine, needs a larger runtime.ipc.reset_timeout_ms)",
                        missing.join(", ")
                    ),
                    waited_ms: t0.elapsed().as_millis() as u64,
                });
            }
            self.pump(POLL)?;
        }
        Ok(())
    }

    /// Dispatches `cmd` to `stage` and waits for it until `deadline` (`None`: lockstep, until it
    /// answers; a hung stage is killed and restarted).
    pub fn run_stage(
        &mut self,
        stage: StageId,
        cmd: Command,
        deadline: Option<Instant>,
    ) -> IpcResult<Outcome> {
        let now = Instant::now();
        self.recovered[stage as usize] = false;
        self.dispatch_at(stage, cmd, now)?;
        let out = self.wait_stage(stage, deadline)?;
        let lost = self.lost_inputs(stage);
        self.fresh[stage as usize] = false;
        if out == Outcome::Failed && lost {
            // Restarted mid-step without this step's inputs: already counted as a crash.
            return Ok(Outcome::Missed);
        }
        match out {
            Outcome::Done => {}
            Outcome::Missed => {
                let policy = policy_name(self.schedule().overrun(stage));
                let ev = self.record_miss(stage, (cmd.cmd.episode, cmd.cmd.step), MissKind::Late, policy);
                if let Some(p) = self.pending[stage as usize].as_mut() {
                    p.miss_event = ev;
                }
            }
            Outcome::Failed => {
                let policy = policy_name(self.schedule().overrun(stage));
                self.record_miss(stage, (cmd.cmd.episode, cmd.cmd.step), MissKind::Error, policy);
            }
        }
        Ok(out)
    }

    /// Whether `stage` was restarted after its upstream published the inputs of its current
    /// command (a re-sent command, or the first one after a restart between commands).
    /// Also true for every stage within [`RESTART_GRACE_STEPS`] steps of any restart in the
    /// episode: a restarted stage re-syncs with a reset, and its new publishers reach their
    /// consumers only from their next sends on, so for a few steps its downstream may find no
    /// input of this episode. Such a failure is the crash's (already counted as a miss).
    pub fn lost_inputs(&self, stage: StageId) -> bool {
        let near_restart = self.last_restart.is_some_and(|(pos, step)| {
            pos == self.episode_pos && self.current_step <= step.saturating_add(RESTART_GRACE_STEPS)
        });
        self.recovered[stage as usize] || self.fresh[stage as usize] || near_restart
    }

    /// Latest environment status and action of the current episode.
    pub fn latest_status(&mut self, step: u32) -> IpcResult<Option<EnvStatus>> {
        self.status_rx.refresh()?;
        Ok(self
            .status_rx
            .latest()
            .filter(|s| s.episode == self.episode && s.step == step)
            .copied())
    }

    /// Latest episode-end summary and helper counters of the current episode.
    pub fn latest_end(&mut self) -> IpcResult<Option<&crate::messages::EpisodeEnd>> {
        self.end_rx.refresh()?;
        let ep = self.episode;
        Ok(self.end_rx.latest().filter(|e| e.episode == ep))
    }

    pub fn latest_stats(&mut self) -> IpcResult<std::collections::BTreeMap<String, u64>> {
        self.stats_rx.refresh()?;
        let ep = self.episode;
        Ok(self
            .stats_rx
            .latest()
            .filter(|s| s.episode == ep)
            .map(|s| s.counters().map(|(k, v)| (k.to_string(), v)).collect())
            .unwrap_or_default())
    }

    pub fn latest_action(&mut self, step: u32) -> IpcResult<Option<ActionMsg>> {
        self.action_rx.refresh()?;
        Ok(self
            .action_rx
            .latest()
            .filter(|a| a.episode == self.episode && a.step == step)
            .copied())
    }

    /// Sends Shutdown to every stage and waits for the processes to exit.
    pub fn shutdown(&mut self) {
        for s in StageId::ALL {
            let cmd = self.command(StepKind::Shutdown, 0, false, None, false);
            let _ = self.cmd_tx[s as usize].send_copy(cmd);
            self.children[s as usize].terminate();
        }
        for c in &mut self.children {
            c.wait_exit(Duration::from_secs(3));
        }
    }
}

pub(crate) fn policy_name(p: OverrunPolicy) -> &'static str {
    match p {
        OverrunPolicy::ReuseLast => "reuse_last",
        OverrunPolicy::SafeAction => "safe_action",
        OverrunPolicy::FailStop => "fail_stop",
    }
}
