//! The crossbeam runtime: one thread per stage, a scheduler on the caller's thread.
//!
//! * Lockstep: each step the scheduler hands each stage its inputs in data-flow order and waits
//!   for it; latencies are checked against the per-stage budgets and misses are counted, never
//!   acted on. Actions and metrics equal the [`super::SequentialRunner`]'s.
//! * Realtime: steps are released at a fixed period (`step_deadline_ms`). Perception, mapping
//!   and planner results must arrive within their budgets; a late or still-busy stage gets its
//!   overrun policy (reuse its last output, the safe action `TurnLeft` with `fallback = 1`, or
//!   fail-stop). The global policy runs asynchronously and nothing waits for it: a decision may take up to
//!   `policy_deadline_steps` steps, and meanwhile the planner keeps following the previous
//!   long-term goal; only a decision older than that is a miss. The world is always waited for
//!   (it is the clock's other side); past its budget it is a miss, and fail-stop ends the episode.

use super::stage_threads::{
    spawn_env, spawn_mapping, spawn_perception, spawn_planner, spawn_policy, EnvFrame, EnvIn, EnvOut, Job,
    MappingIn, PlannerIn, PolicyDecision, PolicyIn, PolicyJob, PolicyResult, Shared,
};
use super::worker::{Worker, WorkerGone};
use super::Stages;
use crate::config::{AppConfig, OverrunPolicy, RuntimeConfig};
use crate::episode::{build_record, EpisodeRunner, RecordExtras, RunError};
use crate::latency::{DeadlineTracker, MissWatch};
use crate::messages::{FalseTargetMarks, PlannerOverride};
use crate::record::EpisodeRecord;
use crate::schedule::{Core, DecisionState, Outcome, Transport, WorldOutcome};
use crate::stages::{EpisodeStart, StageError, WorldBackend};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;
use th_types::{ActionMsg, LongTermGoal, MapView, Segmentation, StageId};

type StageWorker<I, T> = Worker<I, Result<Option<T>, StageError>>;

/// The five stage threads.
struct Workers {
    env: Worker<EnvIn, EnvOut>,
    perception: StageWorker<Job<Shared<EnvFrame>>, Shared<Segmentation>>,
    mapping: StageWorker<Job<MappingIn>, Shared<MapView>>,
    policy: Worker<PolicyJob, Result<PolicyResult, StageError>>,
    planner: StageWorker<Job<PlannerIn>, ActionMsg>,
}

/// One thread per stage over crossbeam channels.
pub struct ThreadedRunner {
    cfg: AppConfig,
    core: Core,
    w: Workers,
    num_episodes: usize,
    miss_watch: MissWatch,
}

impl From<WorkerGone> for RunError {
    fn from(e: WorkerGone) -> Self {
        RunError::Runtime(e.to_string())
    }
}

fn io(e: std::io::Error) -> RunError {
    RunError::Runtime(format!("cannot start a stage thread: {e}"))
}

/// Per-episode state: the latest message of each stream, as the stage threads share them.
struct Episode {
    start: EpisodeStart,
    tracker: DeadlineTracker,
    actions: Vec<u8>,
    frame: Shared<EnvFrame>,
    seg: Option<Shared<Segmentation>>,
    map: Option<Shared<MapView>>,
    goal: Shared<LongTermGoal>,
    pending_marks: Option<Shared<FalseTargetMarks>>,
    ovr: PlannerOverride,
    /// The planner's action of this step.
    planned: Option<ActionMsg>,
    last: Option<ActionMsg>,
    /// Step the policy decision in flight was asked at (realtime).
    policy_asked: Option<u32>,
    policy_missed: bool,
}

impl ThreadedRunner {
    pub fn new(cfg: &AppConfig) -> Result<ThreadedRunner, RunError> {
        Self::from_stages(Stages::new(cfg)?, cfg)
    }

    pub fn with_world(world: Box<dyn WorldBackend>, cfg: &AppConfig) -> Result<ThreadedRunner, RunError> {
        Self::from_stages(Stages::with_world(world, cfg)?, cfg)
    }

    fn from_stages(s: Stages, cfg: &AppConfig) -> Result<ThreadedRunner, RunError> {
        let num_episodes = s.env.num_episodes();
        Ok(ThreadedRunner {
            cfg: cfg.clone(),
            core: Core::from_config(cfg).map_err(StageError::from)?,
            w: Workers {
                env: spawn_env(s.env).map_err(io)?,
                perception: spawn_perception(s.perception).map_err(io)?,
                mapping: spawn_mapping(s.mapping).map_err(io)?,
                policy: spawn_policy(s.policy).map_err(io)?,
                planner: spawn_planner(s.planner).map_err(io)?,
            },
            num_episodes,
            miss_watch: MissWatch::default(),
        })
    }

