//! One episode under the scheduler: environment reset, then the scheduler core
//! ([`crate::schedule::Core`]) steps the graph with the multi-process runner as its transport:
//! each stage gets a command and answers with a report, outputs travel over iceoryx2.
//!
//! The policy stage is called every step, as in-process (it re-checks the target every step and
//! evaluates frontiers on the cadence and on helper events itself). In realtime mode nothing
//! waits for it: the planner reads the latest long-term goal without blocking and keeps
//! following the previous one until the new one arrives; a decision still running at the next
//! step is not re-sent, and it is a miss only after `policy_deadline_steps`.

use super::report::MissKind;
use super::scheduler::{policy_name, Outcome, Sched};
use crate::config::OverrunPolicy;
use crate::episode::{build_record, RecordExtras};
use crate::ipc::control::{STATUS_ERROR, STATUS_SKIPPED};
use crate::ipc::error::{IpcError, IpcResult};
use crate::latency::{DeadlineTracker, LatencyHistogram};
use crate::record::{EpisodeRecord, StopReason};
use crate::schedule::{DecisionState, Transport, WorldOutcome};
use std::time::{Duration, Instant};
use th_types::{ActionMsg, StageId, StepKind};

impl Sched<'_> {
    /// Runs the episode with list position `pos` and world index `index` to its end.
    pub(crate) fn run_episode(&mut self, pos: usize, index: usize) -> IpcResult<EpisodeRecord> {
        self.episode_pos = pos;
        self.current_step = 0;
        self.episode_index = index as u32;
        self.episode = index as u64;
        self.actions.clear();
        self.env_step_done = 0;
        self.tracker = DeadlineTracker::watched(&self.miss_watch);
        for h in &mut self.ep_hist {
            *h = LatencyHistogram::default();
        }
        for p in &mut self.pending {
            *p = None;
        }
        self.fresh = [false; 5];
        let timeout = Duration::from_millis(self.schedule().reset_timeout_ms);
        // The environment first: its reset tells the episode start every other stage needs.
        let mut cmd = self.command(StepKind::Reset, 0, false, None, false);
        self.in_episode = true;
        self.start = cmd;
        self.sync_call(StageId::Environment, cmd, timeout)?;
        self.status_rx.refresh()?;
        let st = self
            .status_rx
            .latest()
            .filter(|s| s.step == 0 && s.episode_index == index as u32)
            .copied()
            .ok_or_else(|| IpcError::Protocol("the environment's reset published no status".into()))?;
        self.episode = st.episode;
        cmd.cmd.episode = st.episode;
        cmd.goal = st.goal;
        cmd.max_steps = st.max_steps;
        cmd.scene_seed = st.scene_seed;
        self.start = cmd;
        let episode_id = st.episode_id();
        if let Some(r) = self.rec.as_mut() {
            r.episode(serde_json::json!({
                "event": "start", "pos": pos, "index": index, "episode": st.episode,
                "episode_id": episode_id, "goal": st.goal, "max_steps": st.max_steps,
            }));
        }
        for s in [
            StageId::Perception,
            StageId::Mapping,
            StageId::Policy,
            StageId::Planner,
        ] {
            let c = self.command(StepKind::Reset, 0, false, None, false);
            self.sync_call(s, c, timeout)?;
        }
        let core = self.core.clone();
        let failed = core.run_steps(&mut IpcSteps { s: self, last: None }, st.max_steps)?;
        // Let a still-running policy finish so it cannot leak into the next episode.
        if self.pending[StageId::Policy as usize].is_some() {
            let _ = self.wait_stage(StageId::Policy, Some(Instant::now() + timeout));
        }
        self.in_episode = false;
        let helpers = self.latest_stats()?;
        let end = self
            .latest_end()?
            .copied()
            .ok_or_else(|| IpcError::Protocol("no episode summary from the environment".into()))?;
        let extras = RecordExtras {
            episode_id,
            helpers,
            tracker: std::mem::take(&mut self.tracker),
            actions: self.actions.iter().map(|a| a.action).collect(),
            no_progress_radius_m: self.schedule().no_progress_radius_m,
        };
        let mut rec = build_record(&end, extras);
        if failed {
            rec.stop_reason = StopReason::Failed;
        }
        tracing::info!(episode = index, steps = self.actions.len(), reason = ?rec.stop_reason, "episode finished");
        if let Some(r) = self.rec.as_mut() {
            r.episode(serde_json::json!({
                "event": "end", "index": index, "episode": self.episode, "episode_id": rec.episode_id,
                "record": rec,
            }));
        }
        Ok(rec)
    }
}

/// The multi-process runner as the scheduler core's transport.
struct IpcSteps<'s, 'a> {
    s: &'s mut Sched<'a>,
    /// The action the world applied last step.
    last: Option<ActionMsg>,
}

impl IpcSteps<'_, '_> {
    fn reset_wait(&self) -> Instant {
        Instant::now() + Duration::from_millis(self.s.schedule().reset_timeout_ms)
    }

    /// The world's status after a completed step.
    fn stepped(&mut self, step: u32, late: bool) -> IpcResult<WorldOutcome> {
        self.s.env_step_done = self.s.actions.len() as u32;
        match self.s.latest_status(step + 1)? {
            Some(st) => Ok(WorldOutcome::Stepped {
                done: st.done != 0,
                late,
            }),
            None => Err(IpcError::Protocol(format!(
                "environment published no status for step {}",
                step + 1
            ))),
        }
    }
}

