//! The five stage threads of the crossbeam runtime: job and result types, and the thread bodies
//! (each a thin loop around the same stage adapter the sequential runner calls).
//!
//! Large messages travel as `Arc<Box<T>>` from small per-stage pools: a stage writes into a
//! buffer that no other thread holds any more, so steady state allocates nothing.

use super::worker::Worker;
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride};
use crate::stages::{
    EnvStage, EpisodeStart, MappingStage, PerceptionStage, PlannerStage, PolicyStage, StageError,
};
use std::collections::BTreeMap;
use std::sync::Arc;
use th_types::{ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StepInfo};

/// A message shared read-only between stage threads.
pub(crate) type Shared<T> = Arc<Box<T>>;

/// One environment frame: the observation and its ground truth.
pub(crate) struct EnvFrame {
    pub obs: Box<Observation>,
    pub gt: Box<GtFrame>,
}

impl EnvFrame {
    fn new_boxed() -> Box<EnvFrame> {
        Box::new(EnvFrame {
            obs: Observation::new_boxed(),
            gt: GtFrame::new_boxed(),
        })
    }
}

/// Recycles message buffers once every reader has dropped them.
pub(crate) struct Pool<T> {
    in_flight: Vec<Shared<T>>,
    free: Vec<Box<T>>,
}

impl<T> Pool<T> {
    pub fn new() -> Pool<T> {
        Pool {
            in_flight: Vec::new(),
            free: Vec::new(),
        }
    }

    /// A buffer to write into (a recycled one, or `make()`).
    pub fn take(&mut self, make: impl FnOnce() -> Box<T>) -> Box<T> {
        for a in std::mem::take(&mut self.in_flight) {
            if Arc::strong_count(&a) == 1 {
                match Arc::try_unwrap(a) {
                    Ok(b) => self.free.push(b),
                    Err(a) => self.in_flight.push(a),
                }
            } else {
                self.in_flight.push(a);
            }
        }
        self.free.pop().unwrap_or_else(make)
    }

    /// Publishes a written buffer.
    pub fn share(&mut self, b: Box<T>) -> Shared<T> {
        let a = Arc::new(b);
        self.in_flight.push(a.clone());
        a
    }
}

pub(crate) enum EnvIn {
    Reset(usize),
    Step(ActionMsg),
    /// Finish the episode: `failed` marks it failed first.
    End {
        failed: bool,
    },
}

pub(crate) enum EnvOut {
    Reset(Result<(EpisodeStart, Shared<EnvFrame>), StageError>),
    Step(Result<(StepInfo, Shared<EnvFrame>), StageError>),
    End(Result<(Box<EpisodeEnd>, String), StageError>),
}

pub(crate) fn spawn_env(env: EnvStage) -> std::io::Result<Worker<EnvIn, EnvOut>> {
    let state = (env, Pool::<EnvFrame>::new());
    Worker::spawn("environment", state, |(env, pool), job| match job {
        EnvIn::Reset(i) => {
            let mut f = pool.take(EnvFrame::new_boxed);
            let r = env.reset(i, &mut f.obs, &mut f.gt);
            EnvOut::Reset(r.map(|s| (s, pool.share(f))))
        }
        EnvIn::Step(a) => {
            let mut f = pool.take(EnvFrame::new_boxed);
            let r = env.step(&a, &mut f.obs, &mut f.gt);
            EnvOut::Step(r.map(|s| (s, pool.share(f))))
        }
        EnvIn::End { failed } => {
            if failed {
                env.mark_failed();
            }
            let mut end = Box::<EpisodeEnd>::default();
            let r = env.episode_end(&mut end);
            let id = env.episode_id(end.index as usize);
            EnvOut::End(r.map(|()| (end, id)))
        }
    })
}

/// A job for one of the per-frame stages.
pub(crate) enum Job<S> {
    Reset(EpisodeStart),
    Step(S),
}

pub(crate) type PerceptionIn = Shared<EnvFrame>;
pub(crate) type StageOut<T> = Result<Option<T>, StageError>;

pub(crate) fn spawn_perception(
    p: PerceptionStage,
) -> std::io::Result<Worker<Job<PerceptionIn>, StageOut<Shared<Segmentation>>>> {
    let state = (p, Pool::<Segmentation>::new());
    Worker::spawn(
        "perception",
        state,
        |(p, pool), job: Job<PerceptionIn>| match job {
            Job::Reset(s) => {
                p.reset(&s);
                Ok(None)
            }
            Job::Step(f) => {
                let mut seg = pool.take(Segmentation::new_boxed);
                p.step(&f.obs, &f.gt, &mut seg)?;
                Ok(Some(pool.share(seg)))
            }
        },
    )
}

