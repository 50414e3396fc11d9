//! The three helpers on hand-made map views (issue 5, "Done when").

mod common;

use common::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use th_policy::config::{CollisionMode, Method};
use th_policy::{GlobalPolicy, PolicyConfig, SensorFrame, SimulatedVlm, StepInput, Verdict};
use th_types::map_view::MAP_BITS_FALSE_TARGET;
use th_types::{Action, Category, GoalKind, GtFrame, LongTermGoal, ObjectClass, PlannerStatus};

fn input<'a>(step: u32, map: &'a th_types::MapView, last: Option<Action>) -> StepInput<'a> {
    StepInput {
        step,
        map,
        last_action: last,
        planner: PlannerStatus::default(),
        seg: None,
        frame: SensorFrame::default(),
    }
}

/// A trapped agent in a small pocket; the big room's centroid is the goal.
#[test]
fn trapped_agent_gets_gmax_centroid() {
    let mut m = map(60, 45, 7);
    free_rect(&mut m, 10, 31, 10, 51); // G_max: rows 10..=30, cols 10..=50 -> centroid (20, 30)
    free_rect(&mut m, 43, 48, 5, 10); // the pocket around the agent
    wall_rect(&mut m, 42, 49, 4, 5);
    let mut p = policy(PolicyConfig::for_method(Method::Collision), Verdict::Yes);
    p.reset(Category::Bed, 1);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m, None), &mut g).unwrap();
    // move_forward that did not move: collision state.
    let d = p.step(&input(1, &m, Some(Action::MoveForward)), &mut g).unwrap();
    assert!(d.new_goal);
    assert_eq!(g.kind().unwrap(), GoalKind::CollisionCentroid);
    assert_eq!((g.row, g.col), (OR + 20, OC + 30));
    assert_eq!(p.stats().collision_states, 1);
    assert_eq!(p.stats().collision_goals, 1);
    // Held: the next blocked forward does not rewrite it.
    let d2 = p.step(&input(2, &m, Some(Action::MoveForward)), &mut g).unwrap();
    assert!(!d2.new_goal);
    assert_eq!(g.kind().unwrap(), GoalKind::CollisionCentroid);
}

/// A U-shaped region: the centroid lies in the hole, so the nearest region cell is used.
#[test]
fn non_convex_gmax_uses_nearest_cell() {
    let mut m = map(60, 5, 5);
    free_rect(&mut m, 10, 40, 10, 16); // left arm
    free_rect(&mut m, 10, 40, 34, 40); // right arm
    free_rect(&mut m, 34, 40, 16, 34); // bottom
    let mut p = policy(PolicyConfig::for_method(Method::Trihelper), Verdict::Yes);
    p.reset(Category::Bed, 1);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m, None), &mut g).unwrap();
    let mut st = input(1, &m, Some(Action::TurnLeft));
    st.planner.no_path = 1; // the planner found no path: also a collision state
    let d = p.step(&st, &mut g).unwrap();
    assert!(d.new_goal);
    assert_eq!(g.kind().unwrap(), GoalKind::CollisionCentroid);
    let (wr, wc) = ((g.row - OR) as usize, (g.col - OC) as usize);
    assert!(
        m.at(wr, wc) & th_types::map_view::MAP_BIT_EXPLORED != 0,
        "goal ({wr},{wc}) must be navigable"
    );
    let region = th_policy::navigable_gmax(&m);
    let (cr, cc) = region.centroid().unwrap();
    assert!(
        m.at(cr.round() as usize, cc.round() as usize) == 0,
        "centroid is outside the region"
    );
    let best = region
        .cells
        .iter()
        .map(|&(r, c)| (r as f64 - cr).powi(2) + (c as f64 - cc).powi(2))
        .fold(f64::INFINITY, f64::min);
    let got = (wr as f64 - cr).powi(2) + (wc as f64 - cc).powi(2);
    assert!((got - best).abs() < 1e-9);
    assert_eq!(p.stats().no_path_events, 1);
}

