//! The Collision Helper (paper §IV-B-1) and the released code's untrap routine.
//!
//! Collision state (paper §IV-C-1): the last action was move_forward and the agent moved less than
//! 25 cm, or the local planner reports no feasible path. The helper then sends the agent to the
//! centroid of G_max, the largest 8-connected region of the navigable area (explored and
//! obstacle-free cells), or to the region's cell nearest that centroid when the centroid lies
//! outside it (a non-convex region).
//!
//! The untrap variant (released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`Stubborn's `UnTrapHelper`): after
//! `untrap_block_threshold` consecutive blocked forwards, the planner's action is overridden so the
//! agent alternates a turn and a forward; the first turn of a trap goes one way, later turns the
//! other way, and the parity flips for the next trap.

use crate::config::PolicyConfig;
use crate::regions::{largest_region, Region};
use th_types::map_view::{MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::{Action, MapView, Pose};

/// What the Collision Helper saw this step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CollisionEvent {
    /// The agent is in a collision state (and the consecutive-count requirement is met).
    pub fired: bool,
    /// A move_forward moved less than the threshold.
    pub blocked_forward: bool,
    /// The planner reported no path to the current goal.
    pub no_path: bool,
}

/// State of the Collision Helper over one episode.
#[derive(Debug, Clone)]
pub struct CollisionHelper {
    move_threshold_m: f32,
    min_consecutive: u32,
    on_no_path: bool,
    untrap_threshold: u32,
    untrap_move_m: f32,
    prev_pose: Option<Pose>,
    consecutive: u32,
    prev_blocked: u32,
    trap_parity: u64,
    turns_in_trap: u32,
}

impl CollisionHelper {
    pub fn new(cfg: &PolicyConfig) -> Self {
        CollisionHelper {
            move_threshold_m: (cfg.collision_move_threshold_m - cfg.collision_move_tolerance_m).max(0.0),
            min_consecutive: cfg.collision_min_consecutive.max(1),
            on_no_path: cfg.collision_on_no_path,
            untrap_threshold: cfg.untrap_block_threshold.max(1),
            untrap_move_m: cfg.untrap_block_move_m,
            prev_pose: None,
            consecutive: 0,
            prev_blocked: 0,
            trap_parity: 0,
            turns_in_trap: 0,
        }
    }

    /// Clears the per-episode state (the trap parity carries over, as in the released code).
    pub fn reset(&mut self) {
        self.prev_pose = None;
        self.consecutive = 0;
        self.prev_blocked = 0;
        self.turns_in_trap = 0;
    }

    /// Updates with this step's pose and the action that led to it; `has_goal` gates no_path
    /// (no goal yet means nothing to plan to).
    pub fn observe(
        &mut self,
        pose: Pose,
        last_action: Option<Action>,
        no_path: bool,
        has_goal: bool,
    ) -> CollisionEvent {
        let moved = self.prev_pose.map(|p| p.distance(&pose));
        self.prev_pose = Some(pose);
        let forward = last_action == Some(Action::MoveForward);
        let blocked_forward = forward && moved.is_some_and(|m| m < self.move_threshold_m);
        // Untrap bookkeeping (released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`): consecutive forwards moving < 0.10 m.
        if forward {
            if moved.is_some_and(|m| m < self.untrap_move_m) {
                self.prev_blocked += 1;
            } else {
                if self.prev_blocked >= self.untrap_threshold {
                    self.trap_parity += 1;
                    self.turns_in_trap = 0;
                }
                self.prev_blocked = 0;
            }
        }
        let no_path = self.on_no_path && no_path && has_goal;
        if blocked_forward || no_path {
            self.consecutive += 1;
        } else if forward {
            // A free forward ends a trap; turns neither prove nor disprove one.
            self.consecutive = 0;
        }
        CollisionEvent {
            fired: (blocked_forward || no_path) && self.consecutive >= self.min_consecutive,
            blocked_forward,
            no_path,
        }
    }

