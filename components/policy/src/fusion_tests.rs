//! Tests of target-centric fusion on a hand-made camera, map and segmentation.
use super::*;
use crate::error::VerifierError;
use crate::verifier::SensorFrame;
use th_types::{Category, MapView, Observation, Pose, Segmentation};

/// Answers from a script, one per call.
struct Script(Vec<Verdict>);

impl Verifier for Script {
    fn verify(&mut self, _req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        Ok(if self.0.is_empty() {
            Verdict::Unknown
        } else {
            self.0.remove(0)
        })
    }
    fn name(&self) -> &'static str {
        "script"
    }
}

/// Map, observation, segmentation and object A's global cells.
type Scene = (Box<MapView>, Box<Observation>, Box<Segmentation>, Vec<(i32, i32)>);

const W: usize = 64;
const H: usize = 48;

/// A camera at the episode origin facing +x over a wall 2 m away, a map whose target
/// channel holds object A (where the box's pixels land) and object B elsewhere, and a
/// segmentation with one target detection on A.
fn scene(target: Category) -> Scene {
    let mut obs = Observation::new_boxed();
    obs.set_size(W, H).unwrap();
    obs.camera.hfov_deg = 90.0;
    obs.camera.min_depth_m = 0.1;
    obs.camera.max_depth_m = 5.0;
    obs.pose = Pose::new(0.0, 0.0, 0.0);
    obs.depth[..W * H].fill(2.0);
    let mut map = MapView::new_boxed();
    map.size = 480;
    map.geometry = th_types::MapGeometry::default();
    map.origin_row = 240;
    map.origin_col = 240;
    let bit = category_bit(target.id());
    let cam = CameraView::new(&obs).unwrap();
    let mut seg = Segmentation::new_boxed();
    seg.clear(W, H);
    let mut a = Vec::new();
    for v in 20..30 {
        for u in 28..36 {
            seg.category[v * W + u] = target.id();
            let (x, y) = cam.pixel_to_point(u, v, 2.0).unwrap();
            let (r, c) = window_cell(&map, x, y).unwrap();
            a.push((r as i32, c as i32));
        }
    }
    // Object A: the cells the pixels land on and the gaps between them (one blob).
    let (r0, r1) = (
        a.iter().map(|p| p.0).min().unwrap(),
        a.iter().map(|p| p.0).max().unwrap(),
    );
    let (c0, c1) = (
        a.iter().map(|p| p.1).min().unwrap(),
        a.iter().map(|p| p.1).max().unwrap(),
    );
    a.clear();
    for r in r0..=r1 {
        for c in c0..=c1 {
            map.cells[r as usize * 480 + c as usize] |= bit;
            a.push((240 + r, 240 + c));
        }
    }
    // Object B, far to the side (never in view).
    for r in 100..104 {
        for c in 100..104 {
            map.cells[r * 480 + c] |= bit;
        }
    }
    seg.push(Detection {
        category: target.id(),
        score: 0.6,
        bbox: [28, 20, 36, 30],
        pixels: 80,
        ..Default::default()
    })
    .unwrap();
    a.sort_unstable();
    a.dedup();
    (map, obs, seg, a)
}

fn input<'a>(
    step: u32,
    map: &'a MapView,
    obs: &'a Observation,
    seg: Option<&'a Segmentation>,
    cfg: &'a FusionConfig,
) -> DetectionInput<'a> {
    DetectionInput {
        step,
        episode: 1,
        map,
        seg,
        frame: SensorFrame {
            obs: Some(obs),
            gt: None,
        },
        target: Category::Toilet,
        detection_threshold: 400,
        min_pixels: 1,
        unknown: UnknownVerdict::Retry,
        fusion: Some(cfg),
    }
}

