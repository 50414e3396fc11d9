//! Configuration of the local policy (`[planner]` in `config/planner.toml`).
//!
//! `Default` holds the values of the paper (§IV-C-2: an FMM local policy) and, where the paper is
//! silent, those of the released TriHelper code (= L3MVN, released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`; L3MVN `agents/sem_exp.py`).

use serde::{Deserialize, Serialize};

use crate::error::PlannerError;

/// Discretisation order of the eikonal upwind scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FmmOrder {
    /// First-order upwind differences (scikit-fmm `order=1`).
    First,
    /// Second-order upwind differences where two upwind frozen cells exist (scikit-fmm `order=2`).
    Second,
}

impl FmmOrder {
    /// Order from its number (1 or 2).
    pub fn from_number(n: u8) -> Result<FmmOrder, PlannerError> {
        match n {
            1 => Ok(FmmOrder::First),
            2 => Ok(FmmOrder::Second),
            other => Err(PlannerError::Config(format!(
                "fmm_order must be 1 or 2, got {other}"
            ))),
        }
    }

    pub fn number(self) -> u8 {
        match self {
            FmmOrder::First => 1,
            FmmOrder::Second => 2,
        }
    }
}

/// Every constant of the local policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Side of the square planning window around the agent, cells; the plan never looks beyond it,
    /// so the cost per step does not grow with the map (L3MVN local map: 480 = 24 m at 5 cm).
    pub window_size: u32,
    /// Eikonal scheme order, 1 or 2 (the released code uses scikit-fmm's default, order 2; we
    /// default to 1, the paper does not say; released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`).
    pub fmm_order: u8,
    /// Radius of the disk the obstacles are dilated by, cells (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: disk(3) = 15 cm).
    pub obstacle_dilation_cells: u32,
    /// Half-width of the square the driven path is dilated by before it is forced free, cells
    /// (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 3x3 kernel -> 1).
    pub visited_dilation_cells: u32,
    /// Half-width of the square around the agent cell that is always free, cells (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 3x3 -> 1).
    pub agent_free_cells: u32,
    /// Add the released code's obstacle-proximity ("around") cost to the field before choosing the
    /// short-term goal (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`, L3MVN only; the paper is silent).
    pub proximity_cost: bool,
    /// Reach of the proximity cost from obstacles, cells (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 9x9 dilation -> 4).
    pub proximity_radius_cells: u32,
    /// Weight of the proximity cost (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 1).
    pub proximity_weight: f32,
    /// Radius of the disk an object (mask) goal is dilated by, cells (released L3MVN `agents/sem_exp.py`: disk(10) = 50 cm).
    pub object_goal_dilation_cells: u32,
    /// Radius of the disk a point goal (frontier, centroid, random) is dilated by, cells (the released
    /// code dilates every goal map with disk(10) in `_plan`, released L3MVN `agents/sem_exp.py`).
    pub point_goal_dilation_cells: u32,
    /// Forward step, cells: radius of the short-term-goal ring (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: step_size 5 = 25 cm).
    pub step_size_cells: u32,
    /// Short-term-goal cells whose descent per cell of Euclidean distance is below minus this ratio
    /// are forbidden (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: -1.5).
    pub max_descent_ratio: f32,
    /// The agent is "at" the goal region when its field value is below this, cells (released L3MVN `agents/sem_exp.py`: 5 = 25 cm).
    pub reach_cells: f32,
    /// Turn angle of the action space, degrees; the planner turns when the heading error exceeds
    /// half of it (released L3MVN `arguments.py`; L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 30 -> 15).
    pub turn_angle_deg: f32,
    /// Apply the camera-tilt rule (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`, L3MVN; the paper is silent).
    pub tilt_rule: bool,
    /// Distance ahead of the agent probed by the tilt rule, cells (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`: 5).
    pub tilt_probe_cells: u32,
    /// Lowest camera tilt, degrees (released L3MVN `arguments.py`: -60).
    pub tilt_min_deg: f32,
    /// Highest camera tilt, degrees (released L3MVN `arguments.py`: 0).
    pub tilt_max_deg: f32,
    /// Tilt change of one LOOK_UP/LOOK_DOWN, degrees (released L3MVN `arguments.py`: 30).
    pub tilt_step_deg: f32,
    /// Forced STOP once `replan_count` exceeds this (released L3MVN `agents/sem_exp.py`: L3MVN 26, TriHelper 50).
    pub replan_limit: u32,
    /// A FORWARD that moved less than this is a collision and stamps the collision map, metres
    /// (released L3MVN `agents/sem_exp.py`: 0.10; SemExp 0.20).
    pub collision_threshold_m: f32,
    /// A FORWARD that moved less than this along both x and y widens the stamp, metres
    /// (released L3MVN `agents/sem_exp.py`: 0.05).
    pub collision_still_m: f32,
    /// Growth of the stamp width per still collision, cells (released L3MVN `agents/sem_exp.py`: 2).
    pub collision_width_step: u32,
    /// Largest stamp width, cells (released L3MVN `agents/sem_exp.py`: 5).
    pub collision_width_max: u32,
    /// Stamp length and gap ahead of the agent, cells (released L3MVN `agents/sem_exp.py`: length 2, buf 4).
    pub collision_length_cells: u32,
    pub collision_buffer_cells: u32,
    /// Stamp length and gap once the width has reached `collision_width_max + collision_width_step`
    /// (released L3MVN `agents/sem_exp.py`: width 7 -> length 4, buf 3).
    pub collision_long_length_cells: u32,
    pub collision_long_buffer_cells: u32,
    /// Samples on the line from the last to the current cell marked as visited (released L3MVN `agents/sem_exp.py`: 25).
    pub visited_line_samples: u32,
    /// Half-width of that line, cells; it is dilated by `visited_dilation_cells` on top
    /// (released L3MVN `agents/sem_exp.py`: `visited_vis` drawn with half-width 1).
    pub visited_line_half_width: u32,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            window_size: 480,
            fmm_order: 1,
            obstacle_dilation_cells: 3,
            visited_dilation_cells: 1,
            agent_free_cells: 1,
            proximity_cost: true,
            proximity_radius_cells: 4,
            proximity_weight: 1.0,
            object_goal_dilation_cells: 10,
            point_goal_dilation_cells: 10,
            step_size_cells: 5,
            max_descent_ratio: 1.5,
            reach_cells: 5.0,
            turn_angle_deg: 30.0,
            tilt_rule: true,
            tilt_probe_cells: 5,
            tilt_min_deg: -60.0,
            tilt_max_deg: 0.0,
            tilt_step_deg: 30.0,
            replan_limit: 50,
            collision_threshold_m: 0.10,
            collision_still_m: 0.05,
            collision_width_step: 2,
            collision_width_max: 5,
            collision_length_cells: 2,
            collision_buffer_cells: 4,
            collision_long_length_cells: 4,
            collision_long_buffer_cells: 3,
            visited_line_samples: 25,
            visited_line_half_width: 1,
        }
    }
}

