//! The sequential lockstep runner: one thread, env → perception → mapping → policy → planner →
//! env each step. Misses against the per-stage budgets are counted, never acted on.

use super::{ms_since, Stages};
use crate::config::AppConfig;
use crate::episode::{build_record, EpisodeRunner, RecordExtras, RunError};
use crate::latency::DeadlineTracker;
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride};
use crate::record::EpisodeRecord;
use crate::stages::{StageError, WorldBackend};
use std::time::Instant;
use th_types::{ActionMsg, GoalKind, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageId};

/// Steps past `max_steps` after which a world that never reports `done` is cut off.
const STEP_SLACK: u32 = 8;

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

/// One thread, all stages in order.
pub struct SequentialRunner {
    cfg: AppConfig,
    stages: Stages,
    bufs: Buffers,
}

impl SequentialRunner {
    pub fn new(cfg: &AppConfig) -> Result<SequentialRunner, StageError> {
        Ok(SequentialRunner {
            stages: Stages::new(cfg)?,
            cfg: cfg.clone(),
            bufs: Buffers::new(),
        })
    }

    pub fn with_world(world: Box<dyn WorldBackend>, cfg: &AppConfig) -> Result<SequentialRunner, StageError> {
        Ok(SequentialRunner {
            stages: Stages::with_world(world, cfg)?,
            cfg: cfg.clone(),
            bufs: Buffers::new(),
        })
    }

    pub fn stages(&self) -> &Stages {
        &self.stages
    }

    /// Runs one episode to its end. A stage error ends the episode as `failed` (logged), it
    /// does not abort the run; only an error of the world's reset is returned.
    pub fn run_episode(&mut self, index: usize) -> Result<EpisodeRecord, RunError> {
        let (s, b, rt) = (&mut self.stages, &mut self.bufs, &self.cfg.runtime);
        let start = s.env.reset(index, &mut b.obs, &mut b.gt)?;
        let _span = tracing::info_span!("episode", index, episode = start.episode).entered();
        s.perception.reset(&start);
        s.mapping.reset(&start);
        s.policy.reset(&start);
        s.planner.reset(&start);
        clear_goal(&mut b.goal, start.episode);
        b.marks.clear();
        let mut ovr = PlannerOverride::default();
        let mut action = ActionMsg::default();
        let mut last: Option<ActionMsg> = None;
        let mut tracker = DeadlineTracker::default();
        let mut actions = Vec::with_capacity(start.max_steps as usize + 1);
        let limit = start.max_steps.saturating_add(STEP_SLACK);
        loop {
            let step = b.obs.step;
            let t_step = Instant::now();
            let r: Result<bool, StageError> = (|| {
                let t = Instant::now();
                {
                    let _s = tracing::debug_span!("perception", step).entered();
                    s.perception.step(&b.obs, &b.gt, &mut b.seg)?;
                }
                tracker.record(
                    StageId::Perception,
                    step,
                    ms_since(t),
                    rt.budget_ms(StageId::Perception),
                );
                let t = Instant::now();
                {
                    let _s = tracing::debug_span!("mapping", step).entered();
                    s.mapping.step(&b.obs, &b.seg, Some(&b.marks), &mut b.map)?;
                }
                tracker.record(
                    StageId::Mapping,
                    step,
                    ms_since(t),
                    rt.budget_ms(StageId::Mapping),
                );
                let t = Instant::now();
                {
                    let _s = tracing::debug_span!("policy", step).entered();
                    s.policy.step(
                        &b.map,
                        &b.seg,
                        &b.obs,
                        &b.gt,
                        last.as_ref(),
                        &mut b.goal,
                        &mut b.marks,
                        &mut ovr,
                    )?;
                }
                tracker.record(
                    StageId::Policy,
                    step,
                    ms_since(t),
                    rt.miss_budget_ms(StageId::Policy),
                );
                let t = Instant::now();
                {
                    let _s = tracing::debug_span!("planner", step).entered();
                    s.planner.step(&b.map, &b.goal, &ovr, &mut action)?;
                }
                action.episode = start.episode;
                action.step = step;
                tracker.record(
                    StageId::Planner,
                    step,
                    ms_since(t),
                    rt.budget_ms(StageId::Planner),
                );
                let t = Instant::now();
                let info = {
                    let _s = tracing::debug_span!("environment", step).entered();
                    s.env.step(&action, &mut b.obs, &mut b.gt)?
                };
                tracker.record(
                    StageId::Environment,
                    step,
                    ms_since(t),
                    rt.budget_ms(StageId::Environment),
                );
                Ok(info.done)
            })();
            tracker.record_step(ms_since(t_step), rt.step_deadline_ms);
            match r {
                Ok(done) => {
                    actions.push(action.action);
                    last = Some(action);
                    if done {
                        break;
                    }
                }
                Err(e) => {
                    tracing::error!(index, step, error = %e, "stage error: episode ends as failed");
                    s.env.mark_failed();
                    break;
                }
            }
            if b.obs.step >= limit {
                tracing::error!(index, "world never reported done; episode ends as failed");
                s.env.mark_failed();
                break;
            }
        }
        s.env.episode_end(&mut b.end)?;
        let extras = RecordExtras {
            episode_id: s.env.episode_id(index),
            helpers: s.policy.counters(),
            tracker,
            actions,
            no_progress_radius_m: self.cfg.eval.no_progress_radius_m,
        };
        Ok(build_record(&b.end, extras))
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