/// The untrap variant overrides actions after six blocked forwards.
#[test]
fn untrap_variant_overrides_actions() {
    let m = map(40, 20, 20);
    let mut cfg = PolicyConfig::for_method(Method::Collision);
    cfg.collision_mode = CollisionMode::Untrap;
    let mut p = policy(cfg, Verdict::Yes);
    p.reset(Category::Bed, 1);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m, None), &mut g).unwrap();
    for s in 1..6 {
        let d = p.step(&input(s, &m, Some(Action::MoveForward)), &mut g).unwrap();
        assert_eq!(d.action_override, None);
        assert_ne!(
            g.kind().unwrap(),
            GoalKind::CollisionCentroid,
            "untrap mode writes no centroid goal"
        );
    }
    let d = p.step(&input(6, &m, Some(Action::MoveForward)), &mut g).unwrap();
    assert_eq!(d.action_override, Some(Action::TurnLeft));
    let d = p.step(&input(7, &m, Some(Action::TurnLeft)), &mut g).unwrap();
    assert_eq!(d.action_override, Some(Action::MoveForward));
}

/// F_LLM unchanged and the agent within 0.5 m of it: the LLM sleeps exactly 20 steps.
#[test]
fn unchanged_goal_near_agent_sleeps_twenty_steps() {
    let mut m = map(80, 40, 40);
    free_rect(&mut m, 20, 60, 20, 60);
    m.push_frontier(frontier(42, 40, 5.0, 0.1, &[Category::ChestOfDrawers]))
        .unwrap(); // 10 cm away
    m.push_frontier(frontier(10, 10, 9.0, 3.0, &[])).unwrap();
    let calls = Arc::new(AtomicU64::new(0));
    let scorer = CountingScorer {
        p_objects: 0.9,
        calls: calls.clone(),
    };
    let cfg = PolicyConfig::for_method(Method::Exploration);
    let mut p =
        GlobalPolicy::with_parts(cfg, Box::new(scorer), None, Box::new(FixedVerifier(Verdict::Yes))).unwrap();
    p.reset(Category::Bed, 3);
    let mut g = LongTermGoal::new_boxed();
    let mut asleep = Vec::new();
    let mut calls_at = Vec::new();
    for s in 0..40 {
        let d = p.step(&input(s, &m, Some(Action::TurnLeft)), &mut g).unwrap();
        if s == 0 {
            assert!(d.new_goal);
            assert_eq!(g.kind().unwrap(), GoalKind::Frontier);
            assert_eq!((g.row, g.col), (OR + 42, OC + 40));
        }
        if s == 10 {
            assert!(d.new_goal, "sleep starts with a free-exploration goal");
            assert_eq!(g.kind().unwrap(), GoalKind::FreeExplore);
            assert_eq!(
                (g.row, g.col),
                (OR + 10, OC + 10),
                "best S^CU other than the stale F_LLM"
            );
        }
        if p.llm_asleep(s) {
            asleep.push(s);
        }
        calls_at.push(calls.load(Ordering::SeqCst));
    }
    assert_eq!(asleep.len(), 20, "asleep at {asleep:?}");
    assert_eq!((asleep[0], asleep[19]), (10, 29));
    assert_eq!(p.stats().sleeps, 1);
    assert_eq!(p.stats().sleep_steps, 20);
    // No LLM query while asleep; it is queried again on waking (step 30).
    assert_eq!(calls_at[11], calls_at[29]);
    assert!(calls_at[30] > calls_at[29]);
}

