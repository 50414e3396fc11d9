//! A run-level watch on deadline misses: one warning on stderr per stage and run when a stage
//! misses most of its deadlines.
//!
//! Every miss is counted in the episode records and the deadline report, and logged at `warn`
//! level, but the default log filter shows errors only: a world (or an external peer) slower
//! than its budget otherwise misses every step in silence. The rule ([`MissWatch::observe`]):
//! once a stage has had at least [`WINDOW`] deadlines in the run, and more than half of its last
//! [`WINDOW`] were missed, the run prints one line naming the stage, its budget, its observed
//! p50 over those deadlines and the config key that raises the budget. Later misses of that stage
//! are counted as before and not warned about again.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use th_types::StageId;

/// Deadlines the rule looks back over (and the least a stage must have had before it warns).
pub const WINDOW: usize = 20;

/// One deadline of a stage: whether it was missed, and the latency when the answer is known.
#[derive(Debug, Clone, Copy)]
struct Sample {
    missed: bool,
    ms: Option<f64>,
}

#[derive(Debug, Clone, Default)]
struct StageWindow {
    recent: VecDeque<Sample>,
    warned: bool,
}

#[derive(Debug, Default)]
struct State {
    stages: [StageWindow; 5],
}

/// The warning of a stage that missed most of its recent deadlines.
#[derive(Debug, Clone, PartialEq)]
pub struct MissWarning {
    pub stage: StageId,
    /// The budget the misses were counted against, ms.
    pub budget_ms: f64,
    /// Misses among the last [`WINDOW`] deadlines.
    pub missed: usize,
    /// Median latency of those deadlines whose answer arrived (late ones included), ms; `None`
    /// when none arrived.
    pub p50_ms: Option<f64>,
}

impl MissWarning {
    /// The config key that raises this stage's miss budget.
    pub fn config_key(&self) -> &'static str {
        match self.stage {
            StageId::Environment => "runtime.budgets_ms.environment",
            StageId::Perception => "runtime.budgets_ms.perception",
            StageId::Mapping => "runtime.budgets_ms.mapping",
            // The decision's miss budget is policy_deadline_steps x step_deadline_ms.
            StageId::Policy => "runtime.policy_deadline_steps",
            StageId::Planner => "runtime.budgets_ms.planner",
        }
    }
}

impl std::fmt::Display for MissWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let stage = self.stage.name();
        write!(
            f,
            "warning: the {stage} stage missed {} of its last {WINDOW} deadlines (budget {:.1} ms",
            self.missed, self.budget_ms
        )?;
        match self.p50_ms {
            Some(p) => write!(f, ", observed p50 {p:.1} ms)")?,
            None => write!(f, ", no answer arrived)")?,
        }
        if self.stage == StageId::Environment {
            write!(f, "; with --env external this is the peer's whole reply")?;
        }
        let key = self.config_key();
        match (self.stage, self.p50_ms) {
            (StageId::Policy, _) => write!(f, "; raise `{key}` or `runtime.step_deadline_ms`")?,
            (_, Some(p)) => write!(
                f,
                "; raise `{key}` (e.g. --set {key}={}) or make the stage faster",
                suggested_budget_ms(p)
            )?,
            (_, None) => write!(f, "; raise `{key}` or make the stage faster")?,
        }
        write!(f, ". Further misses of this stage are counted, not warned about.")
    }
}

/// A budget with room above an observed p50: 1.5 x p50, rounded up to 5 ms.
fn suggested_budget_ms(p50_ms: f64) -> u64 {
    ((p50_ms * 1.5 / 5.0).ceil() as u64).max(1) * 5
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[(v.len() - 1) / 2])
}

/// The run-level watch. Clones share one state, so each episode's
/// [`crate::latency::DeadlineTracker`] of a run feeds the same watch.
#[derive(Debug, Clone, Default)]
pub struct MissWatch(Arc<Mutex<State>>);

impl MissWatch {
    /// Records one deadline of `stage` (`latency_ms`: `None` when no answer arrived in time)
    /// against `budget_ms`; returns the warning the first time the rule holds for the stage.
    pub fn observe(
        &self,
        stage: StageId,
        latency_ms: Option<f64>,
        budget_ms: f64,
        missed: bool,
    ) -> Option<MissWarning> {
        let mut st = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let w = &mut st.stages[stage as usize];
        if w.recent.len() == WINDOW {
            w.recent.pop_front();
        }
        w.recent.push_back(Sample {
            missed,
            ms: latency_ms,
        });
        let misses = w.recent.iter().filter(|s| s.missed).count();
        if w.warned || w.recent.len() < WINDOW || 2 * misses <= WINDOW {
            return None;
        }
        w.warned = true;
        Some(MissWarning {
            stage,
            budget_ms,
            missed: misses,
            p50_ms: median(w.recent.iter().filter_map(|s| s.ms).collect()),
        })
    }

