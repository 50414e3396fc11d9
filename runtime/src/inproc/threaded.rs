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
use crate::config::{AppConfig, Mode, OverrunPolicy};
use crate::episode::{build_record, EpisodeRunner, RecordExtras, RunError};
use crate::latency::DeadlineTracker;
use crate::messages::{FalseTargetMarks, PlannerOverride};
use crate::record::EpisodeRecord;
use crate::stages::{EpisodeStart, StageError, WorldBackend};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};
use th_types::{Action, ActionMsg, LongTermGoal, MapView, Segmentation, StageId};

type StageWorker<I, T> = Worker<I, Result<Option<T>, StageError>>;

/// One thread per stage over crossbeam channels.
pub struct ThreadedRunner {
    cfg: AppConfig,
    env: Worker<EnvIn, EnvOut>,
    perception: StageWorker<Job<Shared<EnvFrame>>, Shared<Segmentation>>,
    mapping: StageWorker<Job<MappingIn>, Shared<MapView>>,
    policy: Worker<PolicyJob, Result<PolicyResult, StageError>>,
    planner: StageWorker<Job<PlannerIn>, ActionMsg>,
    num_episodes: usize,
}

impl From<WorkerGone> for RunError {
    fn from(e: WorkerGone) -> Self {
        RunError::Runtime(e.to_string())
    }
}

fn io(e: std::io::Error) -> RunError {
    RunError::Runtime(format!("cannot start a stage thread: {e}"))
}

/// Per-episode scheduler state.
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
    last: Option<ActionMsg>,
    /// Step the policy decision in flight was asked at (realtime).
    policy_asked: Option<u32>,
    policy_missed: bool,
    failed: bool,
}