/// A rejected detection becomes a false-target mark, and after 400 steps the goal.
#[test]
fn rejected_detection_becomes_false_target_goal_after_400_steps() {
    let mut m = map(60, 30, 30);
    free_rect(&mut m, 10, 50, 10, 50);
    paint(&mut m, Category::Toilet, 12, 15, 40, 44); // what perception called a toilet
    m.push_frontier(frontier(45, 15, 4.0, 2.0, &[Category::Sink]))
        .unwrap();
    let seg = seg_with(Category::Toilet);
    // Ground truth under the mask: a cabinet (a named sensor model reads it, the policy does not).
    let mut gt = GtFrame::new_boxed();
    gt.width = 20;
    gt.height = 10;
    gt.class[..200].fill(ObjectClass::Cabinet as u8);
    let vlm = SimulatedVlm::new(1.0, 0.0, 0, 5);
    let cfg = PolicyConfig::for_method(Method::Detection);
    let mut p = GlobalPolicy::with_parts(cfg, Box::new(table()), None, Box::new(vlm)).unwrap();
    p.reset(Category::Toilet, 9);
    let mut g = LongTermGoal::new_boxed();
    let mut mark = None;
    for s in 0..=400u32 {
        // The mapping stage applies the mark from the step after it was emitted.
        if let Some(mk) = &mark {
            let mk: &th_policy::FalseTargetMark = mk;
            for &(r, c) in &mk.cells {
                let i = ((r - OR) * 60 + (c - OC)) as usize;
                m.cells[i] = (m.cells[i] & !th_types::map_view::category_bit(Category::Toilet.id()))
                    | MAP_BITS_FALSE_TARGET;
            }
        }
        let st = StepInput {
            seg: Some(&seg),
            frame: SensorFrame {
                obs: None,
                gt: Some(&gt),
            },
            ..input(s, &m, Some(Action::TurnLeft))
        };
        let d = p.step(&st, &mut g).unwrap();
        if s == 0 {
            let mk = d.false_target.clone().expect("rejected at once");
            assert_eq!(mk.category, Category::Toilet);
            assert_eq!(mk.cells.len(), 12);
            assert!(mk.cells.contains(&(OR + 12, OC + 40)));
            assert_eq!(mk.frame_bbox, [0, 0, 10, 10]);
            mark = Some(mk);
        } else {
            assert!(
                d.false_target.is_none(),
                "step {s}: the same false target is not re-asked"
            );
        }
        if s < 400 {
            assert_ne!(g.kind().unwrap(), GoalKind::FalseTarget, "step {s}");
            assert_ne!(g.kind().unwrap(), GoalKind::Target, "step {s}");
        }
    }
    assert_eq!(g.kind().unwrap(), GoalKind::FalseTarget);
    assert_eq!(g.has_mask, 1);
    assert!(g.mask_get(12, 40) && g.mask_get(14, 43) && !g.mask_get(30, 30));
    let st = p.stats();
    assert_eq!(
        (st.verifications_no, st.verifications_yes, st.false_target_marks),
        (1, 0, 1)
    );
    assert_eq!(st.false_target_fallbacks, 1);
    assert!(th_policy::HelperStats::counters(st)["false_target_fallbacks"] == 1);
}

/// A verified target is the goal; a collision on the approach still gets the G_max goal.
#[test]
fn verified_target_with_collision_on_approach() {
    let mut m = map(60, 30, 30);
    free_rect(&mut m, 10, 50, 10, 50);
    paint(&mut m, Category::Bed, 40, 44, 40, 46);
    paint(&mut m, Category::Bed, 12, 13, 12, 13); // a smaller blob: not the goal
    let seg = seg_with(Category::Bed);
    let mut p = policy(PolicyConfig::for_method(Method::Trihelper), Verdict::Yes);
    p.reset(Category::Bed, 2);
    let mut g = LongTermGoal::new_boxed();
    let st = StepInput {
        seg: Some(&seg),
        ..input(0, &m, None)
    };
    assert!(p.step(&st, &mut g).unwrap().new_goal);
    assert_eq!(g.kind().unwrap(), GoalKind::Target);
    assert!(g.mask_get(40, 40) && g.mask_get(43, 45) && !g.mask_get(12, 12));
    assert_eq!(p.stats().verifications_yes, 1);
    // A blocked forward on the approach.
    let d = p.step(&input(1, &m, Some(Action::MoveForward)), &mut g).unwrap();
    assert!(d.new_goal);
    assert_eq!(g.kind().unwrap(), GoalKind::CollisionCentroid);
    // After the hold (10 steps) the target is the goal again, without asking the verifier again.
    let mut last = GoalKind::None;
    for s in 2..13 {
        p.step(&input(s, &m, Some(Action::TurnLeft)), &mut g).unwrap();
        last = g.kind().unwrap();
    }
    assert_eq!(last, GoalKind::Target);
    assert_eq!(p.stats().verifications_yes, 1);
}