#[test]
fn a_no_marks_only_the_object_it_was_about_and_a_yes_commits_only_that_object() {
    let cfg = FusionConfig {
        enabled: true,
        requery_steps: 1,
        ..Default::default()
    };
    let (map, obs, seg, a_cells) = scene(Category::Toilet);
    let mut f = TargetFusion::default();
    let mut st = HelperStats::default();
    // Two "no": object A is rejected; object B's cells are not in the mark.
    let mut v = Script(vec![Verdict::No, Verdict::No]);
    let (g, m) = f.step(&input(0, &map, &obs, Some(&seg), &cfg), &cfg, &mut v, &mut st);
    assert!(g.is_none() && m.is_none(), "one no is not yet a false target");
    let (g, m) = f.step(&input(1, &map, &obs, Some(&seg), &cfg), &cfg, &mut v, &mut st);
    assert!(g.is_none());
    let m = m.expect("the second no rejects object A");
    assert_eq!(m.cells, a_cells);
    assert!(!m.cells.contains(&(340, 340)));
    assert_eq!(
        (st.fusion_objects, st.fusion_rejects, st.verifications_no),
        (2, 1, 2)
    );

    // A yes commits A, and the goal is A's cells only, not B's.
    let mut f = TargetFusion::default();
    let mut st = HelperStats::default();
    let mut v = Script(vec![Verdict::Yes]);
    let (g, _) = f.step(&input(0, &map, &obs, Some(&seg), &cfg), &cfg, &mut v, &mut st);
    let Some(TargetGoal::Target(r)) = g else {
        panic!("a yes commits")
    };
    let goal: Vec<(i32, i32)> = r
        .cells
        .iter()
        .map(|&(r, c)| (240 + r as i32, 240 + c as i32))
        .collect();
    assert_eq!(goal, a_cells);
    assert!(f.committed());
    // Frames without the detection, while A is in view 2 m ahead, are misses: the commit
    // is released once the fused confidence drops below commit - hysteresis.
    let mut empty = Segmentation::new_boxed();
    empty.clear(W, H);
    let mut steps = 0;
    while f.committed() && steps < 50 {
        steps += 1;
        f.step(
            &input(steps, &map, &obs, Some(&empty), &cfg),
            &cfg,
            &mut v,
            &mut st,
        );
    }
    assert_eq!(steps, 8, "0.4 + 2.0 - 8 x 0.2 < 2.0 - 1.0");
    assert!(!f.committed(), "misses release the commit");
    assert!(st.fusion_misses >= 1);
}

#[test]
fn without_a_verifier_hits_alone_commit_after_enough_views() {
    let cfg = FusionConfig {
        enabled: true,
        ..Default::default()
    };
    let (map, mut obs, seg, _) = scene(Category::Toilet);
    let mut f = TargetFusion::default();
    let mut st = HelperStats::default();
    let mut none = crate::verifier::NoVerifier;
    // NoVerifier says yes: one step commits.
    let (g, _) = f.step(&input(0, &map, &obs, Some(&seg), &cfg), &cfg, &mut none, &mut st);
    assert!(matches!(g, Some(TargetGoal::Target(_))));
    // Unsure answers only: five hits (0.4 each) reach the commit threshold of 2.0.
    let mut f = TargetFusion::default();
    let mut unsure = Script(vec![]);
    let mut first = None;
    for step in 0..10 {
        let (g, _) = f.step(
            &input(step, &map, &obs, Some(&seg), &cfg),
            &cfg,
            &mut unsure,
            &mut st,
        );
        if g.is_some() && first.is_none() {
            first = Some(step);
        }
    }
    assert_eq!(first, Some(4));
    // A frame with a bad pose gives no evidence and no panic.
    obs.pose.x = f32::NAN;
    let mut f = TargetFusion::default();
    let (g, m) = f.step(
        &input(0, &map, &obs, Some(&seg), &cfg),
        &cfg,
        &mut unsure,
        &mut st,
    );
    assert!(g.is_none() && m.is_none());
}

#[test]
fn config_is_checked() {
    assert!(FusionConfig::default().validate().is_ok());
    let bad = FusionConfig {
        reject_logodds: 5.0,
        ..Default::default()
    };
    assert!(bad.validate().is_err());
    let bad = FusionConfig {
        hit_logodds: f64::NAN,
        ..Default::default()
    };
    assert!(bad.validate().is_err());
}

/// A miss model with one fit for toilets.
fn toilet_model(intercept: f64) -> std::sync::Arc<crate::miss_model::MissModel> {
    use crate::miss_model::{CategoryMissFit, MissModel, MissProvenance};
    let fit = CategoryMissFit {
        intercept,
        per_m: 0.0,
        per_ln_px: 0.0,
        sightings: 100,
        detected: 50,
        false_repeat_rate: 0.0,
    };
    std::sync::Arc::new(MissModel {
        provenance: MissProvenance {
            detector: "nanodet".into(),
            score_thresholds: Default::default(),
            frames: 1,
            houses: 1,
            first_seed: 0,
            furniture: "procedural".into(),
            preset: "hm3d-v2".into(),
        },
        categories: [("toilet".to_string(), fit)].into_iter().collect(),
    })
}

/// Steps of frames without the detection until a committed object is released.
fn steps_to_release(cfg: &FusionConfig) -> u32 {
    let (map, obs, seg, _) = scene(Category::Toilet);
    let mut f = TargetFusion::default();
    let mut st = HelperStats::default();
    let mut v = Script(vec![Verdict::Yes]);
    f.step(&input(0, &map, &obs, Some(&seg), cfg), cfg, &mut v, &mut st);
    assert!(f.committed());
    let mut empty = Segmentation::new_boxed();
    empty.clear(W, H);
    let mut steps = 0;
    while f.committed() && steps < 200 {
        steps += 1;
        f.step(&input(steps, &map, &obs, Some(&empty), cfg), cfg, &mut v, &mut st);
    }
    steps
}

