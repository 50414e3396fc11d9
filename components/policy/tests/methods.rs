//! Each method switch gives its configured behaviour; configs load; bad input is an error.

mod common;

use common::*;
use th_policy::config::{Method, RandomMode, ScorerKind};
use th_policy::{
    GlobalPolicy, HttpLlmScorer, PolicyConfig, PolicyError, PriorTable, SensorFrame, StepInput, Verdict,
};
use th_types::{Action, Category, GoalKind, LongTermGoal, MapView, PlannerStatus};

fn input(step: u32, map: &MapView) -> StepInput<'_> {
    StepInput {
        step,
        map,
        last_action: Some(Action::TurnLeft),
        planner: PlannerStatus::default(),
        seg: None,
        frame: SensorFrame::default(),
    }
}

fn two_frontier_map() -> Box<MapView> {
    let mut m = map(80, 40, 40);
    free_rect(&mut m, 10, 70, 10, 70);
    // Near, small, no objects; far, big, bathroom objects.
    m.push_frontier(frontier(40, 50, 2.0, 0.5, &[])).unwrap();
    m.push_frontier(frontier(10, 70, 9.0, 4.0, &[Category::Sink, Category::Bathtub]))
        .unwrap();
    m
}

#[test]
fn fbe_picks_the_nearest_frontier() {
    let m = two_frontier_map();
    let mut p = policy(PolicyConfig::for_method(Method::Fbe), Verdict::Yes);
    p.reset(Category::Toilet, 1);
    let mut g = LongTermGoal::new_boxed();
    assert!(p.step(&input(0, &m), &mut g).unwrap().new_goal);
    assert_eq!(
        (g.kind().unwrap(), g.row, g.col),
        (GoalKind::Frontier, OR + 40, OC + 50)
    );
    assert_eq!(p.stats().llm_queries, 0);
}

#[test]
fn l3mvn_picks_the_language_frontier() {
    let m = two_frontier_map();
    let mut p = policy(PolicyConfig::for_method(Method::L3mvn), Verdict::Yes);
    p.reset(Category::Toilet, 1);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m), &mut g).unwrap();
    assert_eq!(
        (g.kind().unwrap(), g.row, g.col),
        (GoalKind::Frontier, OR + 10, OC + 70),
        "bathroom frontier for toilet"
    );
    assert_eq!(p.stats().llm_queries, 1);
    // Cadence: no re-evaluation before step 10.
    for s in 1..10 {
        assert!(!p.step(&input(s, &m), &mut g).unwrap().new_goal);
    }
    assert_eq!(p.stats().llm_queries, 1);
    p.step(&input(10, &m), &mut g).unwrap();
    assert_eq!(p.stats().llm_queries, 2);
}

#[test]
fn l3mvn_goes_straight_to_an_unverified_target() {
    let mut m = two_frontier_map();
    paint(&mut m, Category::Toilet, 20, 23, 20, 23);
    // The verifier would say no, but L3MVN has no Detection Helper.
    let mut p = policy(PolicyConfig::for_method(Method::L3mvn), Verdict::No);
    p.reset(Category::Toilet, 1);
    let mut g = LongTermGoal::new_boxed();
    let seg = seg_with(Category::Toilet);
    let st = StepInput {
        seg: Some(&seg),
        ..input(0, &m)
    };
    let d = p.step(&st, &mut g).unwrap();
    assert!(d.new_goal && d.false_target.is_none());
    assert_eq!(g.kind().unwrap(), GoalKind::Target);
    assert!(g.mask_get(21, 21));
    assert_eq!(p.stats().verifications_no + p.stats().verifications_yes, 0);
    // With the Detection Helper the same frame is rejected and exploration goes on.
    let mut q = policy(PolicyConfig::for_method(Method::Detection), Verdict::No);
    q.reset(Category::Toilet, 1);
    let d = q.step(&st, &mut g).unwrap();
    assert!(d.false_target.is_some());
    assert_eq!(g.kind().unwrap(), GoalKind::Frontier);
}

#[test]
fn helpers_are_off_unless_switched_on() {
    let mut m = map(40, 20, 20);
    free_rect(&mut m, 5, 35, 5, 35);
    for (method, expect_collision) in [
        (Method::L3mvn, false),
        (Method::Exploration, false),
        (Method::Collision, true),
    ] {
        let mut p = policy(PolicyConfig::for_method(method), Verdict::Yes);
        p.reset(Category::Bed, 1);
        let mut g = LongTermGoal::new_boxed();
        p.step(&input(0, &m), &mut g).unwrap();
        let st = StepInput {
            last_action: Some(Action::MoveForward),
            ..input(1, &m)
        };
        p.step(&st, &mut g).unwrap();
        assert_eq!(
            g.kind().unwrap() == GoalKind::CollisionCentroid,
            expect_collision,
            "{method:?}"
        );
    }
}

