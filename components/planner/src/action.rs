//! Action selection from the distance field (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`): the short-term goal on the
//! step-size ring, the heading rule and the camera-tilt rule.

use th_types::geometry::wrap_angle;
use th_types::map_view::MAP_BIT_EXPLORED;
use th_types::{Action, MapView};

use crate::config::PlannerConfig;

/// The chosen short-term goal (stg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShortTermGoal {
    /// Window cell of the stg.
    pub row: usize,
    pub col: usize,
    /// Whether the field descends from the agent towards it (no descent = L3MVN `replan`).
    pub descent: bool,
}

/// Picks the stg: the cell of the ring `S - 1 < |cell centre - agent| <= S` (S = step size,
/// measured from the agent's continuous position) with the lowest `field + cost` relative to the
/// agent cell, skipping cells whose drop per cell of distance is below `-max_descent_ratio`
/// (distance floored at S). `pos` is the agent's continuous window position (row, col).
/// When the agent cell itself is unreachable, the lowest finite ring cell is returned (a way
/// back into the reachable region), with `descent = true`. `None`: no finite ring cell.
pub fn short_term_goal(
    field: &[f32],
    rows: usize,
    cols: usize,
    pos: (f32, f32),
    cost: &dyn Fn(usize, usize) -> f32,
    cfg: &PlannerConfig,
) -> Option<ShortTermGoal> {
    let (ar, ac) = (pos.0.floor() as i64, pos.1.floor() as i64);
    let inside = |r: i64, c: i64| r >= 0 && c >= 0 && (r as usize) < rows && (c as usize) < cols;
    let value = |r: usize, c: usize| field[r * cols + c] + cost(r, c);
    let centre = if inside(ar, ac) {
        value(ar as usize, ac as usize)
    } else {
        f32::INFINITY
    };
    let s = cfg.step_size_cells as i64;
    let sf = s as f32;
    let mut best: Option<(f32, usize, usize)> = None;
    for dr in -s..=s {
        for dc in -s..=s {
            let (r, c) = (ar + dr, ac + dc);
            if !inside(r, c) {
                continue;
            }
            let d = ((r as f32 + 0.5 - pos.0).powi(2) + (c as f32 + 0.5 - pos.1).powi(2)).sqrt();
            if !(d > sf - 1.0 && d <= sf) {
                continue;
            }
            let (r, c) = (r as usize, c as usize);
            let v = value(r, c);
            if !v.is_finite() {
                continue;
            }
            let rel = if centre.is_finite() { v - centre } else { v };
            if centre.is_finite() && rel / d.max(sf) < -cfg.max_descent_ratio {
                continue;
            }
            if best.is_none_or(|(b, _, _)| rel < b) {
                best = Some((rel, r, c));
            }
        }
    }
    let (rel, row, col) = best?;
    let descent = if centre.is_finite() { rel < -1e-4 } else { true };
    Some(ShortTermGoal { row, col, descent })
}

/// The released code's obstacle-proximity cost at a window cell: `R*sqrt(2) - d`, d = Euclidean
/// distance to the nearest non-traversible cell within the (2R+1)^2 square; 0 when none is there
/// (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py` uses the FMM distance from obstacles and the map-wide maximum; this
/// local form has the same shape and needs only the cells around the agent).
pub fn proximity_cost(trav: &[u8], rows: usize, cols: usize, r: usize, c: usize, radius: u32) -> f32 {
    let rad = radius as i64;
    let mut best2 = i64::MAX;
    for dr in -rad..=rad {
        let rr = r as i64 + dr;
        if rr < 0 || rr as usize >= rows {
            continue;
        }
        for dc in -rad..=rad {
            let cc = c as i64 + dc;
            if cc < 0 || cc as usize >= cols {
                continue;
            }
            if trav[rr as usize * cols + cc as usize] == 0 {
                best2 = best2.min(dr * dr + dc * dc);
            }
        }
    }
    if best2 == i64::MAX {
        0.0
    } else {
        radius as f32 * std::f32::consts::SQRT_2 - (best2 as f32).sqrt()
    }
}

/// Heading rule: turn towards `target` when the heading error exceeds half the turn angle, else
/// go forward. Positions are (row, col) in cells; row grows with the episode frame's y and col
/// with x, so the bearing is atan2(d_row, d_col) and yaw is CCW (TURN_LEFT increases it).
pub fn heading_action(pos: (f32, f32), yaw: f32, target: (f32, f32), cfg: &PlannerConfig) -> Action {
    let bearing = (target.0 - pos.0).atan2(target.1 - pos.1);
    let rel = wrap_angle(bearing - yaw);
    let half = (cfg.turn_angle_deg * 0.5).to_radians();
    if rel > half {
        Action::TurnLeft
    } else if rel < -half {
        Action::TurnRight
    } else {
        Action::MoveForward
    }
}

/// Camera-tilt rule (released L3MVN `envs/utils/fmm_planner.py`, `agents/sem_exp.py`): probe `tilt_probe_cells` ahead along the heading;
/// unexplored and the camera can go lower -> LOOK_DOWN; explored and the camera is tilted down ->
/// LOOK_UP. The released code feeds degrees to sin/cos here (a bug, §15.3); we use radians.
/// `pos` is the agent's continuous global cell (row, col). `None` = no tilt change.
pub fn tilt_action(view: &MapView, pos: (f32, f32), yaw: f32, cfg: &PlannerConfig) -> Option<Action> {
    if !cfg.tilt_rule || !view.tilt_deg.is_finite() {
        return None;
    }
    let (s, c) = yaw.sin_cos();
    let k = cfg.tilt_probe_cells as f32;
    let (pr, pc) = ((pos.0 + k * s).floor() as i64, (pos.1 + k * c).floor() as i64);
    let size = view.size as i64;
    let lo_r = view.origin_row as i64;
    let lo_c = view.origin_col as i64;
    let pr = pr.clamp(lo_r, lo_r + size - 1);
    let pc = pc.clamp(lo_c, lo_c + size - 1);
    let explored = view.at_global(pr as i32, pc as i32) & MAP_BIT_EXPLORED != 0;
    let eps = 1e-3;
    if !explored && view.tilt_deg > cfg.tilt_min_deg + eps {
        Some(Action::LookDown)
    } else if explored && view.tilt_deg < cfg.tilt_max_deg - eps {
        Some(Action::LookUp)
    } else {
        None
    }
}
