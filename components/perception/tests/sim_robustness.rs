//! Bad input never panics; it gives typed errors or documented fallbacks. Same seed, same output.

mod common;

use common::{binomial_tol, quiet_config, Fixture, Rect};
use th_perception::{
    build_segmenter, Backend, PerceptionConfig, PerceptionError, Segmenter, SimulatedDetector,
    SimulatedDetectorConfig,
};
use th_types::{GtFrame, ObjectClass, Observation, Segmentation, NO_CATEGORY};

const W: usize = 160;
const H: usize = 120;

fn scene() -> Vec<Rect> {
    vec![
        Rect::new(1, ObjectClass::Chair, 5, 5, 30, 40, 1.5),
        Rect::new(2, ObjectClass::Cabinet, 40, 5, 30, 40, 2.5),
        Rect::new(3, ObjectClass::Sink, 80, 5, 20, 20, 1.2),
        Rect::new(4, ObjectClass::Picture, 110, 5, 40, 30, 3.0),
        Rect::new(5, ObjectClass::Sofa, 5, 60, 70, 50, 2.0),
        Rect::new(6, ObjectClass::Vase, 90, 70, 10, 20, 1.0),
    ]
}

#[test]
fn bad_depth_values_never_crash_and_use_the_fallback() {
    let cfg = SimulatedDetectorConfig {
        p_max: 0.95,
        d50_m: 4.0,
        distance_width_m: 0.6,
        unknown_distance_m: 5.0,
        ..quiet_config()
    };
    let p = cfg.p_distance(None);
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -1.0];
    let rects: Vec<Rect> = (0..10)
        .map(|k| {
            Rect::new(
                k + 1,
                ObjectClass::Toilet,
                (k as usize % 5) * 30 + 2,
                (k as usize / 5) * 60 + 2,
                25,
                50,
                1.0,
            )
        })
        .collect();
    let (mut hits, frames) = (0usize, 200u32);
    for step in 0..frames {
        f.draw(1, step, ObjectClass::Floor, 1.0, &rects);
        for (i, d) in f.obs.depth[..W * H].iter_mut().enumerate() {
            *d = bad[i % bad.len()];
        }
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        assert_eq!(det.last_stats().unknown_depth_instances, rects.len() as u32);
        assert_eq!(
            det.last_stats().invalid_depth_pixels,
            (rects.len() * 25 * 50) as u64
        );
        hits += rects.iter().filter(|r| f.label_in(r).0 != NO_CATEGORY).count();
    }
    let n = frames as usize * rects.len();
    let measured = hits as f64 / n as f64;
    assert!(
        (measured - p).abs() <= binomial_tol(p, n, 4.0),
        "{measured} vs fallback p {p}"
    );

    // Mixed: the valid pixels give the distance.
    f.draw(1, 0, ObjectClass::Floor, 1.0, &rects);
    for (i, d) in f.obs.depth[..W * H].iter_mut().enumerate() {
        if i % 2 == 0 {
            *d = f32::NAN;
        }
    }
    det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
    assert_eq!(det.last_stats().unknown_depth_instances, 0);
}

#[test]
fn mismatched_or_missing_ground_truth_is_a_typed_error() {
    let mut det = SimulatedDetector::new(SimulatedDetectorConfig::default()).unwrap();
    let mut f = Fixture::new(W, H);
    f.draw(1, 1, ObjectClass::Wall, 2.0, &scene());
    assert_eq!(
        det.segment(&f.obs, None, &mut f.seg),
        Err(PerceptionError::MissingGroundTruth)
    );
    f.gt.width = 100;
    let e = det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap_err();
    assert!(
        matches!(
            e,
            PerceptionError::SizeMismatch {
                gt_width: 100,
                obs_width: 160,
                ..
            }
        ),
        "{e}"
    );
    f.gt.width = W as u32;
    f.gt.step = 7;
    let e = det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap_err();
    assert!(
        matches!(
            e,
            PerceptionError::FrameMismatch {
                gt_step: 7,
                obs_step: 1,
                ..
            }
        ),
        "{e}"
    );
    // Absurd sizes: capacity errors, never an out-of-bounds panic.
    let mut obs = Observation::new_boxed();
    obs.camera.width = 5000;
    obs.camera.height = 10;
    let mut gt = GtFrame::new_boxed();
    gt.width = 5000;
    gt.height = 10;
    let mut seg = Segmentation::new_boxed();
    let e = det.segment(&obs, Some(&gt), &mut seg).unwrap_err();
    assert!(matches!(e, PerceptionError::Capacity(_)), "{e}");
    // Bad camera intrinsics (hfov 0, NaN): no occlusion evidence, still no panic.
    f.gt.step = 1;
    f.obs.camera.hfov_deg = f32::NAN;
    det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
    // Unknown classes and instance ids up to u16::MAX are fine.
    f.gt.class[..W * H].fill(250);
    f.gt.instance[..W * H].fill(u16::MAX);
    det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
}

