//! The loop of one stage process: wait for a command, read the latest inputs, run the stage's
//! [`StageLogic`], write its outputs in place into loaned samples, report.

use super::control::STATUS_SKIPPED;
use super::control::{names, qos, Command, EnvStatus, READY_STEP, STATUS_ERROR, STATUS_OK, STATUS_READY};
use super::domain::{config_for, create_node};
use super::error::{ice, IpcError, IpcResult};
use super::stage_io::{StageLogic, StepInputs, StepOutputs, Stream};
use super::topic::{Pod, Qos, Receiver, Sender};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use crate::schedule::Graph;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use th_types::clock::now_ns;
use th_types::{
    ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageId, StageReport, StepKind,
};

/// A test-only fault: sleep `sleep_ms` before computing steps `from_step .. from_step + steps`
/// (`steps == 0`: every step from `from_step` on).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    pub sleep_ms: u64,
    pub from_step: u32,
    pub steps: u32,
}

impl Fault {
    fn applies(&self, step: u32) -> bool {
        step >= self.from_step && (self.steps == 0 || step < self.from_step.saturating_add(self.steps))
    }
}

/// How long a stage waits for its consumers to attach before giving up.
pub const READY_TIMEOUT: Duration = Duration::from_secs(20);
/// WaitSet timeout between checks of the stop flag and of the parent.
const POLL: Duration = Duration::from_millis(100);

fn stream_qos(s: Stream) -> (&'static str, Qos) {
    match s {
        Stream::Obs => (names::OBS, qos::OBS),
        Stream::Gt => (names::GT, qos::GT),
        Stream::Status => (names::ENV_STATUS, qos::ENV_STATUS),
        Stream::End => (names::END, qos::END),
        Stream::Seg => (names::SEG, qos::SEG),
        Stream::Map => (names::MAP, qos::MAP),
        Stream::Goal => (names::GOAL, qos::GOAL),
        Stream::Marks => (names::MARKS, qos::MARKS),
        Stream::Override => (names::OVERRIDE, qos::OVERRIDE),
        Stream::Stats => (names::STATS, qos::STATS),
        Stream::Action => (names::ACTION, qos::ACTION),
    }
}

fn rx<T: Pod>(
    node: &Node<ipc::Service>,
    g: &Graph,
    stage: StageId,
    s: Stream,
) -> IpcResult<Option<Receiver<T>>> {
    if !g.reads(stage, s) {
        return Ok(None);
    }
    let (name, q) = stream_qos(s);
    Receiver::create(node, name, q).map(Some)
}

fn tx<T: Pod>(
    node: &Node<ipc::Service>,
    g: &Graph,
    stage: StageId,
    s: Stream,
) -> IpcResult<Option<Sender<T>>> {
    if !g.writes(stage, s) {
        return Ok(None);
    }
    let (name, q) = stream_qos(s);
    Sender::create(node, name, q).map(Some)
}

/// All ports of one stage process.
struct Ports {
    /// Consumers of each stream in the graph (indexed like `Stream::ALL`).
    consumers: [usize; 11],
    obs_rx: Option<Receiver<Observation>>,
    gt_rx: Option<Receiver<GtFrame>>,
    seg_rx: Option<Receiver<Segmentation>>,
    map_rx: Option<Receiver<MapView>>,
    goal_rx: Option<Receiver<LongTermGoal>>,
    marks_rx: Option<Receiver<FalseTargetMarks>>,
    ovr_rx: Option<Receiver<PlannerOverride>>,
    obs_tx: Option<Sender<Observation>>,
    gt_tx: Option<Sender<GtFrame>>,
    status_tx: Option<Sender<EnvStatus>>,
    end_tx: Option<Sender<EpisodeEnd>>,
    seg_tx: Option<Sender<Segmentation>>,
    map_tx: Option<Sender<MapView>>,
    goal_tx: Option<Sender<LongTermGoal>>,
    marks_tx: Option<Sender<FalseTargetMarks>>,
    ovr_tx: Option<Sender<PlannerOverride>>,
    stats_tx: Option<Sender<PolicyStats>>,
    action_tx: Option<Sender<ActionMsg>>,
}

