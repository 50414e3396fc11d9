//! The policy's record of its current long-term goal, the writer of `LongTermGoal`, and the
//! map-view checks.

use crate::error::PolicyError;
use crate::regions::Region;
use th_types::{GoalKind, LongTermGoal, MapView, WINDOW_SIZE};

/// The goal last written (global cells), to detect real changes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Current {
    pub kind: GoalKind,
    pub row: i32,
    pub col: i32,
    pub cells: Vec<(i32, i32)>,
}

/// Writes a single-cell goal unless it equals `current`; returns whether it was written.
pub(crate) fn write_point(
    current: &mut Option<Current>,
    goal: &mut LongTermGoal,
    episode: u64,
    step: u32,
    kind: GoalKind,
    r: i32,
    c: i32,
) -> bool {
    let new = Current {
        kind,
        row: r,
        col: c,
        cells: Vec::new(),
    };
    if current.as_ref() == Some(&new) {
        return false;
    }
    goal.episode = episode;
    goal.step = step;
    goal.set_point(kind, r, c);
    *current = Some(new);
    true
}

/// Writes a region goal (mask over the map window, cell = centroid or nearest region cell) unless
/// it equals `current`; returns whether it was written.
pub(crate) fn write_region(
    current: &mut Option<Current>,
    goal: &mut LongTermGoal,
    episode: u64,
    step: u32,
    kind: GoalKind,
    map: &MapView,
    g: &Region,
) -> bool {
    let Some((rr, rc)) = g.centroid_or_nearest() else {
        return false;
    };
    let cells: Vec<(i32, i32)> = g
        .cells
        .iter()
        .map(|&(r, c)| (map.origin_row + r as i32, map.origin_col + c as i32))
        .collect();
    let new = Current {
        kind,
        row: map.origin_row + rr as i32,
        col: map.origin_col + rc as i32,
        cells,
    };
    if current.as_ref() == Some(&new) {
        return false;
    }
    goal.episode = episode;
    goal.step = step;
    goal.begin_mask(kind, map.origin_row, map.origin_col, map.size);
    for &(r, c) in &g.cells {
        goal.mask_set(r as usize, c as usize);
    }
    goal.row = new.row;
    goal.col = new.col;
    *current = Some(new);
    true
}

/// Euclidean distance between two cells, in cells.
pub(crate) fn cell_dist(r0: i32, c0: i32, r1: i32, c1: i32) -> f32 {
    (((r1 - r0) as f32).powi(2) + ((c1 - c0) as f32).powi(2)).sqrt()
}

/// Rejects map views the policy cannot read safely.
pub(crate) fn check_map(map: &MapView) -> Result<(), PolicyError> {
    if map.size == 0 || map.size as usize > WINDOW_SIZE {
        return Err(PolicyError::BadMap(format!(
            "window size {} not in 1..={WINDOW_SIZE}",
            map.size
        )));
    }
    let res = map.geometry.resolution_m;
    if !(res.is_finite() && res > 0.0) {
        return Err(PolicyError::BadMap(format!("resolution {res} m is not > 0")));
    }
    if !map.agent.is_finite() {
        return Err(PolicyError::BadMap(format!(
            "agent pose {:?} is not finite",
            map.agent
        )));
    }
    if map.num_frontiers as usize > th_types::MAX_FRONTIERS {
        return Err(PolicyError::BadMap(format!(
            "{} frontiers over capacity",
            map.num_frontiers
        )));
    }
    Ok(())
}
