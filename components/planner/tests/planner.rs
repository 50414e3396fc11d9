//! LocalPlanner: actions at every heading, stop rule, replan counting, bad input.

mod common;

use common::*;
use std::f32::consts::PI;
use th_planner::{LocalPlanner, PlannerConfig, PlannerError};
use th_types::map_view::MAP_BIT_EXPLORED;
use th_types::{Action, ActionMsg, GoalKind, LongTermGoal};

fn planner(cfg: PlannerConfig) -> LocalPlanner {
    LocalPlanner::new(cfg).expect("valid config")
}

fn no_tilt() -> PlannerConfig {
    PlannerConfig {
        tilt_rule: false,
        ..PlannerConfig::default()
    }
}

/// 12 headings x 12 goal directions (all multiples of 30 degrees, so the heading error is never
/// within 15 degrees of the turn threshold): forward when aligned, else the turn that closes the
/// error (TURN_LEFT = counter-clockwise, towards +y = larger rows).
#[test]
fn action_at_every_heading() {
    let mut goal = LongTermGoal::new_boxed();
    // A 120-cell window keeps the 144 plans fast in debug builds.
    let mut p = planner(PlannerConfig {
        window_size: 120,
        ..no_tilt()
    });
    for h in 0..12i32 {
        let yaw = th_types::geometry::wrap_angle(h as f32 * PI / 6.0);
        let view = open_view(yaw);
        for g in 0..12i32 {
            let theta = g as f32 * PI / 6.0;
            let row = 480 + (40.0 * theta.sin()).round() as i32;
            let col = 480 + (40.0 * theta.cos()).round() as i32;
            goal.set_point(GoalKind::Frontier, row, col);
            p.reset(); // no collision test between these independent cases
            let mut out = ActionMsg::default();
            p.plan(&view, &goal, &mut out).expect("plan");
            let rel = (g - h).rem_euclid(12); // heading error in steps of 30 degrees
            let want: &[Action] = match rel {
                0 => &[Action::MoveForward],
                6 => &[Action::TurnLeft, Action::TurnRight],
                1..=5 => &[Action::TurnLeft],
                _ => &[Action::TurnRight],
            };
            assert!(
                want.contains(&out.action().unwrap()),
                "heading {}deg, goal at {}deg: got {:?}, want {want:?}",
                h * 30,
                g * 30,
                out.action().unwrap()
            );
            assert_eq!(out.status.no_path, 0);
            assert_eq!(out.status.reached, 0);
            let d = out.status.goal_distance_m;
            assert!(
                d > 1.0 && d < 2.1,
                "goal distance {d} m (40 cells minus the 10-cell dilation)"
            );
        }
    }
}

#[test]
fn stop_rule_depends_on_goal_kind_and_reach() {
    let view = open_view(0.0);
    let mut goal = LongTermGoal::new_boxed();
    let mut out = ActionMsg::default();
    // Goal region (radius 10) edge 4 cells from the agent: within reach (5 cells).
    for (kind, stop) in [
        (GoalKind::Target, true),
        (GoalKind::FalseTarget, true),
        (GoalKind::Frontier, false),
    ] {
        goal.set_point(kind, 480, 494);
        let mut p = planner(no_tilt());
        p.plan(&view, &goal, &mut out).expect("plan");
        assert_eq!(out.status.reached, 1, "{kind:?}");
        assert_eq!(
            out.action().unwrap() == Action::Stop,
            stop,
            "{kind:?}: {:?}",
            out.action().unwrap()
        );
        if !stop {
            assert_eq!(
                out.action().unwrap(),
                Action::MoveForward,
                "descent continues towards a non-target goal"
            );
        }
    }
    // 7 cells from the region: not reached yet.
    goal.set_point(GoalKind::Target, 480, 497);
    let mut p = planner(no_tilt());
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(
        (out.status.reached, out.action().unwrap()),
        (0, Action::MoveForward)
    );
    // A mask (object) goal 12 cells ahead (its 10-cell dilation reaches 2 cells from the agent)
    // stops. A fresh episode: the FORWARD above did not move the agent, which stamped a collision.
    p.reset();
    goal.begin_mask(GoalKind::Target, 240, 240, 480);
    goal.mask_set(480 - 240, 492 - 240);
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::Stop);
}

#[test]
fn enclosed_agent_counts_replans_then_stops() {
    let mut view = open_view(0.0);
    // A box of walls around the agent (inner side 21 cells), goal outside.
    obstacle_rect(&mut view, 465, 467, 465, 497);
    obstacle_rect(&mut view, 495, 497, 465, 497);
    obstacle_rect(&mut view, 465, 497, 465, 467);
    obstacle_rect(&mut view, 465, 497, 495, 497);
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 480, 560);
    let cfg = PlannerConfig {
        replan_limit: 3,
        ..no_tilt()
    };
    let mut p = planner(cfg);
    let mut out = ActionMsg::default();
    for step in 1..=4u32 {
        view.step = step;
        p.plan(&view, &goal, &mut out).expect("plan");
        assert_eq!(out.status.no_path, 1);
        assert_eq!(out.status.replan_count, step);
        assert_eq!(
            out.action().unwrap(),
            if step > 3 { Action::Stop } else { Action::TurnLeft },
            "step {step}"
        );
        assert!(out.status.goal_distance_m.is_infinite());
    }
    // Open a door: the path exists again and the counter resets.
    for r in 475..486 {
        for c in 495..497 {
            clear_bits(&mut view, r, c, th_types::map_view::MAP_BIT_OBSTACLE);
        }
    }
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!((out.status.no_path, out.status.replan_count), (0, 0));
    assert_eq!(out.action().unwrap(), Action::MoveForward);
}