macro_rules! refresh {
    ($($r:expr),*) => {{ $( if let Some(r) = $r.as_mut() { r.refresh()?; } )* }};
}
macro_rules! clear {
    ($($r:expr),*) => {{ $( if let Some(r) = $r.as_mut() { r.clear(); } )* }};
}
/// Applies `refresh!` or `clear!` to every input receiver (one list, so they never diverge).
macro_rules! each_input {
    ($p:ident, $m:ident) => {
        $m!(
            $p.obs_rx,
            $p.gt_rx,
            $p.seg_rx,
            $p.map_rx,
            $p.goal_rx,
            $p.marks_rx,
            $p.ovr_rx
        )
    };
}

impl Ports {
    fn create(node: &Node<ipc::Service>, g: &Graph, stage: StageId) -> IpcResult<Ports> {
        Ok(Ports {
            consumers: Stream::ALL.map(|s| g.consumers(s).count() + s.read_by_scheduler() as usize),
            obs_rx: rx(node, g, stage, Stream::Obs)?,
            gt_rx: rx(node, g, stage, Stream::Gt)?,
            seg_rx: rx(node, g, stage, Stream::Seg)?,
            map_rx: rx(node, g, stage, Stream::Map)?,
            goal_rx: rx(node, g, stage, Stream::Goal)?,
            marks_rx: rx(node, g, stage, Stream::Marks)?,
            ovr_rx: rx(node, g, stage, Stream::Override)?,
            obs_tx: tx(node, g, stage, Stream::Obs)?,
            gt_tx: tx(node, g, stage, Stream::Gt)?,
            status_tx: tx(node, g, stage, Stream::Status)?,
            end_tx: tx(node, g, stage, Stream::End)?,
            seg_tx: tx(node, g, stage, Stream::Seg)?,
            map_tx: tx(node, g, stage, Stream::Map)?,
            goal_tx: tx(node, g, stage, Stream::Goal)?,
            marks_tx: tx(node, g, stage, Stream::Marks)?,
            ovr_tx: tx(node, g, stage, Stream::Override)?,
            stats_tx: tx(node, g, stage, Stream::Stats)?,
            action_tx: tx(node, g, stage, Stream::Action)?,
        })
    }

    /// Whether every output has all its consumers (subscribers and listeners) attached.
    fn consumers_ready(&self) -> bool {
        let n = |s: Stream| self.consumers[s as usize];
        fn ok<T: Pod>(s: &Option<Sender<T>>, n: usize) -> bool {
            s.as_ref().is_none_or(|s| s.has_consumers(n))
        }
        ok(&self.obs_tx, n(Stream::Obs))
            && ok(&self.gt_tx, n(Stream::Gt))
            && ok(&self.status_tx, n(Stream::Status))
            && ok(&self.end_tx, n(Stream::End))
            && ok(&self.seg_tx, n(Stream::Seg))
            && ok(&self.map_tx, n(Stream::Map))
            && ok(&self.goal_tx, n(Stream::Goal))
            && ok(&self.marks_tx, n(Stream::Marks))
            && ok(&self.ovr_tx, n(Stream::Override))
            && ok(&self.stats_tx, n(Stream::Stats))
            && ok(&self.action_tx, n(Stream::Action))
    }

    fn refresh_inputs(&mut self) -> IpcResult<()> {
        each_input!(self, refresh);
        Ok(())
    }

    fn clear_inputs(&mut self) {
        // Held samples of the previous episode are dropped; queued ones (the new episode's first
        // observation) stay. Adapters also check episode ids (goal, marks, override).
        each_input!(self, clear);
    }
}

/// Scratch outputs for the environment's replay steps (written, never published).
struct Scratch {
    obs: Box<Observation>,
    gt: Box<GtFrame>,
    status: Box<EnvStatus>,
    end: Box<EpisodeEnd>,
}

