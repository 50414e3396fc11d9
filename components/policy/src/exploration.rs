//! The Exploration Helper (paper §IV-B-2): put the LLM to sleep when its frontier goes stale.
//!
//! At a global evaluation, with d the distance from the agent (or, in the released code's
//! variant, the fixed window centre) to the current long-term goal (paper Eq. 5): if
//! d < dormant_threshold and F_LLM_t = F_LLM_{t-1}, the LLM sleeps for sleep_time steps. Steps
//! s .. s + sleep_time - 1 are asleep; at step s + sleep_time it wakes and is queried again.
//!
//! "Explore freely" while asleep means ([`crate::config::FreeExploreRule`]): by default the
//! frontier with the best cost-utility score S^CU (paper Eq. 1) other than the stale F_LLM
//! (a random window cell if there is none); or, as in the released code, a random goal.

/// State of the Exploration Helper over one episode.
#[derive(Debug, Clone, Default)]
pub struct ExplorationHelper {
    last_fllm: Option<(i32, i32)>,
    sleep_from: u32,
    sleep_until: Option<u32>,
    stale: Option<(i32, i32)>,
}

impl ExplorationHelper {
    pub fn reset(&mut self) {
        *self = ExplorationHelper::default();
    }

    /// Whether the LLM is asleep at `step`.
    pub fn is_asleep(&self, step: u32) -> bool {
        self.sleep_until
            .is_some_and(|u| step >= self.sleep_from && step < u)
    }

    /// Whether `step` is the step the LLM wakes up (an evaluation event).
    pub fn wakes_at(&self, step: u32) -> bool {
        self.sleep_until == Some(step)
    }

    /// The stale F_LLM the free exploration avoids.
    pub fn stale(&self) -> Option<(i32, i32)> {
        self.stale
    }

    /// Records this evaluation's F_LLM and decides whether the LLM goes to sleep: returns true
    /// when `d_m < dormant_m` and F_LLM moved at most `tolerance_cells` since the last update.
    pub fn update(
        &mut self,
        step: u32,
        fllm: Option<(i32, i32)>,
        d_m: f32,
        dormant_m: f32,
        tolerance_cells: u32,
        sleep_time: u32,
    ) -> bool {
        let unchanged = match (fllm, self.last_fllm) {
            (Some(a), Some(b)) => {
                (a.0 - b.0).unsigned_abs().max((a.1 - b.1).unsigned_abs()) <= tolerance_cells
            }
            _ => false,
        };
        self.last_fllm = fllm;
        if unchanged && d_m.is_finite() && d_m < dormant_m && sleep_time > 0 {
            self.sleep_from = step;
            self.sleep_until = Some(step.saturating_add(sleep_time));
            self.stale = fllm;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleeps_exactly_sleep_time_steps() {
        let mut e = ExplorationHelper::default();
        assert!(
            !e.update(0, Some((5, 5)), 0.1, 0.5, 0, 20),
            "no previous F_LLM yet"
        );
        assert!(!e.update(10, Some((6, 5)), 0.1, 0.5, 0, 20), "F_LLM changed");
        assert!(!e.update(20, Some((6, 5)), 0.9, 0.5, 0, 20), "too far");
        assert!(e.update(30, Some((6, 5)), 0.2, 0.5, 0, 20));
        let asleep = (0..100).filter(|&s| e.is_asleep(s)).count();
        assert_eq!(asleep, 20);
        assert!(e.is_asleep(30) && e.is_asleep(49) && !e.is_asleep(50));
        assert!(e.wakes_at(50));
        assert_eq!(e.stale(), Some((6, 5)));
    }
}