#[test]
fn no_goal_turns_in_place() {
    let view = open_view(0.3);
    let goal = LongTermGoal::new_boxed(); // kind None
    let mut p = planner(PlannerConfig::default());
    let mut out = ActionMsg::default();
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::TurnLeft);
    assert_eq!(out.status.no_path, 0);
}

#[test]
fn bad_input_gives_typed_errors_and_a_safe_action() {
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 480, 520);
    let mut p = planner(PlannerConfig::default());
    let mut out = ActionMsg::default();
    let mut view = open_view(0.0);
    view.agent.x = f32::NAN;
    assert!(matches!(
        p.plan(&view, &goal, &mut out),
        Err(PlannerError::InvalidPose { .. })
    ));
    assert_eq!((out.action().unwrap(), out.status.no_path), (Action::TurnLeft, 1));
    let view = open_view(0.0);
    goal.set_point(GoalKind::Frontier, 5000, 10);
    assert!(matches!(
        p.plan(&view, &goal, &mut out),
        Err(PlannerError::GoalOutsideMap { .. })
    ));
    assert_eq!(out.action().unwrap(), Action::TurnLeft);
    goal.begin_mask(GoalKind::Target, 0, 0, 100); // mask far from the window, empty there
    goal.mask_set(3, 3);
    assert!(matches!(
        p.plan(&view, &goal, &mut out),
        Err(PlannerError::EmptyGoal)
    ));
    let mut view = open_view(0.0);
    set_agent(&mut view, 100, 100, 0.0); // outside the view window
    goal.set_point(GoalKind::Frontier, 480, 520);
    assert!(matches!(
        p.plan(&view, &goal, &mut out),
        Err(PlannerError::AgentOutsideWindow { .. })
    ));
    let mut view = open_view(0.0);
    view.size = 10_000;
    assert!(matches!(
        p.plan(&view, &goal, &mut out),
        Err(PlannerError::BadMapView(_))
    ));
    assert!(LocalPlanner::new(PlannerConfig {
        fmm_order: 3,
        ..PlannerConfig::default()
    })
    .is_err());
    // And the planner still works afterwards.
    let view = open_view(0.0);
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::MoveForward);
}

#[test]
fn far_goal_is_clamped_onto_a_small_window() {
    let view = open_view(0.0);
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 480, 900); // on the map, outside the view window
    let cfg = PlannerConfig {
        window_size: 120,
        ..no_tilt()
    };
    let mut p = planner(cfg);
    let mut out = ActionMsg::default();
    p.plan(&view, &goal, &mut out).expect("plan");
    let info = *p.last_plan().expect("info");
    assert!(info.goal_clamped);
    assert_eq!((info.window.rows, info.window.cols), (120, 120));
    assert_eq!((info.window.row0, info.window.col0), (420, 420));
    assert_eq!(p.last_field().dim(), (120, 120));
    assert_eq!(out.action().unwrap(), Action::MoveForward);
}

#[test]
fn tilt_rule_looks_down_at_unexplored_ground_and_up_again() {
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 520, 480); // straight ahead at yaw = +90 deg (+y = rows)
    let mut view = open_view(PI / 2.0);
    // The probe cell 5 cells ahead along the heading (rows + 5) is unexplored.
    clear_bits(&mut view, 485, 480, MAP_BIT_EXPLORED);
    let mut p = planner(PlannerConfig::default());
    let mut out = ActionMsg::default();
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::LookDown);
    // Same map, heading along +x: that probe cell is not ahead, nothing to look at.
    let mut view0 = open_view(0.0);
    clear_bits(&mut view0, 485, 480, MAP_BIT_EXPLORED);
    goal.set_point(GoalKind::Frontier, 480, 520);
    p.plan(&view0, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::MoveForward);
    // Ahead explored and the camera tilted down: look up.
    view0.tilt_deg = -30.0;
    p.plan(&view0, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::LookUp);
    // At the lowest tilt it does not look further down.
    view.tilt_deg = -60.0;
    goal.set_point(GoalKind::Frontier, 520, 480);
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::MoveForward);
}

#[test]
fn obstacle_ahead_is_avoided() {
    // Wall across the straight line to the goal with a gap to the left (+y): the agent must not
    // go forward into the wall; it turns towards the gap.
    let mut view = open_view(0.0);
    obstacle_rect(&mut view, 440, 500, 490, 493);
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 480, 540);
    let mut p = planner(no_tilt());
    let mut out = ActionMsg::default();
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::TurnLeft);
    let (sr, sc) = p.last_plan().expect("info").short_term_goal.expect("stg");
    assert!(
        sr > 480 && (sc - 480).abs() <= 5,
        "stg {sr},{sc} should lead towards the gap at +y"
    );
    let field = p.last_field();
    let win = p.last_plan().expect("info").window;
    let at = |r: i64, c: i64| field[[(r - win.row0) as usize, (c - win.col0) as usize]];
    assert!(at(470, 491).is_infinite(), "wall cells are not traversible");
    assert!(
        at(470, 488).is_infinite(),
        "cells within the 3-cell dilation are not traversible"
    );
    assert!(at(470, 486).is_finite());
    // The field from the agent (for frontier costs) is available too and is 0 at the agent.
    let geo = p.agent_distance_field(&view).expect("field");
    assert_eq!(geo.dim(), (480, 480));
    assert_eq!(geo[[240, 240]], 0.0);
}

#[test]
fn config_file_parses_and_matches_defaults() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/planner.toml"))
        .expect("config/planner.toml");
    let cfg = PlannerConfig::from_toml(&text).expect("parse");
    assert_eq!(cfg, PlannerConfig::default());
    assert!(PlannerConfig::from_toml("[planner]\nno_such_key = 1\n").is_err());
    assert!(PlannerConfig::from_toml("[planner]\nturn_angle_deg = -1.0\n").is_err());
}