    /// The untrap override for the next action, if the agent is trapped: a turn after a forward,
    /// a forward after anything else.
    pub fn untrap_action(&mut self, last_action: Option<Action>) -> Option<Action> {
        if self.prev_blocked < self.untrap_threshold {
            return None;
        }
        if last_action == Some(Action::MoveForward) {
            self.turns_in_trap += 1;
            let first_left = self.trap_parity.is_multiple_of(2);
            let left = if self.turns_in_trap == 1 {
                first_left
            } else {
                !first_left
            };
            Some(if left { Action::TurnLeft } else { Action::TurnRight })
        } else {
            Some(Action::MoveForward)
        }
    }

    /// Consecutive blocked forwards counted by the untrap routine.
    pub fn blocked_forwards(&self) -> u32 {
        self.prev_blocked
    }
}

/// G_max: the largest 8-connected region of navigable cells (explored, obstacle-free) (Eq. 3).
pub fn navigable_gmax(map: &MapView) -> Region {
    largest_region(map, |_, b| b & MAP_BIT_EXPLORED != 0 && b & MAP_BIT_OBSTACLE == 0)
}

/// The Collision Helper's goal in global-map cells: the centroid of G_max (Eq. 4), or the
/// nearest cell of G_max when the centroid lies outside it. `None` when nothing is navigable.
pub fn gmax_goal(map: &MapView) -> Option<(i32, i32)> {
    let (r, c) = navigable_gmax(map).centroid_or_nearest()?;
    Some((map.origin_row + r as i32, map.origin_col + c as i32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_forward_and_no_path_fire() {
        let cfg = PolicyConfig::default();
        let mut h = CollisionHelper::new(&cfg);
        let p0 = Pose::new(0.0, 0.0, 0.0);
        assert!(!h.observe(p0, None, false, false).fired);
        // A full 0.25 m step is not a collision.
        assert!(
            !h.observe(Pose::new(0.25, 0.0, 0.0), Some(Action::MoveForward), false, true)
                .fired
        );
        // A 5 cm step is.
        let e = h.observe(Pose::new(0.30, 0.0, 0.0), Some(Action::MoveForward), false, true);
        assert!(e.fired && e.blocked_forward);
        // A blocked turn is not (turns do not move the agent).
        assert!(
            !h.observe(Pose::new(0.30, 0.0, 1.0), Some(Action::TurnLeft), false, true)
                .fired
        );
        // No path fires only with a goal.
        assert!(
            h.observe(Pose::new(0.30, 0.0, 1.0), Some(Action::TurnLeft), true, true)
                .fired
        );
        assert!(
            !h.observe(Pose::new(0.30, 0.0, 1.0), Some(Action::TurnLeft), true, false)
                .fired
        );
    }

    #[test]
    fn untrap_alternates_after_six_blocked_forwards() {
        let cfg = PolicyConfig::default();
        let mut h = CollisionHelper::new(&cfg);
        let p = Pose::new(1.0, 1.0, 0.0);
        h.observe(p, None, false, true);
        for _ in 0..5 {
            h.observe(p, Some(Action::MoveForward), false, true);
            assert_eq!(h.untrap_action(Some(Action::MoveForward)), None);
        }
        h.observe(p, Some(Action::MoveForward), false, true);
        assert_eq!(h.blocked_forwards(), 6);
        assert_eq!(h.untrap_action(Some(Action::MoveForward)), Some(Action::TurnLeft));
        assert_eq!(h.untrap_action(Some(Action::TurnLeft)), Some(Action::MoveForward));
        assert_eq!(
            h.untrap_action(Some(Action::MoveForward)),
            Some(Action::TurnRight)
        );
        // A successful forward ends the trap and flips the parity for the next one.
        h.observe(Pose::new(1.25, 1.0, 0.0), Some(Action::MoveForward), false, true);
        assert_eq!(h.untrap_action(Some(Action::MoveForward)), None);
        let q = Pose::new(1.25, 1.0, 0.0);
        for _ in 0..6 {
            h.observe(q, Some(Action::MoveForward), false, true);
        }
        assert_eq!(
            h.untrap_action(Some(Action::MoveForward)),
            Some(Action::TurnRight)
        );
    }
}
