//! Per-episode counters of how often each helper fired (for the evaluation tables).

use std::collections::BTreeMap;

/// Helper counters of one episode; reset by [`crate::GlobalPolicy::reset`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HelperStats {
    /// Steps in a collision state (blocked forward or planner no_path), Collision Helper on.
    pub collision_states: u64,
    /// Of those, caused by the planner reporting no path.
    pub no_path_events: u64,
    /// G_max centroid goals written (paper Eq. 3-4).
    pub collision_goals: u64,
    /// Actions overridden by the untrap routine (released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`).
    pub untrap_overrides: u64,
    /// Times the Exploration Helper put the LLM to sleep.
    pub sleeps: u64,
    /// Steps spent with the LLM asleep.
    pub sleep_steps: u64,
    /// Free-exploration goals written while the LLM slept.
    pub free_explore_goals: u64,
    /// Verifier answers.
    pub verifications_yes: u64,
    pub verifications_no: u64,
    pub verifications_unknown: u64,
    /// Verifier calls that failed (treated as unknown).
    pub verifier_errors: u64,
    /// False-target marks emitted (each a rejected detection).
    pub false_target_marks: u64,
    /// Times a recorded false target became the goal after detection_threshold.
    pub false_target_fallbacks: u64,
    /// Target goals written (verified, or unverified without the Detection Helper).
    pub target_goals: u64,
    /// Frontier-scorer calls (P(F_i) queries).
    pub llm_queries: u64,
    /// Scorer failures answered by the table scorer instead.
    pub scorer_fallbacks: u64,
    /// Frontier goals written.
    pub frontier_goals: u64,
    /// Random goals written (random baseline or no frontier).
    pub random_goals: u64,
    /// All long-term goal updates.
    pub goal_updates: u64,
    /// Target-centric fusion: map objects tracked, frames that saw each one (summed), frames
    /// where one should have been visible and was not detected, commits and rejections.
    pub fusion_objects: u64,
    pub fusion_hits: u64,
    pub fusion_misses: u64,
    pub fusion_commits: u64,
    pub fusion_rejects: u64,
    /// Active second looks started, the steps they took, and how they ended: the object was
    /// decided, or the step budget ran out (docs/detection.md "The active second look").
    pub active_looks: u64,
    pub active_look_steps: u64,
    pub active_looks_decided: u64,
    pub active_looks_expired: u64,
}

impl HelperStats {
    /// The counters by name (stable snake_case keys).
    pub fn counters(&self) -> BTreeMap<String, u64> {
        let pairs = [
            ("collision_states", self.collision_states),
            ("no_path_events", self.no_path_events),
            ("collision_goals", self.collision_goals),
            ("untrap_overrides", self.untrap_overrides),
            ("sleeps", self.sleeps),
            ("sleep_steps", self.sleep_steps),
            ("free_explore_goals", self.free_explore_goals),
            ("verifications_yes", self.verifications_yes),
            ("verifications_no", self.verifications_no),
            ("verifications_unknown", self.verifications_unknown),
            ("verifier_errors", self.verifier_errors),
            ("false_target_marks", self.false_target_marks),
            ("false_target_fallbacks", self.false_target_fallbacks),
            ("target_goals", self.target_goals),
            ("llm_queries", self.llm_queries),
            ("scorer_fallbacks", self.scorer_fallbacks),
            ("frontier_goals", self.frontier_goals),
            ("random_goals", self.random_goals),
            ("goal_updates", self.goal_updates),
            ("fusion_objects", self.fusion_objects),
            ("fusion_hits", self.fusion_hits),
            ("fusion_misses", self.fusion_misses),
            ("fusion_commits", self.fusion_commits),
            ("fusion_rejects", self.fusion_rejects),
            ("active_looks", self.active_looks),
            ("active_look_steps", self.active_look_steps),
            ("active_looks_decided", self.active_looks_decided),
            ("active_looks_expired", self.active_looks_expired),
        ];
        pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn counters_have_all_keys() {
        let s = super::HelperStats {
            sleeps: 3,
            ..Default::default()
        };
        let c = s.counters();
        assert_eq!(c.len(), 28);
        assert_eq!(c["sleeps"], 3);
        assert_eq!(c["collision_states"], 0);
    }
}