    /// The latency of a deadline already recorded as missed without one (a late answer).
    pub fn late_answer(&self, stage: StageId, latency_ms: f64) {
        let mut st = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let w = &mut st.stages[stage as usize];
        if let Some(s) = w.recent.iter_mut().rev().find(|s| s.missed && s.ms.is_none()) {
            s.ms = Some(latency_ms);
        }
    }

    /// [`MissWatch::observe`], printing the warning on stderr.
    pub fn observe_and_warn(&self, stage: StageId, latency_ms: Option<f64>, budget_ms: f64, missed: bool) {
        if let Some(w) = self.observe(stage, latency_ms, budget_ms, missed) {
            // Printed, not logged: the default log filter shows errors only.
            eprintln!("{w}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `n` deadlines of `stage`: `late(i)` says whether deadline `i` is missed (latency 40
    /// ms against a 25 ms budget, else 10 ms); returns the index and warning of every warning.
    fn feed(
        w: &MissWatch,
        stage: StageId,
        n: usize,
        late: impl Fn(usize) -> bool,
    ) -> Vec<(usize, MissWarning)> {
        (0..n)
            .filter_map(|i| {
                let ms = if late(i) { 40.0 } else { 10.0 };
                w.observe(stage, Some(ms), 25.0, late(i)).map(|x| (i, x))
            })
            .collect()
    }

    #[test]
    fn a_stage_missing_every_deadline_warns_once_at_the_end_of_the_first_window() {
        let w = MissWatch::default();
        let warned = feed(&w, StageId::Environment, 500, |_| true);
        assert_eq!(warned.len(), 1, "{warned:?}");
        let (at, x) = &warned[0];
        assert_eq!(*at, WINDOW - 1, "not before {WINDOW} deadlines, and then at once");
        assert_eq!(x.missed, WINDOW);
        assert_eq!(x.p50_ms, Some(40.0));
        let text = x.to_string();
        for needle in [
            "environment",
            "budget 25.0 ms",
            "p50 40.0 ms",
            "runtime.budgets_ms.environment=60",
        ] {
            assert!(text.contains(needle), "{text} should name {needle}");
        }
    }

    #[test]
    fn half_or_fewer_misses_never_warn_and_more_than_half_does() {
        let w = MissWatch::default();
        // Exactly half of every window: no warning, however long.
        assert!(feed(&w, StageId::Mapping, 400, |i| i % 2 == 0).is_empty());
        // 11 of the next 20 deadlines late: more than half of the last 20.
        let warned = feed(&w, StageId::Mapping, 20, |i| i < 11);
        assert_eq!(warned.len(), 1, "{warned:?}");
        assert!(warned[0].1.missed > WINDOW / 2);
    }

    #[test]
    fn a_stage_that_becomes_slow_late_in_the_run_still_warns_and_stages_are_separate() {
        let w = MissWatch::default();
        assert!(feed(&w, StageId::Perception, 300, |_| false).is_empty());
        let warned = feed(&w, StageId::Perception, 30, |_| true);
        assert_eq!(
            warned.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
            vec![WINDOW / 2]
        );
        // Another stage has its own window and its own warning; clones share the state.
        let episode_two = w.clone();
        assert_eq!(feed(&episode_two, StageId::Planner, 25, |_| true).len(), 1);
        assert!(feed(&episode_two, StageId::Perception, 100, |_| true).is_empty());
    }

    #[test]
    fn unanswered_deadlines_count_and_late_answers_give_the_p50() {
        let w = MissWatch::default();
        let mut warning = None;
        for i in 0..WINDOW {
            warning = warning.or(w.observe(StageId::Environment, None, 25.0, true));
            if i % 2 == 0 {
                w.late_answer(StageId::Environment, 50.0);
            }
        }
        let x = warning.expect("20 unanswered deadlines warn");
        // The late answers of the even deadlines (10 of the 20) give the p50.
        assert_eq!(x.p50_ms, Some(50.0));
        let none = MissWatch::default();
        let y = (0..WINDOW)
            .find_map(|_| none.observe(StageId::Policy, None, 1000.0, true))
            .expect("warning");
        assert_eq!(y.p50_ms, None);
        let text = y.to_string();
        assert!(
            text.contains("no answer arrived") && text.contains("runtime.policy_deadline_steps"),
            "{text}"
        );
    }
}