impl Transport for IpcSteps<'_, '_> {
    type Error = IpcError;

    fn begin_step(&mut self, step: u32) -> IpcResult<()> {
        if crate::supervisor::signals::stop_requested() {
            return Err(IpcError::Interrupted);
        }
        self.s.recover_died()?;
        self.s.current_step = step;
        Ok(())
    }

    fn run(
        &mut self,
        stage: StageId,
        step: u32,
        global: bool,
        deadline: Option<Instant>,
    ) -> IpcResult<Outcome> {
        let last = (stage == StageId::Policy).then_some(self.last).flatten();
        let cmd = self.s.command(StepKind::Step, step, global, last, false);
        self.s.run_stage(stage, cmd, deadline)
    }

    fn has_output(&self, stage: StageId) -> bool {
        // Every stage's latest sample stays in its stream; only the first step has none yet.
        stage == StageId::Policy || self.s.current_step > 0
    }

    fn wait_late(&mut self, stage: StageId) -> IpcResult<Outcome> {
        let until = self.reset_wait();
        self.s.wait_stage(stage, Some(until))
    }

    fn poll_decision(&mut self, pol: StageId) -> IpcResult<DecisionState> {
        self.s.pump(Duration::ZERO)?;
        // A decision that finished since the last step: its failure ends the episode unless the
        // stage was restarted without its inputs (already counted).
        if let Some(r) = self.s.done[pol as usize].take() {
            let failed = r.status == STATUS_ERROR || r.status == STATUS_SKIPPED;
            let lost = self.s.policy_lost || self.s.lost_inputs(pol);
            if failed && !lost {
                let policy = policy_name(self.s.schedule().overrun(pol));
                self.s
                    .record_miss(pol, (r.episode, r.step), MissKind::Error, policy);
                return Ok(DecisionState::Failed);
            }
            return Ok(DecisionState::Landed);
        }
        Ok(if self.s.pending[pol as usize].is_some() {
            DecisionState::Busy
        } else {
            DecisionState::Idle
        })
    }

    fn submit_decision(&mut self, pol: StageId, step: u32, global: bool) -> IpcResult<()> {
        // Nothing waits for the decision: it lands in the long-term-goal mailbox that the
        // planner reads without blocking (step critical path: environment, perception, mapping,
        // planner).
        let cmd = self.s.command(StepKind::Step, step, global, self.last, false);
        self.s.recovered[pol as usize] = false;
        self.s.policy_lost = self.s.lost_inputs(pol);
        self.s.dispatch(pol, cmd)?;
        self.s.fresh[pol as usize] = false;
        Ok(())
    }

    fn decision_missed(&mut self, pol: StageId, _asked: u32, _step: u32, policy: OverrunPolicy) {
        let Some(p) = self.s.pending[pol as usize] else {
            return;
        };
        let ev = self.s.record_miss(
            pol,
            (p.cmd.cmd.episode, p.cmd.cmd.step),
            MissKind::Late,
            policy_name(policy),
        );
        if let Some(pp) = self.s.pending[pol as usize].as_mut() {
            // Marked even past the event cap, so the late answer is not counted again.
            pp.miss_event = ev.or(Some(usize::MAX));
        }
    }

    fn action(&mut self, step: u32) -> IpcResult<Option<ActionMsg>> {
        self.s.latest_action(step)
    }

    fn last_action(&self) -> Option<ActionMsg> {
        self.last
    }

    fn step_world(
        &mut self,
        step: u32,
        action: ActionMsg,
        deadline: Option<Instant>,
    ) -> IpcResult<WorldOutcome> {
        let action = ActionMsg {
            episode: self.s.episode,
            step,
            ..action
        };
        let cmd = self.s.command(StepKind::Step, step, false, Some(action), false);
        let out = self.s.run_stage(StageId::Environment, cmd, deadline)?;
        self.s.actions.push(action);
        self.last = Some(action);
        match out {
            Outcome::Done => self.stepped(step, false),
            Outcome::Failed => Ok(WorldOutcome::Failed),
            Outcome::Missed => Ok(WorldOutcome::Pending),
        }
    }

    fn wait_world(&mut self, step: u32) -> IpcResult<WorldOutcome> {
        let until = self.reset_wait();
        match self.s.wait_stage(StageId::Environment, Some(until))? {
            Outcome::Done => {
                self.s.env_step_done = self.s.actions.len() as u32;
                let done = self.s.latest_status(step + 1)?.is_some_and(|s| s.done != 0);
                Ok(WorldOutcome::Stepped { done, late: true })
            }
            _ => Ok(WorldOutcome::Failed),
        }
    }

    fn record_step(&mut self, ms: f64, deadline_ms: f64) {
        self.s.step_hist.record_us(ms * 1e3);
        self.s.tracker.record_step(ms, deadline_ms);
        if self.s.opts.keep_step_times {
            self.s.step_times.push(ms as f32);
        }
        self.s.steps += 1;
    }

    fn idle_until(&mut self, t: Instant) -> IpcResult<()> {
        while Instant::now() < t {
            self.s.pump((t - Instant::now()).min(Duration::from_millis(20)))?;
        }
        Ok(())
    }
}
