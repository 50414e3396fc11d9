//! Collision-map stamping geometry (released L3MVN `agents/sem_exp.py`) and its use by the planner.

mod common;

use common::*;
use std::f32::consts::PI;
use th_planner::collision::CollisionTracker;
use th_planner::grid::GlobalGrid;
use th_planner::{LocalPlanner, PlannerConfig};
use th_types::{Action, ActionMsg, GoalKind, LongTermGoal, Pose};

fn stamped(map: &GlobalGrid) -> Vec<(i64, i64)> {
    let mut v = vec![];
    for r in 440..520 {
        for c in 440..520 {
            if map.get(r, c) {
                v.push((r, c));
            }
        }
    }
    v
}

fn rect(r0: i64, r1: i64, c0: i64, c1: i64) -> Vec<(i64, i64)> {
    let mut v = vec![];
    for r in r0..=r1 {
        for c in c0..=c1 {
            v.push((r, c));
        }
    }
    v
}

#[test]
fn stamp_grows_from_3_to_5_wide_then_long_and_close() {
    let g = geometry();
    let cfg = PlannerConfig::default();
    let (x, y) = g.cell_centre(480, 480);
    let p = Pose::new(x, y, 0.0);
    let mut t = CollisionTracker::default();
    let mut map = GlobalGrid::default();
    map.ensure(960, 960);
    // 1st still collision: width 1 + 2 = 3, length 2, 4 cells ahead (+x = cols).
    assert!(t.check(&p, &p, &g, &mut map, &cfg));
    assert_eq!(stamped(&map), rect(479, 481, 484, 485));
    // 2nd: width 5.
    map.clear();
    assert!(t.check(&p, &p, &g, &mut map, &cfg));
    assert_eq!(stamped(&map), rect(478, 482, 484, 485));
    // 3rd: width reaches 7 -> length 4, buffer 3, width capped at 5.
    map.clear();
    assert!(t.check(&p, &p, &g, &mut map, &cfg));
    assert_eq!(stamped(&map), rect(478, 482, 483, 486));
    assert_eq!(t.stamps, 3);
    // A real move resets the width and stamps nothing.
    map.clear();
    let q = Pose::new(x + 0.25, y, 0.0);
    assert!(!t.check(&p, &q, &g, &mut map, &cfg));
    assert_eq!((t.col_width, map.count()), (1, 0));
    // A short slide (0.06 m along x, under 0.10 m): stamp with width 1.
    let q = Pose::new(x + 0.06, y, 0.0);
    assert!(t.check(&p, &q, &g, &mut map, &cfg));
    assert_eq!(stamped(&map), rect(480, 480, 484, 485));
}

#[test]
fn stamp_follows_the_heading() {
    let g = geometry();
    let cfg = PlannerConfig::default();
    let (x, y) = g.cell_centre(480, 480);
    // Facing +y (rows grow): the block lies 4..5 rows ahead, 3 wide across the columns.
    let p = Pose::new(x, y, PI / 2.0);
    let mut t = CollisionTracker::default();
    let mut map = GlobalGrid::default();
    map.ensure(960, 960);
    t.check(&p, &p, &g, &mut map, &cfg);
    assert_eq!(stamped(&map), rect(484, 485, 479, 481));
    // Facing -x.
    map.clear();
    t.reset();
    let p = Pose::new(x, y, PI);
    t.check(&p, &p, &g, &mut map, &cfg);
    assert_eq!(stamped(&map), rect(479, 481, 475, 476));
}

#[test]
fn planner_stamps_after_a_blocked_forward_and_resets_per_episode() {
    let cfg = PlannerConfig {
        tilt_rule: false,
        ..PlannerConfig::default()
    };
    let mut p = LocalPlanner::new(cfg).expect("config");
    let mut view = open_view(0.0);
    let mut goal = LongTermGoal::new_boxed();
    goal.set_point(GoalKind::Frontier, 480, 560);
    let mut out = ActionMsg::default();
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.action().unwrap(), Action::MoveForward);
    // The forward did not move the agent: the next plan stamps the cells ahead.
    view.step = 1;
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.status.collisions, 1);
    assert!(p.collision_map().get(480, 484) && p.collision_map().get(481, 485));
    let win = p.last_plan().expect("info").window;
    let trav = p.last_traversible();
    assert_eq!(
        trav[(480 - win.row0 as usize) * win.cols + (484 - win.col0 as usize)],
        0
    );
    assert!(
        out.action().unwrap() != Action::MoveForward,
        "does not drive into the stamped cells"
    );
    // A new episode id clears the collision map.
    view.episode = 2;
    p.plan(&view, &goal, &mut out).expect("plan");
    assert_eq!(out.status.collisions, 0);
    assert!(!p.collision_map().get(480, 484));
}
