//! The plan's early exit must not change the chosen action: random maps, random agent poses
//! and goals, planned with and without it.

use th_types::map_view::{MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE};
use th_types::stats::quantile;
use th_types::{ActionMsg, GoalKind, LongTermGoal, MapGeometry, MapView, Pose, WINDOW_SIZE};

use super::LocalPlanner;
use crate::config::PlannerConfig;

/// Small xorshift generator, so the test needs no extra dependency.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0 % n
    }
}

fn random_view(rng: &mut Rng, episode: u64) -> Box<MapView> {
    let mut v = MapView::new_boxed();
    v.episode = episode;
    v.size = WINDOW_SIZE as u32;
    v.origin_row = 240;
    v.origin_col = 240;
    v.geometry = MapGeometry::default();
    v.cells.fill(MAP_BIT_EXPLORED);
    let s = WINDOW_SIZE as u64;
    for _ in 0..60 {
        let (h, w) = (2 + rng.below(40), 2 + rng.below(40));
        let (r, c) = (rng.below(s - h), rng.below(s - w));
        for rr in r..r + h {
            for cc in c..c + w {
                v.cells[(rr * s + cc) as usize] |= MAP_BIT_OBSTACLE;
            }
        }
    }
    let (row, col) = (
        240 + 100 + rng.below(280) as i32,
        240 + 100 + rng.below(280) as i32,
    );
    let yaw = (rng.below(360) as f32).to_radians();
    let (x, y) = v.geometry.cell_centre(row as usize, col as usize);
    v.agent = Pose::new(x, y, yaw);
    v.agent_row = row;
    v.agent_col = col;
    v
}

#[test]
fn early_exit_does_not_change_the_action() {
    let mut rng = Rng(0xD1B5_4A32_D192_ED03);
    let (mut on, mut off) = (
        LocalPlanner::new(PlannerConfig::default()).expect("config"),
        LocalPlanner::new(PlannerConfig::default()).expect("config"),
    );
    off.set_early_exit(false);
    let (mut early, mut cases) = (0, 0);
    for k in 0..40 {
        let view = random_view(&mut rng, k);
        let mut goal = LongTermGoal::new_boxed();
        let (gr, gc) = (240 + rng.below(480) as i32, 240 + rng.below(480) as i32);
        goal.set_point(GoalKind::Frontier, gr, gc);
        let (mut a, mut b) = (ActionMsg::default(), ActionMsg::default());
        let ra = on.plan(&view, &goal, &mut a);
        let rb = off.plan(&view, &goal, &mut b);
        assert_eq!(ra.is_ok(), rb.is_ok(), "case {k}");
        assert_eq!(a.action, b.action, "case {k}: action differs with early exit");
        assert_eq!(a.status.no_path, b.status.no_path, "case {k}");
        assert_eq!(a.status.reached, b.status.reached, "case {k}");
        assert_eq!(
            a.status.goal_distance_m.to_bits(),
            b.status.goal_distance_m.to_bits()
        );
        let (pa, pb) = (on.last_plan().copied(), off.last_plan().copied());
        assert_eq!(
            pa.map(|p| p.short_term_goal),
            pb.map(|p| p.short_term_goal),
            "case {k}"
        );
        let (fa, fb) = (on.last_field(), off.last_field());
        assert_eq!(fa.dim(), fb.dim());
        assert!(
            fa.iter().zip(fb.iter()).all(|(x, y)| x == y),
            "case {k}: last_field differs"
        );
        if let (Some(pa), Some(pb)) = (pa, pb) {
            cases += 1;
            early += (pa.fmm.reachable < pb.fmm.reachable) as usize;
        }
    }
    assert!(
        early > 0 && cases > 20,
        "early exit stopped early in {early} of {cases} plans"
    );
}

