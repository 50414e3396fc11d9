//! Mergeable latency histograms (log-spaced buckets) with quantiles.

pub use crate::miss_watch::MissWatch;
use serde::{Deserialize, Serialize};

/// Buckets per decade of microseconds.
const PER_DECADE: f64 = 20.0;
/// Buckets cover 1 us .. 100 s.
const BUCKETS: usize = 8 * PER_DECADE as usize + 1;

/// Latency histogram in microseconds; merging two gives the histogram of the union.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyHistogram {
    pub counts: Vec<u64>,
    pub max_us: f64,
    pub total: u64,
    pub misses: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            counts: vec![0; BUCKETS],
            max_us: 0.0,
            total: 0,
            misses: 0,
        }
    }
}

impl LatencyHistogram {
    pub fn record_us(&mut self, us: f64) {
        let us = if us.is_finite() { us.max(0.0) } else { 0.0 };
        let b = if us <= 1.0 {
            0
        } else {
            ((us.log10() * PER_DECADE).round() as usize).min(BUCKETS - 1)
        };
        if self.counts.len() != BUCKETS {
            self.counts.resize(BUCKETS, 0);
        }
        self.counts[b] += 1;
        self.total += 1;
        self.max_us = self.max_us.max(us);
    }

    pub fn record_miss(&mut self) {
        self.misses += 1;
    }

    pub fn merge(&mut self, other: &LatencyHistogram) {
        if self.counts.len() != BUCKETS {
            self.counts.resize(BUCKETS, 0);
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += *b;
        }
        self.total += other.total;
        self.misses += other.misses;
        self.max_us = self.max_us.max(other.max_us);
    }

    /// Quantile `q` in [0, 1], microseconds (bucket centre; exact max for q = 1).
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        if q >= 1.0 {
            return self.max_us;
        }
        let target = (q.clamp(0.0, 1.0) * self.total as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= target {
                return 10f64.powf(i as f64 / PER_DECADE).min(self.max_us);
            }
        }
        self.max_us
    }
}

/// One deadline miss: which stage, at which step, how late.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeadlineMiss {
    pub stage: th_types::StageId,
    pub step: u32,
    pub lateness_ms: f64,
}

/// Per-stage latency histograms and misses of one episode (stage name keys, plus `step` for the
/// whole step end to end). Every stage deadline also feeds the run's [`MissWatch`] (shared by
/// the trackers of one run's episodes, see [`DeadlineTracker::watched`]).
#[derive(Debug, Clone, Default)]
pub struct DeadlineTracker {
    pub histograms: std::collections::BTreeMap<String, LatencyHistogram>,
    pub misses: Vec<DeadlineMiss>,
    watch: MissWatch,
}

/// Name of the end-to-end entry of a [`DeadlineTracker`].
pub const STEP_KEY: &str = "step";

impl DeadlineTracker {
    /// An empty tracker for the next episode of the run `watch` belongs to.
    pub fn watched(watch: &MissWatch) -> DeadlineTracker {
        DeadlineTracker {
            watch: watch.clone(),
            ..DeadlineTracker::default()
        }
    }

    /// Records a stage latency against its budget; a miss is counted, logged and returned.
    pub fn record(
        &mut self,
        stage: th_types::StageId,
        step: u32,
        elapsed_ms: f64,
        budget_ms: f64,
    ) -> Option<DeadlineMiss> {
        let h = self.histograms.entry(stage.name().to_string()).or_default();
        h.record_us(elapsed_ms * 1000.0);
        let missed = elapsed_ms > budget_ms;
        self.watch
            .observe_and_warn(stage, Some(elapsed_ms), budget_ms, missed);
        if missed {
            h.record_miss();
            let m = DeadlineMiss {
                stage,
                step,
                lateness_ms: elapsed_ms - budget_ms,
            };
            tracing::warn!(
                stage = stage.name(),
                step,
                lateness_ms = m.lateness_ms,
                "deadline miss"
            );
            self.misses.push(m);
            Some(m)
        } else {
            None
        }
    }

    /// Records a miss without a latency sample (a result that never arrived in time) against
    /// `budget_ms`.
    pub fn record_miss_only(
        &mut self,
        stage: th_types::StageId,
        step: u32,
        lateness_ms: f64,
        budget_ms: f64,
    ) {
        self.histograms
            .entry(stage.name().to_string())
            .or_default()
            .record_miss();
        self.watch.observe_and_warn(stage, None, budget_ms, true);
        tracing::warn!(stage = stage.name(), step, lateness_ms, "deadline miss");
        self.misses.push(DeadlineMiss {
            stage,
            step,
            lateness_ms,
        });
    }

    /// The latency of a late answer whose miss was recorded by [`Self::record_miss_only`].
    pub fn record_late_answer(&mut self, stage: th_types::StageId, elapsed_ms: f64) {
        self.histograms
            .entry(stage.name().to_string())
            .or_default()
            .record_us(elapsed_ms * 1000.0);
        self.watch.late_answer(stage, elapsed_ms);
    }

    /// Records the whole step's latency (and a miss past the step deadline).
    pub fn record_step(&mut self, elapsed_ms: f64, deadline_ms: f64) {
        let h = self.histograms.entry(STEP_KEY.to_string()).or_default();
        h.record_us(elapsed_ms * 1000.0);
        if elapsed_ms > deadline_ms {
            h.record_miss();
        }
    }

    /// Misses per stage name (every stage present, zeros included).
    pub fn miss_counts(&self) -> std::collections::BTreeMap<String, u32> {
        let mut m: std::collections::BTreeMap<String, u32> = th_types::StageId::ALL
            .iter()
            .map(|s| (s.name().to_string(), 0))
            .collect();
        for x in &self.misses {
            *m.entry(x.stage.name().to_string()).or_default() += 1;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_merge() {
        let mut a = LatencyHistogram::default();
        for i in 1..=1000 {
            a.record_us(i as f64);
        }
        let p50 = a.quantile_us(0.5);
        assert!((p50 - 500.0).abs() / 500.0 < 0.07, "p50 {p50}");
        assert_eq!(a.quantile_us(1.0), 1000.0);
        let mut b = LatencyHistogram::default();
        b.record_us(5000.0);
        b.record_miss();
        a.merge(&b);
        assert_eq!(a.total, 1001);
        assert_eq!(a.misses, 1);
        assert_eq!(a.max_us, 5000.0);
    }

    #[test]
    fn tracker_counts_misses() {
        let mut t = DeadlineTracker::default();
        assert!(t.record(th_types::StageId::Mapping, 3, 5.0, 10.0).is_none());
        let m = t.record(th_types::StageId::Mapping, 4, 12.5, 10.0).unwrap();
        assert!((m.lateness_ms - 2.5).abs() < 1e-9);
        assert_eq!(t.miss_counts()["mapping"], 1);
        assert_eq!(t.miss_counts()["planner"], 0);
        assert_eq!(t.histograms["mapping"].total, 2);
    }
}