#[test]
fn a_miss_weighs_what_the_detector_would_have_seen() {
    let base = FusionConfig {
        enabled: true,
        miss_model: MissModelKind::Detector,
        ..Default::default()
    };
    // P(detect) = 0.9: one miss is ln(0.1) = -2.3, the commit (2.4) falls below 1.0 at once.
    let sure = FusionConfig {
        loaded_miss_model: Some(toilet_model(2.197)),
        ..base.clone()
    };
    assert_eq!(steps_to_release(&sure), 1);
    // P(detect) = 0.1: a miss is ln(0.9) = -0.105; fourteen misses are needed.
    let weak = FusionConfig {
        loaded_miss_model: Some(toilet_model(-2.197)),
        ..base.clone()
    };
    assert_eq!(steps_to_release(&weak), 14);
    // The constant rule (0.2 a miss) is unchanged: eight.
    assert_eq!(
        steps_to_release(&FusionConfig {
            enabled: true,
            ..Default::default()
        }),
        8
    );
    // A model without a fit for the category falls back to miss_logodds per miss.
    let mut other = (*toilet_model(2.0)).clone();
    other.categories.clear();
    let none = FusionConfig {
        loaded_miss_model: Some(std::sync::Arc::new(other)),
        ..base
    };
    assert_eq!(steps_to_release(&none), 8);
}

#[test]
fn an_unsure_object_gets_a_bounded_closer_look() {
    use crate::active_look::{ActiveLook, ActiveLookConfig, LookDecision};
    let cfg = FusionConfig {
        enabled: true,
        requery_steps: 1,
        ..Default::default()
    };
    let look_cfg = ActiveLookConfig {
        enabled: true,
        max_looks_per_object: 2,
        step_budget: 5,
        view_distance_m: 1.2,
        // Five steps of 1 m reach the object 2 m away.
        step_m: 1.0,
    };
    let (mut map, obs, seg, _) = scene(Category::Toilet);
    map.agent_row = 480;
    map.agent_col = 480;
    let mut f = TargetFusion::default();
    let mut st = HelperStats::default();
    // One unsure answer: object A (2 m ahead) is undecided and gets a look.
    let mut v = Script(vec![Verdict::Unknown]);
    f.step(&input(0, &map, &obs, Some(&seg), &cfg), &cfg, &mut v, &mut st);
    let a = f.look_candidates(&cfg)[0];
    let mut look = ActiveLook::default();
    assert_eq!(
        look.step(0, &map, &f, &cfg, &look_cfg, &mut st),
        LookDecision::Go(a.1 .0, a.1 .1)
    );
    // Without an answer the look runs out after its step budget.
    let mut empty = Segmentation::new_boxed();
    empty.clear(W, H);
    let mut ended = None;
    for step in 1..20 {
        if look.step(step, &map, &f, &cfg, &look_cfg, &mut st) == LookDecision::Ended {
            ended = Some(step);
            break;
        }
    }
    assert_eq!(ended, Some(5));
    assert_eq!((st.active_looks, st.active_looks_expired), (1, 1));
    // The second look; an answer from within 1.2 m ends it.
    assert!(matches!(
        look.step(6, &map, &f, &cfg, &look_cfg, &mut st),
        LookDecision::Go(..)
    ));
    let (r, c) = f.centroid(a.0).unwrap();
    map.agent_row = r;
    map.agent_col = c + 10; // 0.5 m away
    f.step(&input(7, &map, &obs, Some(&seg), &cfg), &cfg, &mut v, &mut st);
    assert_eq!(
        look.step(7, &map, &f, &cfg, &look_cfg, &mut st),
        LookDecision::Ended
    );
    // Two looks used: no third, however unsure the object stays.
    map.agent_row = 480;
    map.agent_col = 480;
    for step in 8..30 {
        assert_eq!(
            look.step(step, &map, &f, &cfg, &look_cfg, &mut st),
            LookDecision::Idle
        );
    }
    assert_eq!(st.active_looks, 2);
    // A decided object ends a look at once.
    let mut look = ActiveLook::default();
    let mut f2 = TargetFusion::default();
    let mut v2 = Script(vec![Verdict::Unknown, Verdict::Yes]);
    f2.step(&input(0, &map, &obs, Some(&seg), &cfg), &cfg, &mut v2, &mut st);
    assert!(matches!(
        look.step(0, &map, &f2, &cfg, &look_cfg, &mut st),
        LookDecision::Go(..)
    ));
    f2.step(&input(1, &map, &obs, Some(&seg), &cfg), &cfg, &mut v2, &mut st);
    assert!(f2.committed());
    assert_eq!(
        look.step(1, &map, &f2, &cfg, &look_cfg, &mut st),
        LookDecision::Ended
    );
    assert_eq!(st.active_looks_decided, 1);
}
