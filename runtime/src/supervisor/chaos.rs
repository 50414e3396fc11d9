//! Chaos injection for soaks (`trihelper soak --kill-every N --stall-every N`): counts the steps
//! and picks, with a seeded generator, the stage that the next kill or stall hits. The scheduler
//! fires each on that stage's next step command.

use super::options::Chaos;
use th_types::StageId;

/// What the scheduler keeps between steps for [`Chaos`].
#[derive(Debug, Clone, Default)]
pub struct ChaosState {
    steps: u64,
    /// (episode, step) last counted, so a re-dispatched step counts once.
    last: Option<(u64, u32)>,
    rng: u64,
    kill: Option<StageId>,
    stall: Option<StageId>,
    pub kills_injected: u64,
    pub stalls_injected: u64,
}

impl ChaosState {
    pub fn new(seed: u64) -> ChaosState {
        ChaosState {
            rng: seed ^ 0x9e37_79b9_7f4a_7c15,
            ..ChaosState::default()
        }
    }

    /// splitmix64 over the five stages.
    fn pick(&mut self) -> StageId {
        self.rng = self.rng.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        StageId::ALL[((z ^ (z >> 31)) % StageId::ALL.len() as u64) as usize]
    }

    /// Counts a step on the environment's first dispatch of it and picks the stages of the kills
    /// and stalls that are due.
    pub fn tick(&mut self, c: &Chaos, stage: StageId, at: (u64, u32)) {
        if !c.enabled() || stage != StageId::Environment || self.last == Some(at) {
            return;
        }
        self.last = Some(at);
        self.steps += 1;
        if c.kill_every > 0 && self.steps.is_multiple_of(c.kill_every) && self.kill.is_none() {
            self.kill = Some(self.pick());
        }
        if c.stall_every > 0 && self.steps.is_multiple_of(c.stall_every) && self.stall.is_none() {
            self.stall = Some(self.pick());
        }
    }

    /// Whether a kill is due for `stage` now (then it is counted and cleared).
    pub fn take_kill(&mut self, stage: StageId) -> bool {
        let due = self.kill == Some(stage);
        if due {
            self.kill = None;
            self.kills_injected += 1;
        }
        due
    }

    /// Whether a stall is due for `stage` now (then it is counted and cleared).
    pub fn take_stall(&mut self, stage: StageId) -> bool {
        let due = self.stall == Some(stage);
        if due {
            self.stall = None;
            self.stalls_injected += 1;
        }
        due
    }
}
