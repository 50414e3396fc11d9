//! Crash recovery: restart a dead stage with backoff, re-sync it with the running episode and
//! re-send the command it was working on.
//!
//! Re-sync behaviour (documented choice):
//! - **environment**: restarted and *replayed*: it gets a replay Reset of the current episode and
//!   every action applied so far as replay steps (published nowhere), so the episode continues
//!   exactly where it was (the environment is deterministic). No episode is lost.
//! - **perception, planner**: get a Reset of the current episode; they are nearly stateless (the
//!   planner loses its collision map and replan counter).
//! - **mapping**: gets a Reset; its semantic map is lost and rebuilt from the current step on.
//! - **policy**: gets a Reset; helper state (false targets, sleep counters) is lost. The planner
//!   keeps following the last long-term goal (kept as stream history) until the policy's next
//!   decision.
//!
//! Every crash counts as a deadline miss of kind `crash` for the step in flight. A stage restarted
//! between commands may have missed inputs its upstream already published (iceoryx2 connects a
//! new subscriber only on the publisher's next send): a failure on its first step after the
//! restart gets the stage's overrun policy, as a late answer would, instead of ending the
//! episode. The same holds for every stage within a few steps of any restart: a restarted
//! upstream's new publishers may reach their consumers only after that step's output went out
//! (found by `trihelper soak --kill-every`, where 4 of 172 episodes ended this way).

use super::report::MissKind;
use super::scheduler::{Outcome, Sched};
use crate::ipc::control::Command;
use crate::ipc::error::{IpcError, IpcResult};
use std::time::{Duration, Instant};
use th_types::{StageId, StepKind};

impl Sched<'_> {
    /// Restarts every stage whose process died.
    pub(crate) fn recover_died(&mut self) -> IpcResult<()> {
        for s in StageId::ALL {
            if self.died[s as usize] {
                self.died[s as usize] = false;
                self.recover(s)?;
            }
        }
        Ok(())
    }

    fn recover(&mut self, stage: StageId) -> IpcResult<()> {
        let i = stage as usize;
        let pending = self.pending[i].take();
        match pending.filter(|p| p.cmd.cmd.kind == StepKind::Step as u8 && p.cmd.replay == 0) {
            Some(p) => {
                self.record_miss(
                    stage,
                    (p.cmd.cmd.episode, p.cmd.cmd.step),
                    MissKind::Crash,
                    "restart",
                );
            }
            // Died between commands: the miss belongs to the step in progress.
            None if self.in_episode => {
                let (ep, step) = (self.episode, self.current_step);
                self.record_miss(stage, (ep, step), MissKind::Crash, "restart");
                self.fresh[i] = true;
            }
            None => {}
        }
        let _ = self.node.try_cleanup_dead_nodes();
        let max = self.schedule().max_restarts;
        if self.children[i].restarts >= max {
            return Err(IpcError::Stage {
                stage: stage.name(),
                detail: format!("crashed more than max_restarts = {max} times; see its stderr"),
            });
        }
        let backoff = self.schedule().restart_backoff_ms;
        tracing::warn!(
            stage = stage.name(),
            restarts = self.children[i].restarts + 1,
            "restarting stage"
        );
        self.children[i].restart(backoff)?;
        if self.in_episode {
            self.last_restart = Some((self.episode_pos, self.current_step));
        }
        self.ready[i] = false;
        let timeout = Duration::from_millis(self.schedule().reset_timeout_ms);
        self.wait_ready(&[stage], timeout)?;
        if self.in_episode {
            self.resync(
                stage,
                pending.map(|p| p.cmd.cmd.kind == StepKind::Reset as u8 && stage == StageId::Environment),
            )?;
        }
        if let Some(p) = pending {
            self.recovered[i] = true;
            self.dispatch_at(stage, p.cmd, p.t_dispatch)?;
        }
        Ok(())
    }

    /// Brings a restarted stage back to the current episode (see the module docs).
    fn resync(&mut self, stage: StageId, pending_is_env_reset: Option<bool>) -> IpcResult<()> {
        let timeout = Duration::from_millis(self.schedule().reset_timeout_ms);
        if stage != StageId::Environment {
            let cmd = self.command(StepKind::Reset, 0, false, None, false);
            return self.sync_call(stage, cmd, timeout);
        }
        if pending_is_env_reset == Some(true) {
            return Ok(()); // the pending command is the reset itself
        }
        let cmd = self.command(StepKind::Reset, 0, false, None, true);
        self.sync_call(stage, cmd, timeout)?;
        let n = (self.env_step_done as usize).min(self.actions.len());
        let replay: Vec<_> = self.actions[..n].to_vec();
        for (k, a) in replay.into_iter().enumerate() {
            let cmd = self.command(StepKind::Step, k as u32, false, Some(a), true);
            self.sync_call(stage, cmd, timeout)?;
        }
        tracing::info!(
            steps = self.env_step_done,
            "environment replayed to the current step"
        );
        Ok(())
    }

    /// Dispatches and waits (bounded by `timeout`), for resets and replays.
    pub(crate) fn sync_call(&mut self, stage: StageId, cmd: Command, timeout: Duration) -> IpcResult<()> {
        self.dispatch(stage, cmd)?;
        match self.wait_stage(stage, Some(Instant::now() + timeout))? {
            Outcome::Done => Ok(()),
            Outcome::Missed => Err(IpcError::Timeout {
                what: format!("{} to finish a reset/replay", stage.name()),
                waited_ms: timeout.as_millis() as u64,
            }),
            Outcome::Failed => Err(IpcError::Stage {
                stage: stage.name(),
                detail: "reset failed; see its stderr".into(),
            }),
        }
    }
}
