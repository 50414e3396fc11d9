//! One episode under the scheduler, in the in-process runners' order: environment reset, then
//! each step perception → mapping → global policy → local planner → environment, with the
//! overrun policies, and the finished [`EpisodeRecord`].
//!
//! The policy stage is called every step, as in-process (it re-checks the target every step and
//! evaluates frontiers on the cadence and on helper events itself). In realtime mode nothing
//! waits for it: the planner reads the latest long-term goal without blocking and keeps
//! following the previous one until the new one arrives; a decision still running at the next
//! step is not re-sent, and it is a miss only after `policy_deadline_steps`.

use super::options::{Mode, OverrunPolicy};
use super::report::MissKind;
use super::scheduler::{policy_name, Outcome, Sched};
use crate::episode::{build_record, RecordExtras};
use crate::ipc::control::{STATUS_ERROR, STATUS_SKIPPED};
use crate::ipc::error::{IpcError, IpcResult};
use crate::latency::{DeadlineTracker, LatencyHistogram};
use crate::record::{EpisodeRecord, StopReason};
use std::time::{Duration, Instant};
use th_types::{Action, ActionMsg, StageId, StepKind};

/// Steps past `max_steps` after which a world that never reports `done` is cut off (as
/// in-process).
const STEP_SLACK: u32 = 8;

/// What a pipeline step ended with.
enum StepEnd {
    /// The episode goes on.
    Continue,
    /// The episode is over.
    Finished(Option<StopReason>),
}