#[test]
fn random_baseline_modes() {
    let m = two_frontier_map();
    let mut p = policy(PolicyConfig::for_method(Method::Random), Verdict::Yes);
    p.reset(Category::Bed, 4);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m), &mut g).unwrap();
    assert_eq!(g.kind().unwrap(), GoalKind::Random);
    assert!((OR..OR + 80).contains(&g.row) && (OC..OC + 80).contains(&g.col));
    let first = (g.row, g.col);
    p.step(&input(10, &m), &mut g).unwrap();
    assert_ne!((g.row, g.col), first, "a fresh random point every global step");
    let mut cfg = PolicyConfig::for_method(Method::Random);
    cfg.random_mode = RandomMode::Actions;
    let mut p = policy(cfg, Verdict::Yes);
    p.reset(Category::Bed, 4);
    let acts: Vec<_> = (0..30)
        .map(|s| p.step(&input(s, &m), &mut g).unwrap().action_override)
        .collect();
    assert!(acts.iter().all(|a| a.is_some()));
    assert!(acts.contains(&Some(Action::MoveForward)) && acts.contains(&Some(Action::TurnLeft)));
}

#[test]
fn http_scorer_failure_falls_back_to_the_table() {
    let m = two_frontier_map();
    // Nothing listens on this port (bound then dropped).
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}/v1/chat/completions");
    let mut cfg = PolicyConfig::for_method(Method::L3mvn);
    cfg.scorer = ScorerKind::Http;
    let settings = th_policy::EndpointSettings {
        url,
        timeout_ms: 300,
        budget_ms: 300,
        retries: 0,
        ..cfg.llm_endpoint()
    };
    let scorer = HttpLlmScorer::new(settings).unwrap();
    let mut p = GlobalPolicy::with_parts(
        cfg,
        Box::new(scorer),
        Some(table()),
        Box::new(FixedVerifier(Verdict::Yes)),
    )
    .unwrap();
    p.reset(Category::Toilet, 1);
    let mut g = LongTermGoal::new_boxed();
    p.step(&input(0, &m), &mut g).unwrap();
    assert_eq!(p.stats().scorer_fallbacks, 1);
    assert_eq!(
        (g.row, g.col),
        (OR + 10, OC + 70),
        "the table still picks the bathroom frontier"
    );
}

#[test]
fn bad_maps_are_errors_not_panics() {
    let mut p = policy(PolicyConfig::default(), Verdict::Yes);
    p.reset(Category::Bed, 1);
    let mut g = LongTermGoal::new_boxed();
    let mut m = map(40, 20, 20);
    m.size = 0;
    assert!(matches!(
        p.step(&input(0, &m), &mut g),
        Err(PolicyError::BadMap(_))
    ));
    let mut m = map(40, 20, 20);
    m.agent.x = f32::NAN;
    assert!(matches!(
        p.step(&input(0, &m), &mut g),
        Err(PolicyError::BadMap(_))
    ));
    let mut m = map(40, 20, 20);
    m.geometry.resolution_m = 0.0;
    assert!(p.step(&input(0, &m), &mut g).is_err());
    let mut m = map(40, 20, 20);
    m.size = 10_000;
    assert!(p.step(&input(0, &m), &mut g).is_err());
}

fn repo(path: &str) -> String {
    let p = format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

#[test]
fn shipped_config_files_load_with_their_switches() {
    let base = repo("config/policy.toml");
    let cfg = PolicyConfig::from_toml(&base, None).unwrap();
    assert_eq!(
        cfg,
        PolicyConfig::default(),
        "policy.toml must hold the defaults (paper values)"
    );
    for (name, m) in [
        ("random", Method::Random),
        ("fbe", Method::Fbe),
        ("l3mvn", Method::L3mvn),
        ("collision", Method::Collision),
        ("exploration", Method::Exploration),
        ("detection", Method::Detection),
        ("trihelper", Method::Trihelper),
    ] {
        let over = repo(&format!("config/methods/{name}.toml"));
        let c = PolicyConfig::from_toml(&base, Some(&over)).unwrap();
        assert_eq!(c.method, m);
        let (col, exp, det, _) = m.switches();
        assert_eq!(
            (c.collision_helper, c.exploration_helper, c.detection_helper),
            (col, exp, det),
            "{name}"
        );
    }
    assert!(PolicyConfig::from_toml("[policy]\nno_such_key = 1\n", None).is_err());
    assert!(PolicyConfig::from_toml("[policy]\nsleep_time = -3\n", None).is_err());
    assert!(PolicyConfig::from_toml("[policy]\ndormant_threshold_m = nan\n", None).is_err());
}

#[test]
fn new_loads_the_shipped_table() {
    // The default is the table compiled in: no file is read, whatever the working directory
    // (these tests run in components/policy, which has no config/).
    let mut cfg = PolicyConfig::default();
    assert_eq!(cfg.prior_table_path, "");
    assert!(GlobalPolicy::new(cfg.clone()).is_ok());
    assert_eq!(
        PriorTable::builtin().unwrap(),
        PriorTable::load(&table_path()).unwrap(),
        "the built-in table is config/prior_table.toml"
    );
    // A named file is read, and a missing one names the key to fix.
    cfg.prior_table_path = table_path();
    assert!(GlobalPolicy::new(cfg.clone()).is_ok());
    cfg.prior_table_path = "/nonexistent/prior.toml".into();
    let e = GlobalPolicy::new(cfg).err().expect("missing table is an error");
    let msg = e.to_string();
    assert!(
        msg.contains("/nonexistent/prior.toml") && msg.contains("[policy] prior_table_path"),
        "{msg}"
    );
}
