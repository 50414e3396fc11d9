//! The core's decisions against a scripted transport.

use super::*;
use std::collections::HashMap;

/// A transport whose stages answer from a script: `(stage, step) -> outcome` (default Done).
#[derive(Default)]
struct Script {
    outcomes: HashMap<(StageId, u32), Outcome>,
    world_done_at: u32,
    calls: Vec<(StageId, u32)>,
    applied: Vec<ActionMsg>,
    decision_busy_until: Option<u32>,
    step: u32,
    misses: Vec<(StageId, u32)>,
    waited_late: Vec<StageId>,
    submitted: bool,
}

impl Transport for Script {
    type Error = ();
    fn begin_step(&mut self, step: u32) -> Result<(), ()> {
        self.step = step;
        Ok(())
    }
    fn run(&mut self, s: StageId, step: u32, _g: bool, _d: Option<Instant>) -> Result<Outcome, ()> {
        self.calls.push((s, step));
        Ok(*self.outcomes.get(&(s, step)).unwrap_or(&Outcome::Done))
    }
    fn has_output(&self, _s: StageId) -> bool {
        self.step > 0
    }
    fn wait_late(&mut self, s: StageId) -> Result<Outcome, ()> {
        self.waited_late.push(s);
        Ok(Outcome::Done)
    }
    fn poll_decision(&mut self, _s: StageId) -> Result<DecisionState, ()> {
        Ok(match self.decision_busy_until {
            Some(u) if self.submitted && self.step < u => DecisionState::Busy,
            _ => DecisionState::Idle,
        })
    }
    fn submit_decision(&mut self, s: StageId, step: u32, _g: bool) -> Result<(), ()> {
        self.calls.push((s, step));
        self.submitted = true;
        Ok(())
    }
    fn decision_missed(&mut self, s: StageId, _asked: u32, step: u32, _p: OverrunPolicy) {
        self.misses.push((s, step));
    }
    fn action(&mut self, step: u32) -> Result<Option<ActionMsg>, ()> {
        Ok(Some(ActionMsg {
            step,
            action: if step + 1 == self.world_done_at {
                Action::Stop
            } else {
                Action::MoveForward
            } as u8,
            ..ActionMsg::default()
        }))
    }
    fn last_action(&self) -> Option<ActionMsg> {
        self.applied.last().copied()
    }
    fn step_world(&mut self, step: u32, a: ActionMsg, _d: Option<Instant>) -> Result<WorldOutcome, ()> {
        self.applied.push(a);
        Ok(match self.outcomes.get(&(StageId::Environment, step)) {
            Some(Outcome::Missed) => WorldOutcome::Pending,
            Some(Outcome::Failed) => WorldOutcome::Failed,
            _ => WorldOutcome::Stepped {
                done: a.action == Action::Stop as u8,
                late: false,
            },
        })
    }
    fn wait_world(&mut self, _step: u32) -> Result<WorldOutcome, ()> {
        Ok(WorldOutcome::Stepped {
            done: false,
            late: true,
        })
    }
    fn record_step(&mut self, _ms: f64, _d: f64) {}
    fn idle_until(&mut self, _t: Instant) -> Result<(), ()> {
        Ok(())
    }
}

fn core(mode: Mode) -> Core {
    Core {
        graph: Graph::builtin().unwrap().clone(),
        sched: Schedule {
            mode,
            step_period_ms: 1.0,
            step_deadline_ms: 1.0,
            budgets_ms: [1.0; 5],
            overrun: [
                OverrunPolicy::SafeAction,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::ReuseLast,
                OverrunPolicy::SafeAction,
            ],
            cadence: 10,
            policy_deadline_steps: 3,
            safe_action: Action::TurnLeft,
            ..Schedule::default()
        },
    }
}

#[test]
fn lockstep_calls_the_stages_in_graph_order_until_done() {
    let mut t = Script {
        world_done_at: 3,
        ..Script::default()
    };
    assert_eq!(core(Mode::Lockstep).run_steps(&mut t, 500), Ok(false));
    let first: Vec<StageId> = t.calls.iter().filter(|c| c.1 == 0).map(|c| c.0).collect();
    assert_eq!(
        first,
        vec![
            StageId::Perception,
            StageId::Mapping,
            StageId::Policy,
            StageId::Planner
        ]
    );
    assert_eq!(t.applied.len(), 3);
    assert!(t.applied.iter().all(|a| a.fallback == 0));
}