    /// Runs one episode in the configured mode.
    pub fn run_episode(&mut self, index: usize) -> Result<EpisodeRecord, RunError> {
        let w = &mut self.w;
        // Drain anything a previous realtime episode left in flight.
        w.drain()?;
        let (_, out) = w.env.call(EnvIn::Reset(index))?;
        let EnvOut::Reset(r) = out else {
            return Err(RunError::Runtime(
                "environment answered a reset with another message".into(),
            ));
        };
        let (start, frame) = r?;
        let _span = tracing::info_span!("episode", index, episode = start.episode).entered();
        w.perception.call(Job::Reset(start))?.1?;
        w.mapping.call(Job::Reset(start))?.1?;
        w.policy.call(PolicyJob::Reset(start))?.1?;
        w.planner.call(Job::Reset(start))?.1?;
        let mut goal = LongTermGoal::new_boxed();
        super::sequential::clear_goal(&mut goal, start.episode);
        let mut t = Threaded {
            w,
            rt: &self.cfg.runtime,
            ep: Episode {
                start,
                tracker: DeadlineTracker::watched(&self.miss_watch),
                actions: Vec::with_capacity(start.max_steps as usize + 1),
                frame,
                seg: None,
                map: None,
                goal: Arc::new(goal),
                pending_marks: None,
                ovr: PlannerOverride::default(),
                planned: None,
                last: None,
                policy_asked: None,
                policy_missed: false,
            },
        };
        let failed = self.core.run_steps(&mut t, start.max_steps)?;
        let ep = t.ep;
        let w = &mut self.w;
        w.drain()?;
        let counters = match w.policy.call(PolicyJob::Counters)?.1? {
            PolicyResult::Counters(c) => c,
            _ => BTreeMap::new(),
        };
        let EnvOut::End(r) = w.env.call(EnvIn::End { failed })?.1 else {
            return Err(RunError::Runtime(
                "environment answered an end with another message".into(),
            ));
        };
        let (end, episode_id) = r?;
        let extras = RecordExtras {
            episode_id,
            helpers: counters,
            tracker: ep.tracker,
            actions: ep.actions,
            no_progress_radius_m: self.cfg.eval.no_progress_radius_m,
        };
        Ok(build_record(&end, extras))
    }
}

impl Workers {
    /// Waits for every job in flight (end of an episode).
    fn drain(&mut self) -> Result<(), RunError> {
        if self.perception.busy() {
            let _ = self.perception.wait()?;
        }
        if self.mapping.busy() {
            let _ = self.mapping.wait()?;
        }
        if self.policy.busy() {
            let _ = self.policy.wait()?;
        }
        if self.planner.busy() {
            let _ = self.planner.wait()?;
        }
        Ok(())
    }
}

/// The threaded runner as the scheduler core's transport.
struct Threaded<'a> {
    w: &'a mut Workers,
    rt: &'a RuntimeConfig,
    ep: Episode,
}

/// The step a per-frame stage runs for: its budget, the deadline (`None` in lockstep) and the
/// tracker its latency or miss goes to.
struct Slot<'t> {
    stage: StageId,
    step: u32,
    budget_ms: f64,
    deadline: Option<Instant>,
    tracker: &'t mut DeadlineTracker,
}

