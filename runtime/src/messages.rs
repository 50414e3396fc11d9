//! Fixed-size messages the stages exchange beyond th-types: false-target marks (policy →
//! mapping), the planner override (policy → planner), helper counters (policy → scheduler) and
//! the episode-end summary (environment → scheduler). All `#[repr(C)]`, `ZeroCopySend`, with
//! versioned type names; capacities are named constants and input over a capacity is an error.

use iceoryx2::prelude::*;
use th_types::{Action, CapacityError, EpisodeMetrics};

/// Most cells one false-target mark can carry (a 6.4 m² object region at 5 cm cells).
pub const MAX_FALSE_TARGET_CELLS: usize = 4096;
/// Most helper counters a [`PolicyStats`] can carry.
pub const MAX_HELPER_COUNTERS: usize = 48;
/// Longest helper counter name, bytes.
pub const MAX_COUNTER_NAME: usize = 32;
/// Most trajectory points an [`EpisodeEnd`] can carry (500 steps + the start, rounded up).
pub const MAX_TRAJECTORY: usize = 512;

/// Policy → mapping: move these global cells of `category` to the false-target channel.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::FalseTargetMarks.v1")]
pub struct FalseTargetMarks {
    pub episode: u64,
    pub step: u32,
    /// 1 when this message holds a mark (0 = nothing to do this step).
    pub valid: u8,
    /// [`th_types::Category`] id of the rejected detection.
    pub category: u8,
    pub _pad: [u8; 2],
    pub num_cells: u32,
    pub _pad2: u32,
    /// (row, col) global-map cells.
    pub cells: [[i32; 2]; MAX_FALSE_TARGET_CELLS],
}

impl FalseTargetMarks {
    pub fn new_boxed() -> Box<FalseTargetMarks> {
        bytemuck::zeroed_box()
    }

    pub fn clear(&mut self) {
        self.valid = 0;
        self.num_cells = 0;
    }

    pub fn cells(&self) -> &[[i32; 2]] {
        &self.cells[..(self.num_cells as usize).min(MAX_FALSE_TARGET_CELLS)]
    }

    /// Fills the message from cells; more than [`MAX_FALSE_TARGET_CELLS`] is an error.
    pub fn set(
        &mut self,
        episode: u64,
        step: u32,
        category: u8,
        cells: &[(i32, i32)],
    ) -> Result<(), CapacityError> {
        if cells.len() > MAX_FALSE_TARGET_CELLS {
            return Err(CapacityError::Exceeded {
                what: "false-target cells",
                got: cells.len(),
                max: MAX_FALSE_TARGET_CELLS,
            });
        }
        self.episode = episode;
        self.step = step;
        self.category = category;
        self.valid = 1;
        self.num_cells = cells.len() as u32;
        for (d, &(r, c)) in self.cells.iter_mut().zip(cells) {
            *d = [r, c];
        }
        Ok(())
    }

    /// Copies another message in place.
    pub fn copy_from(&mut self, o: &FalseTargetMarks) {
        self.episode = o.episode;
        self.step = o.step;
        self.valid = o.valid;
        self.category = o.category;
        self.num_cells = o.num_cells;
        let n = o.cells().len();
        self.cells[..n].copy_from_slice(&o.cells[..n]);
    }
}

impl core::fmt::Debug for FalseTargetMarks {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FalseTargetMarks")
            .field("step", &self.step)
            .field("valid", &self.valid)
            .field("category", &self.category)
            .field("num_cells", &self.num_cells)
            .finish_non_exhaustive()
    }
}

/// Policy → planner: replace this step's action (Collision Helper untrap routine, random-action
/// baseline).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::PlannerOverride.v1")]
pub struct PlannerOverride {
    pub episode: u64,
    pub step: u32,
    /// 1 when `action` replaces the planner's choice.
    pub active: u8,
    /// [`Action`] as u8.
    pub action: u8,
    /// 1 when the policy wrote a new long-term goal this step.
    pub new_goal: u8,
    pub _pad: u8,
}

impl PlannerOverride {
    /// The action that replaces the planner's, if any; an error for bytes that name none.
    pub fn action(&self) -> Result<Option<Action>, th_types::BadEnum> {
        match self.active {
            0 => Ok(None),
            1 => Action::from_u8(self.action).map(Some).ok_or(th_types::BadEnum {
                field: "PlannerOverride.action",
                what: "action (0 stop .. 5 look_down)",
                value: self.action,
            }),
            v => Err(th_types::BadEnum {
                field: "PlannerOverride.active",
                what: "flag (0 or 1)",
                value: v,
            }),
        }
    }
}

