//! The scheduler core: one step of the stage graph, with the overrun policies, for every runner.
//!
//! The sequential, threaded and multi-process runners each implement [`Transport`] (how a stage
//! is run, how its last output is reused, how the world is stepped) and drive
//! [`Core::run_steps`]. The core decides the order (the graph's), what a late or failed stage
//! means (its overrun policy), when the asynchronous decision stage is a miss, which action the
//! world gets, and when an episode ends.
//!
//! * Lockstep: every stage is waited for (`deadline = None`); a transport reports `Missed` only
//!   when an output is lost (a restarted stage process), and the overrun policy applies then.
//! * Realtime: a stage gets `min(now + budget, step deadline)`; the decision stage is submitted
//!   and not waited for, and its decision is a miss after `policy_deadline_steps` steps.

use super::graph::{Graph, GraphError, Role};
use crate::config::{Mode, OverrunPolicy};
use crate::supervisor::options::Schedule;
use std::time::Instant;
use th_types::{Action, ActionMsg, StageId};

/// Steps past `max_steps` after which a world that never reports `done` is cut off.
pub const STEP_SLACK: u32 = 8;

/// How a run of a stage ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Its outputs of this step are there.
    Done,
    /// Realtime: its deadline passed (it may still be running); or its outputs were lost.
    Missed,
    /// It reported an error (the transport logged it).
    Failed,
}

/// The asynchronous decision stage, as seen at the start of a realtime step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecisionState {
    /// No decision in flight.
    Idle,
    /// A decision finished since the last step (the transport applied it).
    Landed,
    /// Still deciding.
    Busy,
    /// The decision finished with an error: the episode fails.
    Failed,
}

/// The world after one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WorldOutcome {
    /// It applied the action; `late`: past its budget.
    Stepped {
        done: bool,
        late: bool,
    },
    /// Realtime: not answered within its deadline (still running).
    Pending,
    Failed,
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepEnd {
    Continue,
    /// The world reported done.
    Done,
    /// The episode ends as failed.
    Failed,
}

/// What a runner provides to the core. Each method is one transport operation; none decides
/// policy.
pub trait Transport {
    type Error;
    /// Called before each step (stop requests, crash recovery).
    fn begin_step(&mut self, _step: u32) -> Result<(), Self::Error> {
        Ok(())
    }
    /// Runs `stage` for `step` and waits for it until `deadline` (`None`: until it answers),
    /// recording its latency and any miss. `global`: a cadence step of the decision stage.
    fn run(
        &mut self,
        stage: StageId,
        step: u32,
        global: bool,
        deadline: Option<Instant>,
    ) -> Result<Outcome, Self::Error>;
    /// Whether `stage` has an earlier output of this episode to reuse.
    fn has_output(&self, stage: StageId) -> bool;
    /// Waits (bounded) for the late output of `stage`'s command in flight.
    fn wait_late(&mut self, stage: StageId) -> Result<Outcome, Self::Error>;
    /// Realtime: collects a finished decision (and applies it).
    fn poll_decision(&mut self, stage: StageId) -> Result<DecisionState, Self::Error>;
    /// Realtime: starts a decision for `step` without waiting for it.
    fn submit_decision(&mut self, stage: StageId, step: u32, global: bool) -> Result<(), Self::Error>;
    /// Realtime: the decision asked at `asked` passed its deadline at `step`; record the miss.
    fn decision_missed(&mut self, stage: StageId, asked: u32, step: u32, policy: OverrunPolicy);
    /// The actuator's action of this step.
    fn action(&mut self, step: u32) -> Result<Option<ActionMsg>, Self::Error>;
    /// The action the world applied last step.
    fn last_action(&self) -> Option<ActionMsg>;
    /// Applies `action` in the world (the transport sets the episode id and keeps it as the last
    /// action).
    fn step_world(
        &mut self,
        step: u32,
        action: ActionMsg,
        deadline: Option<Instant>,
    ) -> Result<WorldOutcome, Self::Error>;
    /// Waits (bounded) for a pending world step; `Stepped` or `Failed`.
    fn wait_world(&mut self, step: u32) -> Result<WorldOutcome, Self::Error>;
    /// One step's end-to-end latency.
    fn record_step(&mut self, ms: f64, deadline_ms: f64);
    /// Realtime: waits until the next release (the ipc runner keeps serving reports meanwhile).
    fn idle_until(&mut self, t: Instant) -> Result<(), Self::Error> {
        std::thread::sleep(t.saturating_duration_since(Instant::now()));
        Ok(())
    }
}

