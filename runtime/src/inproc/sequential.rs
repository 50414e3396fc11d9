//! The sequential lockstep runner: one thread, env → perception → mapping → policy → planner →
//! env each step. Misses against the per-stage budgets are counted, never acted on.

use super::Stages;
use crate::config::{AppConfig, Mode, OverrunPolicy, RuntimeConfig};
use crate::episode::{build_record, EpisodeRunner, RecordExtras, RunError};
use crate::latency::{DeadlineTracker, MissWatch};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride};
use crate::record::EpisodeRecord;
use crate::schedule::{Core, DecisionState, Outcome, Transport, WorldOutcome};
use crate::stages::{StageError, WorldBackend};
use std::time::Instant;
use th_types::clock::ms_since;
use th_types::{ActionMsg, GoalKind, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageId};

/// The message buffers of one pipeline, all on the heap.
pub(crate) struct Buffers {
    pub obs: Box<Observation>,
    pub gt: Box<GtFrame>,
    pub seg: Box<Segmentation>,
    pub map: Box<MapView>,
    pub goal: Box<LongTermGoal>,
    pub marks: Box<FalseTargetMarks>,
    pub end: Box<EpisodeEnd>,
}

impl Buffers {
    pub fn new() -> Buffers {
        Buffers {
            obs: Observation::new_boxed(),
            gt: GtFrame::new_boxed(),
            seg: Segmentation::new_boxed(),
            map: MapView::new_boxed(),
            goal: LongTermGoal::new_boxed(),
            marks: FalseTargetMarks::new_boxed(),
            end: Box::default(),
        }
    }
}

/// Resets a goal to "no goal yet" (the planner turns in place).
pub(crate) fn clear_goal(goal: &mut LongTermGoal, episode: u64) {
    goal.episode = episode;
    goal.step = 0;
    goal.set_point(GoalKind::None, 0, 0);
}

/// The config's scheduler core, in lockstep (the sequential runner waits for every stage).
fn lockstep_core(cfg: &AppConfig) -> Result<Core, StageError> {
    let mut core = Core::from_config(cfg)?;
    core.sched.mode = Mode::Lockstep;
    Ok(core)
}

/// One thread, all stages in order.
pub struct SequentialRunner {
    cfg: AppConfig,
    core: Core,
    stages: Stages,
    bufs: Buffers,
    miss_watch: MissWatch,
}

impl SequentialRunner {
    pub fn new(cfg: &AppConfig) -> Result<SequentialRunner, StageError> {
        Self::with_world(crate::stages::build_world(cfg)?, cfg)
    }

    pub fn with_world(world: Box<dyn WorldBackend>, cfg: &AppConfig) -> Result<SequentialRunner, StageError> {
        Ok(SequentialRunner {
            core: lockstep_core(cfg)?,
            stages: Stages::with_world(world, cfg)?,
            cfg: cfg.clone(),
            bufs: Buffers::new(),
            miss_watch: MissWatch::default(),
        })
    }

    pub fn stages(&self) -> &Stages {
        &self.stages
    }

    /// Runs one episode to its end. A stage error ends the episode as `failed` (logged), it
    /// does not abort the run; only an error of the world's reset is returned.
    pub fn run_episode(&mut self, index: usize) -> Result<EpisodeRecord, RunError> {
        let (s, b) = (&mut self.stages, &mut self.bufs);
        let start = s.env.reset(index, &mut b.obs, &mut b.gt)?;
        let _span = tracing::info_span!("episode", index, episode = start.episode).entered();
        s.perception.reset(&start);
        s.mapping.reset(&start);
        s.policy.reset(&start);
        s.planner.reset(&start);
        clear_goal(&mut b.goal, start.episode);
        b.marks.clear();
        let mut t = Sequential {
            s,
            b,
            rt: &self.cfg.runtime,
            episode: start.episode,
            index,
            ovr: PlannerOverride::default(),
            action: ActionMsg::default(),
            last: None,
            tracker: DeadlineTracker::watched(&self.miss_watch),
            actions: Vec::with_capacity(start.max_steps as usize + 1),
        };
        let failed = self.core.run_steps(&mut t, start.max_steps)?;
        let (tracker, actions) = (t.tracker, t.actions);
        let s = &mut self.stages;
        if failed {
            s.env.mark_failed();
        }
        s.env.episode_end(&mut self.bufs.end)?;
        let extras = RecordExtras {
            episode_id: s.env.episode_id(index),
            helpers: s.policy.counters(),
            tracker,
            actions,
            no_progress_radius_m: self.cfg.eval.no_progress_radius_m,
        };
        Ok(build_record(&self.bufs.end, extras))
    }
}