/// Policy → scheduler: this episode's helper counters by name.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::PolicyStats.v2")]
pub struct PolicyStats {
    pub episode: u64,
    pub num_counters: u32,
    pub _pad: u32,
    /// NUL-padded UTF-8 names.
    pub names: [[u8; MAX_COUNTER_NAME]; MAX_HELPER_COUNTERS],
    pub values: [u64; MAX_HELPER_COUNTERS],
}

impl Default for PolicyStats {
    fn default() -> Self {
        PolicyStats {
            episode: 0,
            num_counters: 0,
            _pad: 0,
            names: [[0; MAX_COUNTER_NAME]; MAX_HELPER_COUNTERS],
            values: [0; MAX_HELPER_COUNTERS],
        }
    }
}

impl PolicyStats {
    /// Fills from named counters; too many counters or a too-long name is an error.
    pub fn set<'a>(
        &mut self,
        episode: u64,
        counters: impl IntoIterator<Item = (&'a str, u64)>,
    ) -> Result<(), CapacityError> {
        self.episode = episode;
        self.num_counters = 0;
        for (name, v) in counters {
            let i = self.num_counters as usize;
            if i >= MAX_HELPER_COUNTERS {
                return Err(CapacityError::Exceeded {
                    what: "helper counters",
                    got: i + 1,
                    max: MAX_HELPER_COUNTERS,
                });
            }
            let b = name.as_bytes();
            if b.len() > MAX_COUNTER_NAME {
                return Err(CapacityError::Exceeded {
                    what: "helper counter name length",
                    got: b.len(),
                    max: MAX_COUNTER_NAME,
                });
            }
            self.names[i] = [0; MAX_COUNTER_NAME];
            self.names[i][..b.len()].copy_from_slice(b);
            self.values[i] = v;
            self.num_counters += 1;
        }
        Ok(())
    }

    /// The counters as (name, value); names that are not UTF-8 are skipped.
    pub fn counters(&self) -> impl Iterator<Item = (&str, u64)> + '_ {
        let n = (self.num_counters as usize).min(MAX_HELPER_COUNTERS);
        (0..n).filter_map(move |i| {
            let raw = &self.names[i];
            let len = raw.iter().position(|&b| b == 0).unwrap_or(MAX_COUNTER_NAME);
            std::str::from_utf8(&raw[..len]).ok().map(|s| (s, self.values[i]))
        })
    }
}

impl core::fmt::Debug for PolicyStats {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_map().entries(self.counters()).finish()
    }
}

/// [`EpisodeMetrics`] in a fixed layout.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::MetricsMsg.v1")]
pub struct MetricsMsg {
    pub success: u8,
    pub stop_called: u8,
    pub _pad: [u8; 2],
    pub steps: u32,
    pub spl: f32,
    pub soft_spl: f32,
    pub dtg: f32,
    pub start_dtg: f32,
    pub path_length: f32,
}

impl From<EpisodeMetrics> for MetricsMsg {
    fn from(m: EpisodeMetrics) -> Self {
        MetricsMsg {
            success: m.success as u8,
            stop_called: m.stop_called as u8,
            _pad: [0; 2],
            steps: m.steps,
            spl: m.spl,
            soft_spl: m.soft_spl,
            dtg: m.dtg,
            start_dtg: m.start_dtg,
            path_length: m.path_length,
        }
    }
}

impl From<MetricsMsg> for EpisodeMetrics {
    fn from(m: MetricsMsg) -> Self {
        EpisodeMetrics {
            success: m.success != 0,
            spl: m.spl,
            soft_spl: m.soft_spl,
            dtg: m.dtg,
            start_dtg: m.start_dtg,
            path_length: m.path_length,
            steps: m.steps,
            stop_called: m.stop_called != 0,
        }
    }
}

/// Environment → scheduler at the end of an episode: metrics, why it ended, the trajectory.
#[derive(Clone, Copy, ZeroCopySend, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
#[type_name("th::EpisodeEnd.v2")]
pub struct EpisodeEnd {
    pub episode: u64,
    pub scene_seed: u64,
    pub index: u32,
    /// Goal [`th_types::Category`] id.
    pub category: u8,
    /// [`crate::record::StopReason`] as u8 (see [`crate::record::StopReason::from_u8`]).
    pub stop_reason: u8,
    pub _pad: [u8; 2],
    pub metrics: MetricsMsg,
    pub num_points: u32,
    pub _pad2: u32,
    /// Failure analysis (ground truth, [`th_types::EndAnalysis`]): the nearest object's
    /// [`th_types::ObjectClass`] id, [`NO_OBJECT`] when none is known.
    pub nearest_class: u8,
    pub _pad3: [u8; 3],
    /// Metres to that object's box; `NaN` = not known (as the three fields after it).
    pub nearest_m: f32,
    pub clearance_m: f32,
    pub seen_area_m2: f32,
    pub floor_area_m2: f32,
    /// Ground-truth agent positions (world frame, metres) per step, start first.
    pub trajectory: [[f32; 2]; MAX_TRAJECTORY],
}