/// The realtime decision stage's clock.
#[derive(Debug, Clone, Copy, Default)]
struct DecisionClock {
    /// Step the decision in flight was asked at.
    asked: Option<u32>,
    missed: bool,
}

/// The schedule the core applies: the graph plus the run's [`Schedule`] (mode, budgets,
/// overrun policies, cadence, decision deadline, safe action).
#[derive(Debug, Clone)]
pub struct Core {
    pub graph: Graph,
    pub sched: Schedule,
}

/// A config the scheduler core cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    #[error("{0}")]
    Graph(#[from] GraphError),
    #[error("[runtime]: {0}")]
    Schedule(String),
}

impl Core {
    /// The core of a config: its graph and `[runtime]` schedule.
    pub fn from_config(cfg: &crate::config::AppConfig) -> Result<Core, CoreError> {
        Ok(Core {
            graph: Graph::load(&cfg.runtime.graph)?,
            sched: Schedule::from_config(cfg).map_err(CoreError::Schedule)?,
        })
    }

    fn overrun(&self, s: StageId) -> OverrunPolicy {
        self.sched.overrun(s)
    }

    /// A stage's deadline in this step: none in lockstep; its budget capped by the step's
    /// deadline in realtime.
    fn deadline(&self, s: StageId, step_deadline: Instant) -> Option<Instant> {
        match self.sched.mode {
            Mode::Lockstep => None,
            Mode::Realtime => Some((Instant::now() + self.sched.budget(s)).min(step_deadline)),
        }
    }

    /// The action of an overrun: the safe action, flagged as a fallback.
    fn safe(&self, step: u32, last: Option<ActionMsg>) -> ActionMsg {
        ActionMsg {
            episode: last.map_or(0, |a| a.episode),
            step,
            action: self.sched.safe_action as u8,
            fallback: 1,
            _pad: [0; 2],
            status: last.map(|a| a.status).unwrap_or_default(),
        }
    }

    /// Runs steps from 0 until the world reports done, a step fails, or `max_steps +`
    /// [`STEP_SLACK`] steps passed; `Ok(true)` when the episode ends as failed.
    pub fn run_steps<T: Transport>(&self, t: &mut T, max_steps: u32) -> Result<bool, T::Error> {
        let limit = max_steps.saturating_add(STEP_SLACK);
        let mut clock = DecisionClock::default();
        let mut release = Instant::now();
        let mut step = 0u32;
        loop {
            t.begin_step(step)?;
            let t_step = Instant::now();
            let end = self.step(t, step, t_step + self.sched.step_deadline(), &mut clock)?;
            t.record_step(th_types::clock::ms_since(t_step), self.sched.step_deadline_ms);
            match end {
                StepEnd::Done => return Ok(false),
                StepEnd::Failed => return Ok(true),
                StepEnd::Continue => {}
            }
            step += 1;
            if step >= limit {
                tracing::error!(step, "world never reported done; episode ends as failed");
                return Ok(true);
            }
            if self.sched.mode == Mode::Realtime {
                // Fixed rate; no catch-up burst after an overrun.
                release += self.sched.period();
                let now = Instant::now();
                if release > now {
                    t.idle_until(release)?;
                } else {
                    release = now;
                }
            }
        }
    }

