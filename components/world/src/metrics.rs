//! habitat-lab ObjectNav measures (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statisticshabitat-lab `tasks/nav/nav.py`):
//! Success, SPL, SoftSPL and DistanceToGoal, with the 500-step limit, plus SemExp's Gibson rule.

use th_types::EpisodeMetrics;

/// Success: stop called and DTG below the success distance (habitat `Success`, strict `<`).
pub fn success(stop_called: bool, dtg: f32, success_distance: f32) -> bool {
    stop_called && dtg < success_distance
}

/// SPL = S · d0 / max(d0, path length) (habitat `SPL`).
pub fn spl(success: bool, d0: f32, path_length: f32) -> f32 {
    if !(success && d0.is_finite() && d0 > 0.0) {
        return if success && d0 == 0.0 { 1.0 } else { 0.0 };
    }
    d0 / d0.max(path_length)
}

/// SoftSPL = max(0, 1 − dtg/d0) · d0 / max(d0, path length) (habitat `SoftSPL`).
pub fn soft_spl(dtg: f32, d0: f32, path_length: f32) -> f32 {
    if !(d0.is_finite() && d0 > 0.0) {
        return 0.0;
    }
    let progress = if dtg.is_finite() {
        (1.0 - dtg / d0).max(0.0)
    } else {
        0.0
    };
    progress * d0 / d0.max(path_length)
}

/// Running measures of one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeTracker {
    /// DTG at reset (for the Gibson rule: geodesic + the success radius, as SemExp).
    pub d0: f32,
    pub path_length: f32,
    pub steps: u32,
    pub stop_called: bool,
    /// Current DTG, metres.
    pub dtg: f32,
    /// Whether the current position satisfies the distance part of the success rule.
    pub in_success_zone: bool,
    last: [f32; 2],
}

impl EpisodeTracker {
    pub fn new(start: [f32; 2], d0: f32, dtg: f32, in_zone: bool) -> EpisodeTracker {
        EpisodeTracker {
            d0,
            path_length: 0.0,
            steps: 0,
            stop_called: false,
            dtg,
            in_success_zone: in_zone,
            last: start,
        }
    }

    /// Records one step: the new position (path length grows by the Euclidean displacement), its
    /// DTG and whether it is in the success zone, and whether the action was stop.
    pub fn record(&mut self, pos: [f32; 2], dtg: f32, in_zone: bool, stop: bool) {
        self.steps += 1;
        self.path_length += ((pos[0] - self.last[0]).powi(2) + (pos[1] - self.last[1]).powi(2)).sqrt();
        self.last = pos;
        self.dtg = dtg;
        self.in_success_zone = in_zone;
        self.stop_called |= stop;
    }

    /// Whether the episode is over (stop called or `max_steps` taken).
    pub fn done(&self, max_steps: u32) -> bool {
        self.stop_called || self.steps >= max_steps
    }

    /// The metrics so far.
    pub fn metrics(&self) -> EpisodeMetrics {
        let s = self.stop_called && self.in_success_zone;
        EpisodeMetrics {
            success: s,
            spl: spl(s, self.d0, self.path_length),
            soft_spl: soft_spl(self.dtg, self.d0, self.path_length),
            dtg: self.dtg,
            start_dtg: self.d0,
            path_length: self.path_length,
            steps: self.steps,
            stop_called: self.stop_called,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn success_is_strict_at_the_boundary() {
        assert!(!success(true, 0.1, 0.1));
        assert!(success(true, 0.0999, 0.1));
        assert!(!success(false, 0.0, 0.1), "no stop, no success");
    }

    #[test]
    fn spl_with_a_detour_and_soft_spl() {
        // d0 = 4 m, walked 5 m: SPL = 0.8.
        assert!((spl(true, 4.0, 5.0) - 0.8).abs() < 1e-6);
        // Shorter than d0 (cannot beat the geodesic) is capped at 1.
        assert_eq!(spl(true, 4.0, 3.9), 1.0);
        assert_eq!(spl(false, 4.0, 4.0), 0.0);
        // Wrong stop 1 m short after 6 m walked: SoftSPL = (1 - 1/4) * 4/6.
        assert!((soft_spl(1.0, 4.0, 6.0) - 0.5).abs() < 1e-6);
        assert_eq!(soft_spl(9.0, 4.0, 6.0), 0.0);
    }

    #[test]
    fn tracker_reports_dtg_after_a_wrong_stop_and_the_step_limit() {
        let mut t = EpisodeTracker::new([0.0, 0.0], 3.0, 3.0, false);
        t.record([1.0, 0.0], 2.0, false, false);
        t.record([1.0, 0.0], 2.0, false, true);
        let m = t.metrics();
        assert!(!m.success && m.stop_called && m.dtg == 2.0 && m.path_length == 1.0 && m.steps == 2);
        assert!(t.done(500));
        let mut t = EpisodeTracker::new([0.0, 0.0], 3.0, 3.0, false);
        for _ in 0..499 {
            t.record([0.0, 0.0], 3.0, false, false);
        }
        assert!(!t.done(500));
        t.record([0.0, 0.0], 3.0, true, false);
        assert!(
            t.done(500) && !t.metrics().success,
            "in the zone at the limit without stop: failure"
        );
    }
}