impl PlannerConfig {
    /// Parses a `[planner]` table (or a bare table of its keys) and validates it.
    pub fn from_toml(text: &str) -> Result<PlannerConfig, PlannerError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            planner: PlannerConfig,
        }
        let cfg = match toml::from_str::<File>(text) {
            Ok(f) => f.planner,
            Err(_) => toml::from_str::<PlannerConfig>(text)
                .map_err(|e| PlannerError::Config(format!("cannot parse the [planner] table: {e}")))?,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configured eikonal order.
    pub fn order(&self) -> Result<FmmOrder, PlannerError> {
        FmmOrder::from_number(self.fmm_order)
    }

    /// Checks ranges; the message names the key to fix.
    pub fn validate(&self) -> Result<(), PlannerError> {
        let bad = |m: String| Err(PlannerError::Config(m));
        self.order()?;
        if !(16..=4096).contains(&self.window_size) {
            return bad(format!(
                "window_size must be in 16..=4096 cells, got {}",
                self.window_size
            ));
        }
        if self.step_size_cells < 2 || self.step_size_cells > 50 {
            return bad(format!(
                "step_size_cells must be in 2..=50, got {}",
                self.step_size_cells
            ));
        }
        for (name, v) in [
            ("obstacle_dilation_cells", self.obstacle_dilation_cells),
            ("visited_dilation_cells", self.visited_dilation_cells),
            ("agent_free_cells", self.agent_free_cells),
            ("proximity_radius_cells", self.proximity_radius_cells),
            ("object_goal_dilation_cells", self.object_goal_dilation_cells),
            ("point_goal_dilation_cells", self.point_goal_dilation_cells),
            ("tilt_probe_cells", self.tilt_probe_cells),
            ("collision_length_cells", self.collision_length_cells),
            ("collision_buffer_cells", self.collision_buffer_cells),
            ("collision_long_length_cells", self.collision_long_length_cells),
            ("collision_long_buffer_cells", self.collision_long_buffer_cells),
            ("collision_width_max", self.collision_width_max),
            ("visited_line_half_width", self.visited_line_half_width),
        ] {
            if v > 64 {
                return bad(format!("{name} must be at most 64 cells, got {v}"));
            }
        }
        for (name, v) in [
            ("proximity_weight", self.proximity_weight),
            ("max_descent_ratio", self.max_descent_ratio),
            ("reach_cells", self.reach_cells),
            ("turn_angle_deg", self.turn_angle_deg),
            ("tilt_step_deg", self.tilt_step_deg),
            ("collision_threshold_m", self.collision_threshold_m),
            ("collision_still_m", self.collision_still_m),
        ] {
            if !v.is_finite() || v < 0.0 {
                return bad(format!("{name} must be a finite non-negative number, got {v}"));
            }
        }
        if !(self.turn_angle_deg > 0.0 && self.turn_angle_deg < 180.0) {
            return bad(format!(
                "turn_angle_deg must be in (0, 180), got {}",
                self.turn_angle_deg
            ));
        }
        if !(self.tilt_min_deg.is_finite()
            && self.tilt_max_deg.is_finite()
            && self.tilt_min_deg <= self.tilt_max_deg)
        {
            return bad("tilt_min_deg must be finite and <= tilt_max_deg".to_string());
        }
        if self.visited_line_samples == 0 || self.visited_line_samples > 1000 {
            return bad(format!(
                "visited_line_samples must be in 1..=1000, got {}",
                self.visited_line_samples
            ));
        }
        if self.collision_width_max == 0 {
            return bad("collision_width_max must be at least 1".to_string());
        }
        Ok(())
    }
}