#[test]
fn same_seed_same_output_and_seed_matters() {
    let run = |seed: u64| {
        let cfg = SimulatedDetectorConfig {
            seed,
            spurious_rate: 0.5,
            ..SimulatedDetectorConfig::default()
        };
        let mut det = SimulatedDetector::new(cfg).unwrap();
        let mut f = Fixture::new(W, H);
        let mut out = Vec::new();
        for step in 0..40 {
            f.draw(11, step, ObjectClass::Wall, 2.0, &scene());
            det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
            out.push((f.seg.category_slice().to_vec(), f.seg.detections().to_vec()));
            assert_eq!((f.seg.episode, f.seg.step), (11, step));
        }
        out
    };
    let a = run(1);
    assert_eq!(a, run(1), "same seed, same frames → same output");
    assert_ne!(a, run(2), "a different seed changes the draws");
}

#[test]
fn outcome_of_one_instance_does_not_depend_on_the_others() {
    let mut det = SimulatedDetector::new(SimulatedDetectorConfig::default()).unwrap();
    let mut f = Fixture::new(W, H);
    let all = scene();
    for step in 0..30 {
        f.draw(2, step, ObjectClass::Wall, 2.0, &all);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        let with_all = f.label_in(&all[4]).0;
        f.draw(2, step, ObjectClass::Wall, 2.0, &all[4..5]);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        // Spurious detections may land on it only when it is unlabelled; compare labelled cases.
        if with_all != NO_CATEGORY {
            assert_eq!(f.label_in(&all[4]).0, with_all);
        }
    }
}

#[test]
fn build_segmenter_by_backend() {
    let cfg = PerceptionConfig::default();
    let mut s = build_segmenter(&cfg).unwrap();
    assert_eq!(s.name(), "simulated");
    assert!(s.needs_ground_truth());
    let mut f = Fixture::new(W, H);
    f.draw(1, 0, ObjectClass::Wall, 2.0, &scene());
    s.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
    let mut coco = PerceptionConfig {
        backend: Backend::Coco,
        ..PerceptionConfig::default()
    };
    coco.coco.model_dir = "no/such/models".into();
    assert!(matches!(
        build_segmenter(&coco),
        Err(PerceptionError::ModelMissing { .. })
    ));
    let mut bad = PerceptionConfig::default();
    bad.simulated.stickiness = f64::NAN;
    assert!(matches!(
        build_segmenter(&bad),
        Err(PerceptionError::InvalidConfig { .. })
    ));
}

#[test]
fn default_parameters_make_false_targets_common() {
    // Per look-alike instance, the chance of a sticky confusion to a goal category.
    let cfg = SimulatedDetectorConfig::default();
    for class in [
        ObjectClass::Armchair,
        ObjectClass::Cabinet,
        ObjectClass::Sink,
        ObjectClass::Picture,
        ObjectClass::Vase,
        ObjectClass::Shrub,
    ] {
        let to_goal: f64 = cfg.confusion[&class]
            .iter()
            .filter(|(c, _)| c.is_goal())
            .map(|(_, p)| p)
            .sum();
        assert!((0.08..=0.15).contains(&to_goal), "{class:?}: {to_goal}");
    }
}