/// Runs a per-frame stage: lockstep waits for it; realtime collects its result within the
/// deadline (a stage still busy on an earlier frame gets no new one: a miss).
fn run_frame<I, T>(w: &mut StageWorker<I, T>, job: I, slot: Slot<'_>) -> Result<Option<T>, RunError>
where
    I: Send + 'static,
    T: Send + 'static,
{
    let Slot {
        stage,
        step,
        budget_ms,
        deadline,
        tracker,
    } = slot;
    let Some(deadline) = deadline else {
        let (ms, r) = w.call(job)?;
        tracker.record(stage, step, ms, budget_ms);
        return Ok(r?);
    };
    if w.busy() {
        // Still on an earlier frame: collect it if it has finished meanwhile (stale).
        if w.poll()?.is_none() {
            tracker.record_miss_only(stage, step, w.pending_ms().unwrap_or(0.0) - budget_ms, budget_ms);
            return Ok(None);
        }
    }
    w.submit(job)?;
    match w.wait_timeout(deadline.saturating_duration_since(Instant::now()))? {
        Some((ms, r)) => {
            tracker.record(stage, step, ms, budget_ms);
            Ok(r?)
        }
        None => {
            tracker.record_miss_only(
                stage,
                step,
                w.pending_ms().unwrap_or(budget_ms) - budget_ms,
                budget_ms,
            );
            Ok(None)
        }
    }
}

impl Threaded<'_> {
    /// The decision stage's inputs: this step's map and segmentation (the frame stages ran).
    fn inputs(&self) -> Result<PolicyIn, RunError> {
        let ep = &self.ep;
        let missing = |what: &str| RunError::Runtime(format!("policy ran before any {what}"));
        Ok(PolicyIn {
            map: ep.map.clone().ok_or_else(|| missing("map"))?,
            seg: ep.seg.clone().ok_or_else(|| missing("segmentation"))?,
            frame: ep.frame.clone(),
            last: ep.last,
        })
    }

    fn apply(&mut self, d: PolicyDecision) {
        if let Some(g) = d.goal {
            self.ep.goal = g;
        }
        if let Some(m) = d.marks {
            self.ep.pending_marks = Some(m);
        }
        self.ep.ovr = d.ovr;
    }

    fn try_run(&mut self, stage: StageId, step: u32, deadline: Option<Instant>) -> Result<Outcome, RunError> {
        let budget_ms = self.rt.budget_ms(stage);
        let ep = &mut self.ep;
        let slot = Slot {
            stage,
            step,
            budget_ms,
            deadline,
            tracker: &mut ep.tracker,
        };
        let got = match stage {
            StageId::Perception => {
                let f = ep.frame.clone();
                run_frame(&mut self.w.perception, Job::Step(f), slot)?.map(|s| ep.seg = Some(s))
            }
            StageId::Mapping => {
                let inp = MappingIn {
                    frame: ep.frame.clone(),
                    seg: ep
                        .seg
                        .clone()
                        .ok_or_else(|| RunError::Runtime("mapping ran before any segmentation".into()))?,
                    marks: ep.pending_marks.clone(),
                };
                run_frame(&mut self.w.mapping, Job::Step(inp), slot)?.map(|m| {
                    ep.pending_marks = None;
                    ep.map = Some(m);
                })
            }
            StageId::Planner => {
                let inp = PlannerIn {
                    map: ep
                        .map
                        .clone()
                        .ok_or_else(|| RunError::Runtime("planner ran before any map".into()))?,
                    goal: ep.goal.clone(),
                    ovr: ep.ovr,
                };
                run_frame(&mut self.w.planner, Job::Step(inp), slot)?.map(|a| ep.planned = Some(a))
            }
            StageId::Policy => {
                // Lockstep (realtime goes through submit_decision): wait for the decision.
                let (ms, r) = self.w.policy.call(PolicyJob::Step(self.inputs()?))?;
                let miss_budget = self.rt.miss_budget_ms(stage);
                self.ep.tracker.record(stage, step, ms, miss_budget);
                if let PolicyResult::Decision(d) = r? {
                    self.apply(d);
                }
                Some(())
            }
            StageId::Environment => Some(()),
        };
        Ok(if got.is_some() {
            Outcome::Done
        } else {
            Outcome::Missed
        })
    }
}

/// A stage error ends the episode as failed; anything else is the runtime's.
fn stage_failed<T>(r: Result<T, RunError>, stage: StageId, step: u32) -> Result<Result<T, ()>, RunError> {
    match r {
        Ok(v) => Ok(Ok(v)),
        Err(RunError::Stage(e)) => {
            tracing::error!(step, stage = stage.name(), error = %e, "stage error: episode ends as failed");
            Ok(Err(()))
        }
        Err(e) => Err(e),
    }
}