/// What a stage produced this step, or what its overrun policy says.
enum Outcome<T> {
    Got(T),
    Reuse,
    Safe,
    Fail,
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
            env: spawn_env(s.env).map_err(io)?,
            perception: spawn_perception(s.perception).map_err(io)?,
            mapping: spawn_mapping(s.mapping).map_err(io)?,
            policy: spawn_policy(s.policy).map_err(io)?,
            planner: spawn_planner(s.planner).map_err(io)?,
            num_episodes,
        })
    }

    /// Runs one episode in the configured mode.
    pub fn run_episode(&mut self, index: usize) -> Result<EpisodeRecord, RunError> {
        // Drain anything a previous realtime episode left in flight.
        self.drain()?;
        let (_, out) = self.env.call(EnvIn::Reset(index))?;
        let EnvOut::Reset(r) = out else {
            return Err(RunError::Runtime(
                "environment answered a reset with another message".into(),
            ));
        };
        let (start, frame) = r?;
        let _span = tracing::info_span!("episode", index, episode = start.episode).entered();
        self.perception.call(Job::Reset(start))?.1?;
        self.mapping.call(Job::Reset(start))?.1?;
        self.policy.call(PolicyJob::Reset(start))?.1?;
        self.planner.call(Job::Reset(start))?.1?;
        let mut goal = LongTermGoal::new_boxed();
        super::sequential::clear_goal(&mut goal, start.episode);
        let mut ep = Episode {
            start,
            tracker: DeadlineTracker::default(),
            actions: Vec::with_capacity(start.max_steps as usize + 1),
            frame,
            seg: None,
            map: None,
            goal: Arc::new(goal),
            pending_marks: None,
            ovr: PlannerOverride::default(),
            last: None,
            policy_asked: None,
            policy_missed: false,
            failed: false,
        };
        let mode = self.cfg.runtime.mode;
        let period = Duration::from_secs_f64(self.cfg.runtime.step_deadline_ms / 1000.0);
        let limit = start.max_steps.saturating_add(8);
        let mut release = Instant::now();
        loop {
            let t_step = Instant::now();
            let r = match mode {
                Mode::Lockstep => self.lockstep_step(&mut ep),
                Mode::Realtime => self.realtime_step(&mut ep),
            };
            ep.tracker.record_step(
                t_step.elapsed().as_secs_f64() * 1000.0,
                self.cfg.runtime.step_deadline_ms,
            );
            match r {
                Ok(true) => break,
                Ok(false) => {}
                Err(RunError::Stage(e)) => {
                    tracing::error!(index, error = %e, "stage error: episode ends as failed");
                    ep.failed = true;
                    break;
                }
                Err(e) => return Err(e),
            }
            if ep.failed || ep.frame.obs.step >= limit {
                ep.failed = true;
                break;
            }
            if mode == Mode::Realtime {
                release += period;
                let now = Instant::now();
                if release > now {
                    std::thread::sleep(release - now);
                } else {
                    release = now;
                }
            }
        }
        self.drain()?;
        let counters = match self.policy.call(PolicyJob::Counters)?.1? {
            PolicyResult::Counters(c) => c,
            _ => BTreeMap::new(),
        };
        let EnvOut::End(r) = self.env.call(EnvIn::End { failed: ep.failed })?.1 else {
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

    fn budget(&self, s: StageId) -> f64 {
        self.cfg.runtime.budget_ms(s)
    }

    /// One lockstep step; `Ok(true)` when the episode is done.
    fn lockstep_step(&mut self, ep: &mut Episode) -> Result<bool, RunError> {
        let step = ep.frame.obs.step;
        let (ms, seg) = self.perception.call(Job::Step(ep.frame.clone()))?;
        ep.tracker
            .record(StageId::Perception, step, ms, self.budget(StageId::Perception));
        let seg = seg?.ok_or_else(|| RunError::Runtime("perception returned no segmentation".into()))?;
        let inp = MappingIn {
            frame: ep.frame.clone(),
            seg: seg.clone(),
            marks: ep.pending_marks.take(),
        };
        let (ms, map) = self.mapping.call(Job::Step(inp))?;
        ep.tracker
            .record(StageId::Mapping, step, ms, self.budget(StageId::Mapping));
        let map = map?.ok_or_else(|| RunError::Runtime("mapping returned no map".into()))?;
        let inp = PolicyIn {
            map: map.clone(),
            seg: seg.clone(),
            frame: ep.frame.clone(),
            last: ep.last,
        };
        let (ms, dec) = self.policy.call(PolicyJob::Step(inp))?;
        ep.tracker.record(
            StageId::Policy,
            step,
            ms,
            self.cfg.runtime.miss_budget_ms(StageId::Policy),
        );
        if let PolicyResult::Decision(d) = dec? {
            apply_decision(ep, d);
        }
        let inp = PlannerIn {
            map: map.clone(),
            goal: ep.goal.clone(),
            ovr: ep.ovr,
        };
        let (ms, a) = self.planner.call(Job::Step(inp))?;
        ep.tracker
            .record(StageId::Planner, step, ms, self.budget(StageId::Planner));
        let mut action = a?.ok_or_else(|| RunError::Runtime("planner returned no action".into()))?;
        ep.seg = Some(seg);
        ep.map = Some(map);
        self.env_step(ep, &mut action, step)
    }

    /// Steps the world with `action`; `Ok(true)` when the episode is done.
    fn env_step(&mut self, ep: &mut Episode, action: &mut ActionMsg, step: u32) -> Result<bool, RunError> {
        action.episode = ep.start.episode;
        action.step = step;
        let (ms, out) = self.env.call(EnvIn::Step(*action))?;
        let miss = ep
            .tracker
            .record(StageId::Environment, step, ms, self.budget(StageId::Environment));
        let EnvOut::Step(r) = out else {
            return Err(RunError::Runtime(
                "environment answered a step with another message".into(),
            ));
        };
        let (info, frame) = r?;
        ep.actions.push(action.action);
        ep.last = Some(*action);
        ep.frame = frame;
        if miss.is_some()
            && self.cfg.runtime.mode == Mode::Realtime
            && self.cfg.runtime.overrun.environment == OverrunPolicy::FailStop
        {
            ep.failed = true;
            return Ok(true);
        }
        Ok(info.done)
    }

    /// Collects a per-frame stage's result within its budget, or applies its overrun policy.
    fn within_budget<I, T>(
        w: &mut StageWorker<I, T>,
        inp: impl FnOnce() -> I,
        stage: StageId,
        budget_ms: f64,
        policy: OverrunPolicy,
        step: u32,
        tracker: &mut DeadlineTracker,
    ) -> Result<Outcome<T>, RunError>
    where
        I: Send + 'static,
        T: Send + 'static,
    {
        if w.busy() {
            // Still on an earlier frame: collect it if it has finished meanwhile (stale).
            if w.poll()?.is_none() {
                tracker.record_miss_only(stage, step, w.pending_ms().unwrap_or(0.0) - budget_ms);
                return Ok(overrun(policy));
            }
        }
        w.submit(inp())?;
        match w.wait_timeout(Duration::from_secs_f64(budget_ms / 1000.0))? {
            Some((ms, r)) => {
                tracker.record(stage, step, ms, budget_ms);
                match r? {
                    Some(v) => Ok(Outcome::Got(v)),
                    None => Ok(overrun(policy)),
                }
            }
            None => {
                tracker.record_miss_only(stage, step, w.pending_ms().unwrap_or(budget_ms) - budget_ms);
                Ok(overrun(policy))
            }
        }
    }

    /// One realtime step; `Ok(true)` when the episode is done.
    fn realtime_step(&mut self, ep: &mut Episode) -> Result<bool, RunError> {
        let step = ep.frame.obs.step;
        let rt = self.cfg.runtime.clone();
        let frame = ep.frame.clone();
        let safe = |ep: &Episode| ActionMsg {
            action: Action::TurnLeft as u8,
            fallback: 1,
            status: ep.last.map(|a| a.status).unwrap_or_default(),
            ..ActionMsg::default()
        };
        // Perception.
        let seg = match Self::within_budget(
            &mut self.perception,
            || Job::Step(frame.clone()),
            StageId::Perception,
            rt.budget_ms(StageId::Perception),
            rt.overrun.perception,
            step,
            &mut ep.tracker,
        )? {
            Outcome::Got(s) => s,
            Outcome::Reuse if ep.seg.is_some() => ep.seg.clone().ok_or_else(unreachable_err)?,
            Outcome::Fail => return fail(ep),
            _ => {
                let mut a = safe(ep);
                return self.env_step(ep, &mut a, step);
            }
        };
        // Mapping.
        let marks = ep.pending_marks.clone();
        let map = match Self::within_budget(
            &mut self.mapping,
            || {
                Job::Step(MappingIn {
                    frame: frame.clone(),
                    seg: seg.clone(),
                    marks,
                })
            },
            StageId::Mapping,
            rt.budget_ms(StageId::Mapping),
            rt.overrun.mapping,
            step,
            &mut ep.tracker,
        )? {
            Outcome::Got(m) => {
                ep.pending_marks = None;
                m
            }
            Outcome::Reuse if ep.map.is_some() => ep.map.clone().ok_or_else(unreachable_err)?,
            Outcome::Fail => return fail(ep),
            _ => {
                let mut a = safe(ep);
                return self.env_step(ep, &mut a, step);
            }
        };
        ep.seg = Some(seg.clone());
        ep.map = Some(map.clone());
        // Global policy: asynchronous, up to `policy_deadline_steps` per decision.
        ep.ovr.active = 0;
        if self.policy.busy() {
            if let Some((ms, r)) = self.policy.poll()? {
                // A decision that finished after its step: its latency, unless already a miss.
                if let (Some(asked), false) = (ep.policy_asked, ep.policy_missed) {
                    ep.tracker
                        .record(StageId::Policy, asked, ms, rt.miss_budget_ms(StageId::Policy));
                }
                self.take_policy(ep, r?);
            }
        }
        if !self.policy.busy() {
            self.policy.submit(PolicyJob::Step(PolicyIn {
                map: map.clone(),
                seg: seg.clone(),
                frame: frame.clone(),
                last: ep.last,
            }))?;
            // Nothing waits for the decision: the planner follows the previous long-term goal
            // until it lands (the step's critical path is world, perception, mapping, planner).
            ep.policy_asked = Some(step);
            ep.policy_missed = false;
        }
        if let Some(asked) = ep.policy_asked {
            if step.saturating_sub(asked) >= rt.policy_deadline_steps && !ep.policy_missed {
                ep.policy_missed = true;
                let late = self.policy.pending_ms().unwrap_or(0.0);
                ep.tracker.record_miss_only(StageId::Policy, step, late);
                if rt.overrun.policy == OverrunPolicy::FailStop {
                    return fail(ep);
                }
                if rt.overrun.policy == OverrunPolicy::SafeAction {
                    {
                        let mut a = safe(ep);
                        return self.env_step(ep, &mut a, step);
                    };
                }
            }
        }
        // Planner.
        let goal = ep.goal.clone();
        let ovr = ep.ovr;
        let mut action = match Self::within_budget(
            &mut self.planner,
            || {
                Job::Step(PlannerIn {
                    map: map.clone(),
                    goal,
                    ovr,
                })
            },
            StageId::Planner,
            rt.budget_ms(StageId::Planner),
            rt.overrun.planner,
            step,
            &mut ep.tracker,
        )? {
            Outcome::Got(a) => a,
            Outcome::Reuse if ep.last.is_some() => ep.last.ok_or_else(unreachable_err)?,
            Outcome::Fail => return fail(ep),
            _ => safe(ep),
        };
        self.env_step(ep, &mut action, step)
    }

    fn take_policy(&mut self, ep: &mut Episode, r: PolicyResult) {
        if let PolicyResult::Decision(d) = r {
            ep.policy_asked = None;
            apply_decision(ep, d);
        }
    }
}

fn apply_decision(ep: &mut Episode, d: PolicyDecision) {
    if let Some(g) = d.goal {
        ep.goal = g;
    }
    if let Some(m) = d.marks {
        ep.pending_marks = Some(m);
    }
    ep.ovr = d.ovr;
    let _ = d.step;
}

fn overrun<T>(p: OverrunPolicy) -> Outcome<T> {
    match p {
        OverrunPolicy::ReuseLast => Outcome::Reuse,
        OverrunPolicy::SafeAction => Outcome::Safe,
        OverrunPolicy::FailStop => Outcome::Fail,
    }
}

fn fail(ep: &mut Episode) -> Result<bool, RunError> {
    ep.failed = true;
    Ok(true)
}

fn unreachable_err() -> RunError {
    RunError::Runtime("internal: a reused output was missing".into())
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