pub(crate) struct MappingIn {
    pub frame: Shared<EnvFrame>,
    pub seg: Shared<Segmentation>,
    pub marks: Option<Shared<FalseTargetMarks>>,
}

pub(crate) fn spawn_mapping(
    m: MappingStage,
) -> std::io::Result<Worker<Job<MappingIn>, StageOut<Shared<MapView>>>> {
    let state = (m, Pool::<MapView>::new());
    Worker::spawn("mapping", state, |(m, pool), job: Job<MappingIn>| match job {
        Job::Reset(s) => {
            m.reset(&s);
            Ok(None)
        }
        Job::Step(inp) => {
            let mut view = pool.take(MapView::new_boxed);
            m.step(
                &inp.frame.obs,
                &inp.seg,
                inp.marks.as_deref().map(|b| &**b),
                &mut view,
            )?;
            Ok(Some(pool.share(view)))
        }
    })
}

pub(crate) struct PolicyIn {
    pub map: Shared<MapView>,
    pub seg: Shared<Segmentation>,
    pub frame: Shared<EnvFrame>,
    pub last: Option<ActionMsg>,
}

/// A policy decision: the new goal (if any), a false-target mark (if any), the override.
pub(crate) struct PolicyDecision {
    pub goal: Option<Shared<LongTermGoal>>,
    pub marks: Option<Shared<FalseTargetMarks>>,
    pub ovr: PlannerOverride,
}

pub(crate) enum PolicyJob {
    Reset(EpisodeStart),
    Step(PolicyIn),
    Counters,
}

pub(crate) enum PolicyResult {
    Ack,
    Decision(PolicyDecision),
    Counters(BTreeMap<String, u64>),
}

struct PolicyState {
    policy: PolicyStage,
    goal: Box<LongTermGoal>,
    marks: Box<FalseTargetMarks>,
    goals: Pool<LongTermGoal>,
    mark_pool: Pool<FalseTargetMarks>,
}

pub(crate) fn spawn_policy(
    p: PolicyStage,
) -> std::io::Result<Worker<PolicyJob, Result<PolicyResult, StageError>>> {
    let state = PolicyState {
        policy: p,
        goal: LongTermGoal::new_boxed(),
        marks: FalseTargetMarks::new_boxed(),
        goals: Pool::new(),
        mark_pool: Pool::new(),
    };
    Worker::spawn("policy", state, |st, job| match job {
        PolicyJob::Reset(s) => {
            st.policy.reset(&s);
            super::sequential::clear_goal(&mut st.goal, s.episode);
            st.marks.clear();
            Ok(PolicyResult::Ack)
        }
        PolicyJob::Counters => Ok(PolicyResult::Counters(st.policy.counters())),
        PolicyJob::Step(inp) => {
            let mut ovr = PlannerOverride::default();
            let out = st.policy.step(
                &inp.map,
                &inp.seg,
                &inp.frame.obs,
                &inp.frame.gt,
                inp.last.as_ref(),
                &mut st.goal,
                &mut st.marks,
                &mut ovr,
            )?;
            let goal = out.new_goal.then(|| {
                let mut g = st.goals.take(LongTermGoal::new_boxed);
                g.copy_from(&st.goal);
                st.goals.share(g)
            });
            let marks = out.marks.then(|| {
                let mut m = st.mark_pool.take(FalseTargetMarks::new_boxed);
                m.copy_from(&st.marks);
                st.mark_pool.share(m)
            });
            Ok(PolicyResult::Decision(PolicyDecision { goal, marks, ovr }))
        }
    })
}

pub(crate) struct PlannerIn {
    pub map: Shared<MapView>,
    pub goal: Shared<LongTermGoal>,
    pub ovr: PlannerOverride,
}

pub(crate) fn spawn_planner(p: PlannerStage) -> std::io::Result<Worker<Job<PlannerIn>, StageOut<ActionMsg>>> {
    Worker::spawn("planner", p, |p, job: Job<PlannerIn>| match job {
        Job::Reset(s) => {
            p.reset(&s);
            Ok(None)
        }
        Job::Step(inp) => {
            let mut a = ActionMsg::default();
            p.step(&inp.map, &inp.goal, &inp.ovr, &mut a)?;
            Ok(Some(a))
        }
    })
}