impl Transport for Threaded<'_> {
    type Error = RunError;

    fn run(
        &mut self,
        stage: StageId,
        step: u32,
        _global: bool,
        deadline: Option<Instant>,
    ) -> Result<Outcome, RunError> {
        let r = self.try_run(stage, step, deadline);
        Ok(stage_failed(r, stage, step)?.unwrap_or(Outcome::Failed))
    }

    fn has_output(&self, stage: StageId) -> bool {
        match stage {
            StageId::Perception => self.ep.seg.is_some(),
            StageId::Mapping => self.ep.map.is_some(),
            _ => true,
        }
    }

    fn wait_late(&mut self, stage: StageId) -> Result<Outcome, RunError> {
        let ep = &mut self.ep;
        let r: Result<Option<()>, RunError> = match stage {
            StageId::Perception if self.w.perception.busy() => self
                .w
                .perception
                .wait()?
                .1
                .map(|s| s.map(|s| ep.seg = Some(s)))
                .map_err(RunError::from),
            StageId::Mapping if self.w.mapping.busy() => self
                .w
                .mapping
                .wait()?
                .1
                .map(|m| {
                    m.map(|m| {
                        ep.pending_marks = None;
                        ep.map = Some(m);
                    })
                })
                .map_err(RunError::from),
            _ => Ok(None),
        };
        Ok(match stage_failed(r, stage, self.ep.frame.obs.step)? {
            Ok(Some(())) => Outcome::Done,
            _ => Outcome::Failed,
        })
    }

    fn poll_decision(&mut self, stage: StageId) -> Result<DecisionState, RunError> {
        // The override of a decision holds for its own step only.
        self.ep.ovr.active = 0;
        if !self.w.policy.busy() {
            return Ok(DecisionState::Idle);
        }
        let Some((ms, r)) = self.w.policy.poll()? else {
            return Ok(DecisionState::Busy);
        };
        // A decision that finished after its step: its latency, unless already a miss.
        if let (Some(asked), false) = (self.ep.policy_asked, self.ep.policy_missed) {
            let b = self.rt.miss_budget_ms(stage);
            self.ep.tracker.record(stage, asked, ms, b);
        }
        self.ep.policy_asked = None;
        match stage_failed(r.map_err(RunError::from), stage, self.ep.frame.obs.step)? {
            Ok(PolicyResult::Decision(d)) => self.apply(d),
            Ok(_) => {}
            Err(()) => return Ok(DecisionState::Failed),
        }
        Ok(DecisionState::Landed)
    }

    fn submit_decision(&mut self, _stage: StageId, step: u32, _global: bool) -> Result<(), RunError> {
        self.w.policy.submit(PolicyJob::Step(self.inputs()?))?;
        self.ep.policy_asked = Some(step);
        self.ep.policy_missed = false;
        Ok(())
    }

    fn decision_missed(&mut self, stage: StageId, _asked: u32, step: u32, _p: OverrunPolicy) {
        self.ep.policy_missed = true;
        let late = self.w.policy.pending_ms().unwrap_or(0.0);
        let budget = self.rt.miss_budget_ms(stage);
        self.ep.tracker.record_miss_only(stage, step, late, budget);
    }

    fn action(&mut self, step: u32) -> Result<Option<ActionMsg>, RunError> {
        Ok(self.ep.planned.take().map(|a| ActionMsg {
            episode: self.ep.start.episode,
            step,
            ..a
        }))
    }

    fn last_action(&self) -> Option<ActionMsg> {
        self.ep.last
    }

    fn step_world(
        &mut self,
        step: u32,
        action: ActionMsg,
        _d: Option<Instant>,
    ) -> Result<WorldOutcome, RunError> {
        let action = ActionMsg {
            episode: self.ep.start.episode,
            step,
            ..action
        };
        let env = StageId::Environment;
        let (ms, out) = self.w.env.call(EnvIn::Step(action))?;
        let miss = self.ep.tracker.record(env, step, ms, self.rt.budget_ms(env));
        let EnvOut::Step(r) = out else {
            return Err(RunError::Runtime(
                "environment answered a step with another message".into(),
            ));
        };
        let Ok((info, frame)) = stage_failed(r.map_err(RunError::from), env, step)? else {
            return Ok(WorldOutcome::Failed);
        };
        self.ep.actions.push(action.action);
        self.ep.last = Some(action);
        self.ep.frame = frame;
        Ok(WorldOutcome::Stepped {
            done: info.done,
            late: miss.is_some(),
        })
    }

    fn wait_world(&mut self, _step: u32) -> Result<WorldOutcome, RunError> {
        // The world is always waited for here: a step is never pending.
        Ok(WorldOutcome::Failed)
    }

    fn record_step(&mut self, ms: f64, deadline_ms: f64) {
        self.ep.tracker.record_step(ms, deadline_ms);
    }

    fn idle_until(&mut self, t: Instant) -> Result<(), RunError> {
        std::thread::sleep(t.saturating_duration_since(Instant::now()));
        Ok(())
    }
}

impl EpisodeRunner for ThreadedRunner {
    fn num_episodes(&self) -> usize {
        self.num_episodes
    }

    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        crate::episode::run_each(indices, on_done, |i| self.run_episode(i))
    }
}