/// Runs a stage process until a Shutdown command, `stop`, or the death of its parent.
pub fn run_stage_process(
    prefix: &str,
    graph: &Graph,
    mut logic: Box<dyn StageLogic>,
    fault: Option<Fault>,
    stop: &AtomicBool,
) -> IpcResult<()> {
    let stage = logic.stage();
    let parent = std::os::unix::process::parent_id();
    let parent_gone = || std::os::unix::process::parent_id() != parent;
    let config = config_for(prefix)?;
    let node = create_node(&config, stage.name())?;
    let cmd_rx: Receiver<Command> = Receiver::create(&node, &names::cmd(stage), qos::CMD)?;
    let report_tx: Sender<StageReport> = Sender::create(&node, names::REPORT, qos::REPORT)?;
    let mut ports = Ports::create(&node, graph, stage)?;
    let t0 = Instant::now();
    while !(ports.consumers_ready() && report_tx.has_consumers(1)) {
        if stop.load(Ordering::Relaxed) || parent_gone() {
            return Ok(());
        }
        if t0.elapsed() > READY_TIMEOUT {
            return Err(IpcError::Timeout {
                what: format!("the consumers of stage {}", stage.name()),
                waited_ms: t0.elapsed().as_millis() as u64,
            });
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    report_tx.update_connections()?;
    let pid = std::process::id();
    let report = |cmd: &Command, status: u8, code: u32, t_start: u64| {
        report_tx.send_copy(StageReport {
            episode: cmd.cmd.episode,
            step: cmd.cmd.step,
            stage: stage as u8,
            status,
            _pad: [0; 2],
            pid,
            code,
            t_start_ns: t_start,
            t_done_ns: now_ns(),
        })
    };
    let ready = Command {
        cmd: th_types::StepCommand {
            step: READY_STEP,
            ..Default::default()
        },
        ..Default::default()
    };
    report(&ready, STATUS_READY, 0, now_ns())?;
    tracing::debug!(stage = stage.name(), "stage ready");

    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ice("create waitset"))?;
    let cmd_rx_listener = cmd_rx.listener();
    let _guard = waitset
        .attach_notification(&*cmd_rx_listener)
        .map_err(ice("attach command listener"))?;
    let mut scratch: Option<Scratch> = None;
    let mut cmds: Vec<Command> = Vec::with_capacity(8);
    loop {
        if stop.load(Ordering::Relaxed) || parent_gone() {
            return Ok(());
        }
        // An interrupted wait (a signal) is not an error: the loop re-checks the stop flag.
        let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, POLL);
        cmd_rx.drain_events()?;
        cmds.clear();
        cmd_rx.for_each(|c| cmds.push(*c))?;
        for i in 0..cmds.len() {
            let cmd = cmds[i];
            let t_start = now_ns();
            match cmd.cmd.kind {
                k if k == StepKind::Shutdown as u8 => return Ok(()),
                k if k == StepKind::Reset as u8 => {
                    ports.clear_inputs();
                    let _span =
                        tracing::debug_span!("reset", stage = stage.name(), episode = cmd.cmd.episode)
                            .entered();
                    let r = run_reset(&mut *logic, &ports, &cmd, &mut scratch)?;
                    finish(&report, &cmd, stage, r, t_start)?;
                }
                k if k != StepKind::Step as u8 => {
                    // Not a command kind: refused, never run as a step.
                    let e = format!("command kind {k} is none of step (0), reset (1), shutdown (2)");
                    finish(&report, &cmd, stage, Err(e), t_start)?;
                }
                _ => {
                    let superseded = cmds[i + 1..].iter().any(|c| c.cmd.kind == StepKind::Step as u8);
                    if superseded && cmd.replay == 0 {
                        report(&cmd, STATUS_SKIPPED, 0, t_start)?;
                        continue;
                    }
                    if let Some(f) = fault.filter(|f| f.applies(cmd.cmd.step) && cmd.replay == 0) {
                        std::thread::sleep(Duration::from_millis(f.sleep_ms));
                    }
                    let _span =
                        tracing::debug_span!("step", stage = stage.name(), step = cmd.cmd.step).entered();
                    ports.refresh_inputs()?;
                    let r = run_step(&mut *logic, &ports, &cmd, &mut scratch)?;
                    finish(&report, &cmd, stage, r, t_start)?;
                }
            }
        }
    }
}

fn finish(
    report: &dyn Fn(&Command, u8, u32, u64) -> IpcResult<()>,
    cmd: &Command,
    stage: StageId,
    r: Result<(), String>,
    t_start: u64,
) -> IpcResult<()> {
    match r {
        Ok(()) => report(cmd, STATUS_OK, 0, t_start),
        Err(e) => {
            tracing::error!(stage = stage.name(), step = cmd.cmd.step, error = %e, "stage step failed");
            report(cmd, STATUS_ERROR, 1, t_start)
        }
    }
}