impl Sched<'_> {
    /// Runs the episode with list position `pos` and world index `index` to its end.
    pub(crate) fn run_episode(&mut self, pos: usize, index: usize) -> IpcResult<EpisodeRecord> {
        self.episode_pos = pos;
        self.current_step = 0;
        self.episode_index = index as u32;
        self.episode = index as u64;
        self.actions.clear();
        self.env_step_done = 0;
        self.tracker = DeadlineTracker::default();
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
        let limit = st.max_steps.saturating_add(STEP_SLACK);
        let mut last: Option<ActionMsg> = None;
        let mut step: u32 = 0;
        let period = self.schedule().period();
        let mut release = Instant::now();
        let failed = loop {
            if crate::supervisor::signals::stop_requested() {
                return Err(IpcError::Interrupted);
            }
            self.recover_died()?;
            let t_step = Instant::now();
            let step_deadline = t_step + self.schedule().step_deadline();
            let end = self.pipeline_step(step, step_deadline, &mut last)?;
            let ms = t_step.elapsed().as_secs_f64() * 1e3;
            self.step_hist.record_us(ms * 1e3);
            let deadline_ms = self.schedule().step_deadline_ms;
            self.tracker.record_step(ms, deadline_ms);
            if self.opts.keep_step_times {
                self.step_times.push(ms as f32);
            }
            self.steps += 1;
            match end {
                StepEnd::Finished(reason) => break reason == Some(StopReason::Failed),
                StepEnd::Continue => {}
            }
            step += 1;
            if step >= limit {
                tracing::error!(index, "world never reported done; episode ends as failed");
                break true;
            }
            if self.schedule().mode == Mode::Realtime {
                // Fixed rate; no catch-up burst after an overrun.
                release += period;
                let now = Instant::now();
                if release > now {
                    while Instant::now() < release {
                        self.pump((release - Instant::now()).min(Duration::from_millis(20)))?;
                    }
                } else {
                    release = now;
                }
            }
        };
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

    /// One step through perception, mapping, policy, planner and the environment.
    fn pipeline_step(
        &mut self,
        step: u32,
        step_deadline: Instant,
        last: &mut Option<ActionMsg>,
    ) -> IpcResult<StepEnd> {
        self.current_step = step;
        let mut safe = false;
        for s in [StageId::Perception, StageId::Mapping] {
            let cmd = self.command(StepKind::Step, step, false, None, false);
            match self.run_stage(s, cmd, step_deadline)? {
                Outcome::Done => {}
                Outcome::Failed => return Ok(StepEnd::Finished(Some(StopReason::Failed))),
                Outcome::Missed => match self.schedule().overrun(s) {
                    // Nothing to reuse yet at the first step: wait for the late output.
                    OverrunPolicy::ReuseLast if step == 0 => {
                        let t = Duration::from_millis(self.schedule().reset_timeout_ms);
                        if self.wait_stage(s, Some(Instant::now() + t))? != Outcome::Done {
                            return Ok(StepEnd::Finished(Some(StopReason::Failed)));
                        }
                    }
                    OverrunPolicy::ReuseLast => {}
                    OverrunPolicy::SafeAction => safe = true,
                    OverrunPolicy::FailStop => return Ok(StepEnd::Finished(Some(StopReason::Failed))),
                },
            }
            if safe {
                break;
            }
        }
        if !safe {
            let global = step.is_multiple_of(self.schedule().cadence.max(1));
            if let Some(end) = self.policy_step(step, global, step_deadline, last)? {
                return Ok(end);
            }
        }
        let mut action = None;
        if !safe {
            let cmd = self.command(StepKind::Step, step, false, None, false);
            match self.run_stage(StageId::Planner, cmd, step_deadline)? {
                Outcome::Done => action = self.latest_action(step)?,
                Outcome::Failed => return Ok(StepEnd::Finished(Some(StopReason::Failed))),
                Outcome::Missed => match self.schedule().overrun(StageId::Planner) {
                    OverrunPolicy::ReuseLast => {
                        action = last.map(|a| ActionMsg {
                            step,
                            fallback: 1,
                            ..a
                        })
                    }
                    OverrunPolicy::SafeAction => {}
                    OverrunPolicy::FailStop => return Ok(StepEnd::Finished(Some(StopReason::Failed))),
                },
            }
        }
        let action = action.unwrap_or_else(|| ActionMsg {
            episode: self.episode,
            step,
            action: self.schedule().safe_action as u8,
            fallback: 1,
            ..Default::default()
        });
        // A reused STOP is not repeated: only the planner's own decision ends an episode.
        let action = if action.fallback != 0 && action.action == Action::Stop as u8 {
            ActionMsg {
                action: self.schedule().safe_action as u8,
                ..action
            }
        } else {
            action
        };
        self.env_step(step, action, step_deadline, last)
    }

    /// The global-policy stage: lockstep waits for it; realtime dispatches it and goes on (its
    /// decision may take up to `policy_deadline_steps`).
    fn policy_step(
        &mut self,
        step: u32,
        global: bool,
        step_deadline: Instant,
        last: &Option<ActionMsg>,
    ) -> IpcResult<Option<StepEnd>> {
        let pol = StageId::Policy;
        let cmd = self.command(StepKind::Step, step, global, *last, false);
        match self.schedule().mode {
            Mode::Lockstep => match self.run_stage(pol, cmd, step_deadline)? {
                Outcome::Done | Outcome::Missed => Ok(None),
                Outcome::Failed => Ok(Some(StepEnd::Finished(Some(StopReason::Failed)))),
            },
            Mode::Realtime => {
                self.pump(Duration::ZERO)?;
                // A decision that finished since the last step: its failure ends the episode
                // unless the stage was restarted without its inputs (already counted).
                if let Some(r) = self.done[pol as usize].take() {
                    let failed = r.status == STATUS_ERROR || r.status == STATUS_SKIPPED;
                    let lost = self.policy_lost || self.lost_inputs(pol);
                    if failed && !lost {
                        let policy = policy_name(self.schedule().overrun(pol));
                        self.record_miss(pol, (r.episode, r.step), MissKind::Error, policy);
                        return Ok(Some(StepEnd::Finished(Some(StopReason::Failed))));
                    }
                }
                if let Some(p) = self.pending[pol as usize] {
                    // Still deciding: a miss once it is older than its decision deadline.
                    let limit = self.schedule().period() * self.schedule().policy_deadline_steps;
                    if p.miss_event.is_none() && p.t_dispatch.elapsed() > limit {
                        let policy = policy_name(self.schedule().overrun(pol));
                        let ev = self.record_miss(
                            pol,
                            (p.cmd.cmd.episode, p.cmd.cmd.step),
                            MissKind::Late,
                            policy,
                        );
                        if let Some(pp) = self.pending[pol as usize].as_mut() {
                            pp.miss_event = ev.or(Some(usize::MAX));
                        }
                        if self.schedule().overrun(pol) == OverrunPolicy::FailStop {
                            return Ok(Some(StepEnd::Finished(Some(StopReason::Failed))));
                        }
                    }
                    return Ok(None);
                }
                // Nothing waits for the decision: it lands in the long-term-goal mailbox that
                // the planner reads without blocking, and the planner follows the previous goal
                // until then (step critical path: environment, perception, mapping, planner).
                self.recovered[pol as usize] = false;
                self.policy_lost = self.lost_inputs(pol);
                self.dispatch(pol, cmd)?;
                self.fresh[pol as usize] = false;
                Ok(None)
            }
        }
    }

    /// Applies `action` in the environment; ends the episode when it reports done.
    fn env_step(
        &mut self,
        step: u32,
        action: ActionMsg,
        step_deadline: Instant,
        last: &mut Option<ActionMsg>,
    ) -> IpcResult<StepEnd> {
        let cmd = self.command(StepKind::Step, step, false, Some(action), false);
        let out = self.run_stage(StageId::Environment, cmd, step_deadline)?;
        self.actions.push(action);
        *last = Some(action);
        match out {
            Outcome::Done => {
                self.env_step_done = self.actions.len() as u32;
                match self.latest_status(step + 1)? {
                    Some(st) if st.done != 0 => Ok(StepEnd::Finished(None)),
                    Some(_) => Ok(StepEnd::Continue),
                    None => Err(IpcError::Protocol(format!(
                        "environment published no status for step {}",
                        step + 1
                    ))),
                }
            }
            Outcome::Failed => Ok(StepEnd::Finished(Some(StopReason::Failed))),
            Outcome::Missed => match self.schedule().overrun(StageId::Environment) {
                OverrunPolicy::FailStop => Ok(StepEnd::Finished(Some(StopReason::Failed))),
                // The world will still apply the action: wait for it so no step is lost.
                _ => {
                    let t = Duration::from_millis(self.schedule().reset_timeout_ms);
                    match self.wait_stage(StageId::Environment, Some(Instant::now() + t))? {
                        Outcome::Done => {
                            self.env_step_done = self.actions.len() as u32;
                            let done = self.latest_status(step + 1)?.is_some_and(|s| s.done != 0);
                            Ok(if done {
                                StepEnd::Finished(None)
                            } else {
                                StepEnd::Continue
                            })
                        }
                        _ => Ok(StepEnd::Finished(Some(StopReason::Failed))),
                    }
                }
            },
        }
    }
}