/// Plan-step time with and without the early exit (run in release:
/// `cargo test --release -p th-planner --lib plan_step_time -- --ignored --nocapture`).
#[test]
#[ignore = "timing, run by hand in release"]
fn plan_step_time_with_and_without_early_exit() {
    let mut rng = Rng(77);
    let views: Vec<_> = (0..20).map(|k| random_view(&mut rng, 1000 + k)).collect();
    let goals: Vec<_> = (0..20)
        .map(|_| {
            let mut g = LongTermGoal::new_boxed();
            g.set_point(
                GoalKind::Frontier,
                240 + rng.below(480) as i32,
                240 + rng.below(480) as i32,
            );
            g
        })
        .collect();
    for early in [true, false] {
        let mut p = LocalPlanner::new(PlannerConfig::default()).expect("config");
        p.set_early_exit(early);
        let mut out = ActionMsg::default();
        let mut times = vec![];
        for _ in 0..5 {
            for (v, g) in views.iter().zip(&goals) {
                let t0 = std::time::Instant::now();
                let _ = p.plan(v, g, &mut out);
                times.push(th_types::clock::ms_since(t0));
            }
        }
        times.sort_by(f64::total_cmp);
        eprintln!(
            "plan step, early exit {early}: median {:.3} ms, p90 {:.3} ms over {} plans",
            quantile(&times, 0.5).unwrap_or(f64::NAN),
            quantile(&times, 0.9).unwrap_or(f64::NAN),
            times.len()
        );
    }
}

#[test]
fn reusing_an_unchanged_field_does_not_change_the_plan() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut on, mut off) = (
        LocalPlanner::new(PlannerConfig::default()).expect("config"),
        LocalPlanner::new(PlannerConfig::default()).expect("config"),
    );
    off.set_field_reuse(false);
    for k in 0..12 {
        let mut view = random_view(&mut rng, k);
        let mut goal = LongTermGoal::new_boxed();
        let (gr, gc) = (240 + rng.below(480) as i32, 240 + rng.below(480) as i32);
        goal.set_point(GoalKind::Frontier, gr, gc);
        for step in 0..5u32 {
            view.step = step;
            match step {
                // Turning in place: same cell, same map.
                1 | 2 => view.agent = Pose::new(view.agent.x, view.agent.y, view.agent.yaw + 0.52),
                // A new obstacle in the window: the traversible map changes.
                3 => {
                    let (r, c) = (rng.below(WINDOW_SIZE as u64), rng.below(WINDOW_SIZE as u64));
                    view.cells[(r * WINDOW_SIZE as u64 + c) as usize] |= MAP_BIT_OBSTACLE;
                }
                // Another goal.
                4 => goal.set_point(GoalKind::Frontier, gc, gr),
                _ => {}
            }
            let (mut a, mut b) = (ActionMsg::default(), ActionMsg::default());
            let ra = on.plan(&view, &goal, &mut a);
            let rb = off.plan(&view, &goal, &mut b);
            assert_eq!(ra.is_ok(), rb.is_ok(), "view {k} step {step}");
            assert_eq!(
                a.action, b.action,
                "view {k} step {step}: action differs with reuse"
            );
            assert_eq!(a.status.no_path, b.status.no_path);
            assert_eq!(
                a.status.goal_distance_m.to_bits(),
                b.status.goal_distance_m.to_bits()
            );
            let (pa, pb) = (on.last_plan().copied(), off.last_plan().copied());
            assert_eq!(pa.map(|p| p.short_term_goal), pb.map(|p| p.short_term_goal));
            assert!(pb.is_none_or(|p| !p.field_reused), "reuse off never reuses");
            let (fa, fb) = (on.last_field(), off.last_field());
            assert!(
                fa.iter().zip(fb.iter()).all(|(x, y)| x.to_bits() == y.to_bits()),
                "view {k} step {step}"
            );
        }
    }
    let (solves, reuses) = on.field_reuse();
    assert!(reuses > 0 && solves >= 12, "reused {reuses}, solved {solves}");
    assert_eq!(off.field_reuse().1, 0);
}