#[test]
fn a_late_frame_stage_is_reused_and_waited_for_only_when_there_is_nothing_to_reuse() {
    let mut t = Script {
        world_done_at: 4,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Perception, 0), Outcome::Missed);
    t.outcomes.insert((StageId::Perception, 2), Outcome::Missed);
    assert_eq!(core(Mode::Realtime).run_steps(&mut t, 500), Ok(false));
    assert_eq!(t.waited_late, vec![StageId::Perception]);
    // Step 2 reused the previous segmentation: the planner still ran and decided.
    assert!(t.calls.contains(&(StageId::Planner, 2)));
    assert_eq!(t.applied[2].fallback, 0);
}

#[test]
fn safe_action_skips_the_rest_of_the_step_and_a_reused_stop_is_not_repeated() {
    let mut c = core(Mode::Realtime);
    c.sched.overrun[StageId::Mapping as usize] = OverrunPolicy::SafeAction;
    c.sched.overrun[StageId::Planner as usize] = OverrunPolicy::ReuseLast;
    let mut t = Script {
        world_done_at: 5,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Mapping, 1), Outcome::Missed);
    t.outcomes.insert((StageId::Planner, 4), Outcome::Missed);
    assert_eq!(c.run_steps(&mut t, 6), Ok(true), "cut off at max_steps + slack");
    assert!(!t.calls.contains(&(StageId::Planner, 1)));
    assert_eq!(t.applied[1].action, Action::TurnLeft as u8);
    assert_eq!(t.applied[1].fallback, 1);
    // Step 4: the planner was late and its last action is reused, flagged as a fallback.
    assert_eq!(t.applied[4].action, Action::MoveForward as u8);
    assert_eq!(t.applied[4].fallback, 1);
    assert_eq!(t.applied.len(), 6 + STEP_SLACK as usize);
}

#[test]
fn fail_stop_and_stage_errors_end_the_episode_as_failed() {
    let mut c = core(Mode::Realtime);
    c.sched.overrun[StageId::Perception as usize] = OverrunPolicy::FailStop;
    let mut t = Script {
        world_done_at: 9,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Perception, 2), Outcome::Missed);
    assert_eq!(c.run_steps(&mut t, 500), Ok(true));
    assert_eq!(t.applied.len(), 2);
    let mut t = Script {
        world_done_at: 9,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Planner, 1), Outcome::Failed);
    assert_eq!(core(Mode::Lockstep).run_steps(&mut t, 500), Ok(true));
    assert_eq!(t.applied.len(), 1);
}

#[test]
fn a_slow_decision_is_a_miss_once_after_the_decision_deadline() {
    let mut t = Script {
        world_done_at: 9,
        decision_busy_until: Some(7),
        ..Script::default()
    };
    assert_eq!(core(Mode::Realtime).run_steps(&mut t, 500), Ok(false));
    // Asked at step 0, busy until step 7: one miss at step 3 (deadline 3 steps), no re-submit
    // while busy, the next decision at step 7.
    assert_eq!(t.misses, vec![(StageId::Policy, 3)]);
    let asked: Vec<u32> = t
        .calls
        .iter()
        .filter(|c| c.0 == StageId::Policy)
        .map(|c| c.1)
        .collect();
    assert_eq!(asked, vec![0, 7, 8]);
    // ReuseLast: the planner kept deciding meanwhile.
    assert!(t.applied.iter().all(|a| a.fallback == 0));
}

#[test]
fn a_pending_world_is_waited_for_unless_fail_stop() {
    let mut t = Script {
        world_done_at: 3,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Environment, 1), Outcome::Missed);
    assert_eq!(core(Mode::Realtime).run_steps(&mut t, 500), Ok(false));
    assert_eq!(t.applied.len(), 3);
    let mut c = core(Mode::Realtime);
    c.sched.overrun[StageId::Environment as usize] = OverrunPolicy::FailStop;
    let mut t = Script {
        world_done_at: 3,
        ..Script::default()
    };
    t.outcomes.insert((StageId::Environment, 1), Outcome::Missed);
    assert_eq!(c.run_steps(&mut t, 500), Ok(true));
    assert_eq!(t.applied.len(), 2);
}