/// [`EpisodeEnd::nearest_class`] when no object is known.
pub const NO_OBJECT: u8 = u8::MAX;

impl Default for EpisodeEnd {
    fn default() -> Self {
        EpisodeEnd {
            episode: 0,
            scene_seed: 0,
            index: 0,
            category: 0,
            stop_reason: 0,
            _pad: [0; 2],
            metrics: MetricsMsg::default(),
            num_points: 0,
            _pad2: 0,
            nearest_class: NO_OBJECT,
            _pad3: [0; 3],
            nearest_m: f32::NAN,
            clearance_m: f32::NAN,
            seen_area_m2: f32::NAN,
            floor_area_m2: f32::NAN,
            trajectory: [[0.0; 2]; MAX_TRAJECTORY],
        }
    }
}

impl EpisodeEnd {
    /// The failure analysis fields as plain data.
    pub fn analysis(&self) -> th_types::EndAnalysis {
        let known = |x: f32| x.is_finite().then_some(x);
        th_types::EndAnalysis {
            nearest_class: (self.nearest_class != NO_OBJECT).then_some(self.nearest_class),
            nearest_m: known(self.nearest_m),
            clearance_m: known(self.clearance_m),
            seen_area_m2: known(self.seen_area_m2),
            floor_area_m2: known(self.floor_area_m2),
        }
    }

    pub fn set_analysis(&mut self, a: &th_types::EndAnalysis) {
        let or_nan = |x: Option<f32>| x.unwrap_or(f32::NAN);
        self.nearest_class = a.nearest_class.unwrap_or(NO_OBJECT);
        self.nearest_m = or_nan(a.nearest_m);
        self.clearance_m = or_nan(a.clearance_m);
        self.seen_area_m2 = or_nan(a.seen_area_m2);
        self.floor_area_m2 = or_nan(a.floor_area_m2);
    }

    pub fn trajectory(&self) -> &[[f32; 2]] {
        &self.trajectory[..(self.num_points as usize).min(MAX_TRAJECTORY)]
    }

    /// Sets the trajectory; more than [`MAX_TRAJECTORY`] points is an error.
    pub fn set_trajectory(&mut self, pts: &[[f32; 2]]) -> Result<(), CapacityError> {
        if pts.len() > MAX_TRAJECTORY {
            return Err(CapacityError::Exceeded {
                what: "trajectory points",
                got: pts.len(),
                max: MAX_TRAJECTORY,
            });
        }
        self.trajectory[..pts.len()].copy_from_slice(pts);
        self.num_points = pts.len() as u32;
        Ok(())
    }
}

impl core::fmt::Debug for EpisodeEnd {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("EpisodeEnd")
            .field("episode", &self.episode)
            .field("index", &self.index)
            .field("stop_reason", &self.stop_reason)
            .field("metrics", &self.metrics)
            .field("num_points", &self.num_points)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacities_are_errors() {
        let mut m = FalseTargetMarks::new_boxed();
        let cells: Vec<(i32, i32)> = (0..MAX_FALSE_TARGET_CELLS as i32 + 1).map(|i| (i, i)).collect();
        assert!(m.set(1, 2, 3, &cells).is_err());
        m.set(1, 2, 3, &cells[..10]).unwrap();
        assert_eq!(m.cells().len(), 10);
        let mut s = PolicyStats::default();
        s.set(1, [("a", 1), ("bb", 2)]).unwrap();
        assert_eq!(s.counters().collect::<Vec<_>>(), vec![("a", 1), ("bb", 2)]);
        let long = "x".repeat(MAX_COUNTER_NAME + 1);
        assert!(s.set(1, [(long.as_str(), 1)]).is_err());
        let mut e = Box::<EpisodeEnd>::default();
        assert!(e.set_trajectory(&vec![[0.0; 2]; MAX_TRAJECTORY + 1]).is_err());
        e.set_trajectory(&[[1.0, 2.0]]).unwrap();
        assert_eq!(e.trajectory(), &[[1.0, 2.0]]);
    }
}