    /// One step through the graph's stages in order, then the world.
    fn step<T: Transport>(
        &self,
        t: &mut T,
        step: u32,
        step_deadline: Instant,
        clock: &mut DecisionClock,
    ) -> Result<StepEnd, T::Error> {
        let global = step.is_multiple_of(self.sched.cadence.max(1));
        let mut action: Option<ActionMsg> = None;
        for &s in self.graph.order() {
            let role = self.graph.role(s);
            if role == Role::World {
                break;
            }
            let out = match (role, self.sched.mode) {
                (Role::Decision, Mode::Realtime) => match self.decision(t, s, step, global, clock)? {
                    Some(end) => end,
                    None => continue,
                },
                _ => t.run(s, step, global, self.deadline(s, step_deadline))?,
            };
            match out {
                Outcome::Done if role == Role::Actuator => action = t.action(step)?,
                Outcome::Done => {}
                Outcome::Failed => return Ok(StepEnd::Failed),
                Outcome::Missed => match self.overrun(s) {
                    // Nothing to reuse yet (first step): wait for the late output.
                    OverrunPolicy::ReuseLast if role != Role::Actuator && !t.has_output(s) => {
                        if t.wait_late(s)? != Outcome::Done {
                            return Ok(StepEnd::Failed);
                        }
                    }
                    OverrunPolicy::ReuseLast if role == Role::Actuator => {
                        action = t.last_action().map(|a| ActionMsg {
                            step,
                            fallback: 1,
                            ..a
                        });
                    }
                    OverrunPolicy::ReuseLast => {}
                    OverrunPolicy::SafeAction => break,
                    OverrunPolicy::FailStop => return Ok(StepEnd::Failed),
                },
            }
        }
        let last = t.last_action();
        let mut action = action.unwrap_or_else(|| self.safe(step, last));
        // A reused STOP is not repeated: only the actuator's own decision ends an episode.
        if action.fallback != 0 && action.action == Action::Stop as u8 {
            action.action = self.sched.safe_action as u8;
        }
        let world = StageId::Environment;
        let out = match t.step_world(step, action, self.deadline(world, step_deadline))? {
            WorldOutcome::Pending if self.overrun(world) == OverrunPolicy::FailStop => {
                return Ok(StepEnd::Failed)
            }
            // The world still applies the action: wait for it so no step is lost.
            WorldOutcome::Pending => t.wait_world(step)?,
            o => o,
        };
        Ok(match out {
            WorldOutcome::Stepped { late: true, .. }
                if self.sched.mode == Mode::Realtime && self.overrun(world) == OverrunPolicy::FailStop =>
            {
                StepEnd::Failed
            }
            WorldOutcome::Stepped { done: true, .. } => StepEnd::Done,
            WorldOutcome::Stepped { .. } => StepEnd::Continue,
            WorldOutcome::Pending | WorldOutcome::Failed => StepEnd::Failed,
        })
    }

    /// The realtime decision stage: collect a landed decision, start the next one, count a
    /// decision older than `policy_deadline_steps` as a miss. `None`: go on with the step.
    fn decision<T: Transport>(
        &self,
        t: &mut T,
        s: StageId,
        step: u32,
        global: bool,
        clock: &mut DecisionClock,
    ) -> Result<Option<Outcome>, T::Error> {
        match t.poll_decision(s)? {
            DecisionState::Failed => return Ok(Some(Outcome::Failed)),
            DecisionState::Landed | DecisionState::Idle => {
                // Nothing waits for the decision: it lands in the long-term-goal mailbox and
                // the actuator follows the previous goal until then.
                t.submit_decision(s, step, global)?;
                *clock = DecisionClock {
                    asked: Some(step),
                    missed: false,
                };
                return Ok(None);
            }
            DecisionState::Busy => {}
        }
        let Some(asked) = clock.asked else {
            return Ok(None);
        };
        if clock.missed || step.saturating_sub(asked) < self.sched.policy_deadline_steps {
            return Ok(None);
        }
        clock.missed = true;
        let policy = self.overrun(s);
        t.decision_missed(s, asked, step, policy);
        Ok(match policy {
            OverrunPolicy::ReuseLast => None,
            // Seen as a miss of this step: the overrun policy of the caller applies.
            OverrunPolicy::SafeAction | OverrunPolicy::FailStop => Some(Outcome::Missed),
        })
    }
}

#[cfg(test)]
#[path = "core_tests.rs"]
mod tests;
