//! The habitat ObjectNav agent: a cylinder (radius 0.18 m, height 0.88 m) on the navigation grid,
//! with the six discrete actions.
//!
//! No sliding (habitat `allow_sliding: False`). **Contact rule:** a move_forward marches along the
//! heading in 1 cm increments and stops at the last position whose grid cell is navigable (the
//! grid already holds the agent radius), so a blocked move brings the agent up to contact and
//! reports `collided`; it never moves sideways.

use crate::navgrid::NavGrid;
use th_types::geometry::wrap_angle;
use th_types::{Action, Pose};

/// Increment of the contact march, metres.
pub const MARCH_STEP_M: f32 = 0.01;

/// Parameters of the action space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionSpace {
    pub forward_m: f32,
    pub turn_rad: f32,
    pub tilt_deg: f32,
    pub min_tilt_deg: f32,
    pub max_tilt_deg: f32,
}

/// Where the agent is, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentState {
    /// World x, y of the cylinder axis, metres.
    pub position: [f32; 2],
    /// Heading, radians CCW from world +x.
    pub yaw: f32,
    /// Camera tilt, degrees (0 level, negative down).
    pub tilt_deg: f32,
}

/// What one action did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionOutcome {
    /// Distance actually moved, metres.
    pub moved_m: f32,
    /// A move_forward moved less than asked.
    pub collided: bool,
    /// The action was stop.
    pub stop: bool,
}

impl AgentState {
    /// Applies `action` (see the module doc for the contact rule).
    pub fn apply(&mut self, action: Action, space: &ActionSpace, grid: &NavGrid) -> ActionOutcome {
        let mut out = ActionOutcome {
            moved_m: 0.0,
            collided: false,
            stop: false,
        };
        match action {
            Action::Stop => out.stop = true,
            Action::TurnLeft => self.yaw = wrap_angle(self.yaw + space.turn_rad),
            Action::TurnRight => self.yaw = wrap_angle(self.yaw - space.turn_rad),
            Action::LookUp => self.tilt_deg = (self.tilt_deg + space.tilt_deg).min(space.max_tilt_deg),
            Action::LookDown => self.tilt_deg = (self.tilt_deg - space.tilt_deg).max(space.min_tilt_deg),
            Action::MoveForward => {
                let (dx, dy) = (self.yaw.cos(), self.yaw.sin());
                let n = (space.forward_m / MARCH_STEP_M).ceil().max(1.0) as usize;
                let step = space.forward_m / n as f32;
                let mut last = self.position;
                let mut moved = 0.0;
                for k in 1..=n {
                    let d = step * k as f32;
                    let p = [self.position[0] + dx * d, self.position[1] + dy * d];
                    if !grid.is_navigable(p) {
                        out.collided = true;
                        break;
                    }
                    last = p;
                    moved = d;
                }
                self.position = last;
                out.moved_m = moved;
            }
        }
        out
    }

    /// GPS + compass relative to the episode start: x along the start heading, y to its left,
    /// yaw CCW from the start heading.
    pub fn relative_pose(&self, start: &AgentState) -> Pose {
        let (dx, dy) = (
            self.position[0] - start.position[0],
            self.position[1] - start.position[1],
        );
        let (c, s) = (start.yaw.cos(), start.yaw.sin());
        Pose::new(c * dx + s * dy, -s * dx + c * dy, self.yaw - start.yaw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navgrid::{NavGrid, NavGridConfig};

    fn space() -> ActionSpace {
        ActionSpace {
            forward_m: 0.25,
            turn_rad: 30f32.to_radians(),
            tilt_deg: 30.0,
            min_tilt_deg: -60.0,
            max_tilt_deg: 30.0,
        }
    }

    #[test]
    fn blocked_forward_stops_at_contact_without_sliding() {
        // Room 6 x 4 m: the wall at x = 6 is inflated to x = 5.82.
        let g = NavGrid::build(&crate::navgrid::tests::room(&[]), NavGridConfig::default());
        // Heading 20° off the wall normal: with sliding the agent would slide along y.
        let mut a = AgentState {
            position: [5.70, 2.0],
            yaw: 20f32.to_radians(),
            tilt_deg: 0.0,
        };
        let out = a.apply(Action::MoveForward, &space(), &g);
        assert!(out.collided && out.moved_m < 0.25 && out.moved_m > 0.0, "{out:?}");
        // Moved only along the heading.
        let dir = ((a.position[1] - 2.0) / (a.position[0] - 5.70)).atan();
        assert!((dir - 20f32.to_radians()).abs() < 1e-3);
        assert!(g.is_navigable(a.position));
        // Within one march increment (plus a cell) of the blocked region.
        let p_next = [
            a.position[0] + 0.02 * a.yaw.cos(),
            a.position[1] + 0.02 * a.yaw.sin(),
        ];
        assert!(!g.is_navigable(p_next));
        // Against the wall: nothing moves at all, still a collision.
        let before = a.position;
        let out = a.apply(Action::MoveForward, &space(), &g);
        assert!(out.collided && a.position == before);
        // Free move.
        let mut b = AgentState {
            position: [2.0, 2.0],
            yaw: 0.0,
            tilt_deg: 0.0,
        };
        let out = b.apply(Action::MoveForward, &space(), &g);
        assert!(!out.collided && (b.position[0] - 2.25).abs() < 1e-5);
    }

    #[test]
    fn turns_tilts_and_relative_pose() {
        let g = NavGrid::build(&crate::navgrid::tests::room(&[]), NavGridConfig::default());
        let start = AgentState {
            position: [2.0, 2.0],
            yaw: std::f32::consts::FRAC_PI_2,
            tilt_deg: 0.0,
        };
        let mut a = start;
        for _ in 0..4 {
            a.apply(Action::LookDown, &space(), &g);
        }
        assert_eq!(a.tilt_deg, -60.0);
        for _ in 0..4 {
            a.apply(Action::LookUp, &space(), &g);
        }
        assert_eq!(a.tilt_deg, 30.0);
        a.apply(Action::MoveForward, &space(), &g); // world +y = start heading
        a.apply(Action::TurnLeft, &space(), &g);
        let p = a.relative_pose(&start);
        assert!((p.x - 0.25).abs() < 1e-5 && p.y.abs() < 1e-5, "{p:?}");
        assert!((p.yaw - 30f32.to_radians()).abs() < 1e-5);
        let out = a.apply(Action::Stop, &space(), &g);
        assert!(out.stop && !out.collided);
    }
}