/// Loans every output slot of the stage, or borrows the scratch buffers on a replay step.
macro_rules! with_outputs {
    ($ports:expr, $cmd:expr, $scratch:expr, |$out:ident| $body:expr) => {{
        if $cmd.replay != 0 {
            let s = $scratch.get_or_insert_with(|| Scratch {
                obs: Observation::new_boxed(),
                gt: GtFrame::new_boxed(),
                status: Box::default(),
                end: Box::default(),
            });
            let mut $out = StepOutputs {
                obs: Some(&mut *s.obs),
                gt: Some(&mut *s.gt),
                status: Some(&mut *s.status),
                end: Some(&mut *s.end),
                ..Default::default()
            };
            Ok($body)
        } else {
            macro_rules! loan {
                ($t:ident) => {
                    $ports.$t.as_ref().map(|t| t.loan()).transpose()?
                };
            }
            let (mut l_obs, mut l_gt, mut l_status, mut l_end) =
                (loan!(obs_tx), loan!(gt_tx), loan!(status_tx), loan!(end_tx));
            let (mut l_seg, mut l_map, mut l_goal) = (loan!(seg_tx), loan!(map_tx), loan!(goal_tx));
            let (mut l_marks, mut l_ovr, mut l_stats, mut l_action) =
                (loan!(marks_tx), loan!(ovr_tx), loan!(stats_tx), loan!(action_tx));
            let r = {
                let mut $out = StepOutputs {
                    obs: l_obs.as_mut().map(|l| l.payload_mut()),
                    gt: l_gt.as_mut().map(|l| l.payload_mut()),
                    status: l_status.as_mut().map(|l| l.payload_mut()),
                    end: l_end.as_mut().map(|l| l.payload_mut()),
                    seg: l_seg.as_mut().map(|l| l.payload_mut()),
                    map: l_map.as_mut().map(|l| l.payload_mut()),
                    goal: l_goal.as_mut().map(|l| l.payload_mut()),
                    marks: l_marks.as_mut().map(|l| l.payload_mut()),
                    ovr: l_ovr.as_mut().map(|l| l.payload_mut()),
                    stats: l_stats.as_mut().map(|l| l.payload_mut()),
                    action: l_action.as_mut().map(|l| l.payload_mut()),
                };
                $body
            };
            if r.is_ok() {
                // Data first, the status last: a consumer that sees the status sees the data.
                l_obs.map(|l| l.send()).transpose()?;
                l_gt.map(|l| l.send()).transpose()?;
                l_end.map(|l| l.send()).transpose()?;
                l_status.map(|l| l.send()).transpose()?;
                l_seg.map(|l| l.send()).transpose()?;
                l_map.map(|l| l.send()).transpose()?;
                l_goal.map(|l| l.send()).transpose()?;
                l_marks.map(|l| l.send()).transpose()?;
                l_ovr.map(|l| l.send()).transpose()?;
                l_stats.map(|l| l.send()).transpose()?;
                l_action.map(|l| l.send()).transpose()?;
            }
            Ok::<_, IpcError>(r)
        }
    }};
}

fn run_reset(
    logic: &mut dyn StageLogic,
    ports: &Ports,
    cmd: &Command,
    scratch: &mut Option<Scratch>,
) -> IpcResult<Result<(), String>> {
    if logic.stage() != StageId::Environment {
        return Ok(logic.reset(cmd, &mut StepOutputs::default()));
    }
    with_outputs!(ports, cmd, scratch, |out| logic.reset(cmd, &mut out))
}

fn run_step(
    logic: &mut dyn StageLogic,
    ports: &Ports,
    cmd: &Command,
    scratch: &mut Option<Scratch>,
) -> IpcResult<Result<(), String>> {
    fn l<T: Pod>(r: &Option<Receiver<T>>) -> Option<&T> {
        r.as_ref().and_then(|r| r.latest())
    }
    let inp = StepInputs {
        obs: l(&ports.obs_rx),
        gt: l(&ports.gt_rx),
        seg: l(&ports.seg_rx),
        map: l(&ports.map_rx),
        goal: l(&ports.goal_rx),
        marks: l(&ports.marks_rx),
        ovr: l(&ports.ovr_rx),
    };
    with_outputs!(ports, cmd, scratch, |out| logic.step(cmd, &inp, &mut out))
}