/// The sequential runner as the scheduler core's transport: each stage is a direct call on this
/// thread, always `Done` (or `Failed` on a stage error); misses are counted, never acted on.
struct Sequential<'a> {
    s: &'a mut Stages,
    b: &'a mut Buffers,
    rt: &'a RuntimeConfig,
    episode: u64,
    index: usize,
    ovr: PlannerOverride,
    action: ActionMsg,
    /// The action the world applied last step.
    last: Option<ActionMsg>,
    tracker: DeadlineTracker,
    actions: Vec<u8>,
}

impl Sequential<'_> {
    fn call(&mut self, stage: StageId, step: u32) -> Result<(), StageError> {
        let (s, b) = (&mut *self.s, &mut *self.b);
        let _s = tracing::debug_span!("stage", stage = stage.name(), step).entered();
        match stage {
            StageId::Perception => s.perception.step(&b.obs, &b.gt, &mut b.seg),
            StageId::Mapping => s.mapping.step(&b.obs, &b.seg, Some(&b.marks), &mut b.map),
            StageId::Policy => s
                .policy
                .step(
                    &b.map,
                    &b.seg,
                    &b.obs,
                    &b.gt,
                    self.last.as_ref(),
                    &mut b.goal,
                    &mut b.marks,
                    &mut self.ovr,
                )
                .map(|_| ()),
            StageId::Planner => s.planner.step(&b.map, &b.goal, &self.ovr, &mut self.action),
            StageId::Environment => Ok(()),
        }
    }

    fn failed(&self, stage: StageId, step: u32, e: &StageError) {
        let index = self.index;
        tracing::error!(index, step, stage = stage.name(), error = %e, "stage error: episode ends as failed");
    }
}

impl Transport for Sequential<'_> {
    type Error = RunError;

    fn run(
        &mut self,
        stage: StageId,
        step: u32,
        _global: bool,
        _d: Option<Instant>,
    ) -> Result<Outcome, RunError> {
        let t = Instant::now();
        let r = self.call(stage, step);
        self.tracker
            .record(stage, step, ms_since(t), self.rt.miss_budget_ms(stage));
        Ok(match r {
            Ok(()) => Outcome::Done,
            Err(e) => {
                self.failed(stage, step, &e);
                Outcome::Failed
            }
        })
    }

    fn has_output(&self, _stage: StageId) -> bool {
        true
    }

    fn wait_late(&mut self, _stage: StageId) -> Result<Outcome, RunError> {
        Ok(Outcome::Done)
    }

    fn poll_decision(&mut self, _stage: StageId) -> Result<DecisionState, RunError> {
        Ok(DecisionState::Idle)
    }

    fn submit_decision(&mut self, stage: StageId, step: u32, global: bool) -> Result<(), RunError> {
        self.run(stage, step, global, None).map(|_| ())
    }

    fn decision_missed(&mut self, _s: StageId, _asked: u32, _step: u32, _p: OverrunPolicy) {}

    fn action(&mut self, step: u32) -> Result<Option<ActionMsg>, RunError> {
        self.action.episode = self.episode;
        self.action.step = step;
        Ok(Some(self.action))
    }

    fn last_action(&self) -> Option<ActionMsg> {
        self.last
    }

    fn step_world(
        &mut self,
        step: u32,
        action: ActionMsg,
        _d: Option<Instant>,
    ) -> Result<WorldOutcome, RunError> {
        let action = ActionMsg {
            episode: self.episode,
            step,
            ..action
        };
        let t = Instant::now();
        let r = {
            let _s = tracing::debug_span!("environment", step).entered();
            self.s.env.step(&action, &mut self.b.obs, &mut self.b.gt)
        };
        let env = StageId::Environment;
        self.tracker
            .record(env, step, ms_since(t), self.rt.budget_ms(env));
        Ok(match r {
            Ok(info) => {
                self.actions.push(action.action);
                self.last = Some(action);
                WorldOutcome::Stepped {
                    done: info.done,
                    late: false,
                }
            }
            Err(e) => {
                self.failed(env, step, &e);
                WorldOutcome::Failed
            }
        })
    }

    fn wait_world(&mut self, _step: u32) -> Result<WorldOutcome, RunError> {
        Ok(WorldOutcome::Failed)
    }

    fn record_step(&mut self, ms: f64, deadline_ms: f64) {
        self.tracker.record_step(ms, deadline_ms);
    }
}

impl EpisodeRunner for SequentialRunner {
    fn num_episodes(&self) -> usize {
        self.stages.env.num_episodes()
    }

    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        crate::episode::run_each(indices, on_done, |i| self.run_episode(i))
    }
}
