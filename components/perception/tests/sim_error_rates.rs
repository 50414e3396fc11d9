//! The simulated detector's measured error rates match its configured values within sampling
//! error (4 sigma binomial / Poisson tolerances) over many synthetic frames.

mod common;

use common::{binomial_tol, quiet_config, Fixture, Rect};
use th_perception::{Segmenter, SimulatedDetector, SimulatedDetectorConfig};
use th_types::{Category, ObjectClass, NO_CATEGORY};

const W: usize = 160;
const H: usize = 120;

/// A grid of `cols x rows` rectangles of one class, ids from `first_id`.
fn grid(
    class: ObjectClass,
    first_id: u16,
    cols: usize,
    rows: usize,
    depth: impl Fn(usize) -> f32,
) -> Vec<Rect> {
    let (cw, ch) = (W / cols, H / rows);
    let mut v = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let k = r * cols + c;
            v.push(Rect::new(
                first_id + k as u16,
                class,
                c * cw + 2,
                r * ch + 2,
                cw - 4,
                ch - 4,
                depth(k),
            ));
        }
    }
    v
}

#[test]
fn error_model_off_equals_ground_truth() {
    let cfg = SimulatedDetectorConfig {
        error_model: false,
        ..SimulatedDetectorConfig::default()
    };
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let classes = [
        ObjectClass::Chair,
        ObjectClass::Armchair,
        ObjectClass::Vase,
        ObjectClass::Sink,
        ObjectClass::Picture,
        ObjectClass::Tv,
        ObjectClass::Bed,
        ObjectClass::Rug,
    ];
    let rects: Vec<Rect> = classes
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            Rect::new(
                k as u16 + 1,
                c,
                (k % 4) * 40 + 1,
                (k / 4) * 60 + 1,
                30,
                50,
                1.0 + k as f32,
            )
        })
        .collect();
    for step in 0..20 {
        f.draw(3, step, ObjectClass::Wall, 2.0, &rects);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        for i in 0..W * H {
            let truth = if f.gt.instance[i] == 0 {
                NO_CATEGORY
            } else {
                ObjectClass::from_id(f.gt.class[i])
                    .category()
                    .map_or(NO_CATEGORY, |c| c.id())
            };
            assert_eq!(f.seg.category[i], truth, "pixel {i}");
        }
        let with_cat = classes.iter().filter(|c| c.category().is_some()).count();
        assert_eq!(f.seg.detections().len(), with_cat);
        for d in f.seg.detections() {
            assert_eq!(d.score, 1.0);
            assert_eq!(d.pixels, 30 * 50);
        }
    }
}

#[test]
fn miss_rate_follows_the_distance_model() {
    let cfg = SimulatedDetectorConfig {
        p_max: 0.95,
        d50_m: 4.0,
        distance_width_m: 0.6,
        ..quiet_config()
    };
    let distances = [1.0f32, 3.0, 4.0, 4.6, 5.5];
    let rects = grid(ObjectClass::Chair, 1, 5, 2, |k| distances[k % 5]);
    let mut det = SimulatedDetector::new(cfg.clone()).unwrap();
    let mut f = Fixture::new(W, H);
    let mut hits = [0usize; 5];
    let frames = 600;
    for step in 0..frames {
        f.draw(1, step, ObjectClass::Floor, 1.0, &rects);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        for (k, r) in rects.iter().enumerate() {
            if f.label_in(r).0 == Category::Chair.id() {
                hits[k % 5] += 1;
            }
        }
    }
    let n = frames as usize * 2;
    for (k, &d) in distances.iter().enumerate() {
        let p = cfg.p_max / (1.0 + ((d as f64 - cfg.d50_m) / cfg.distance_width_m).exp());
        let measured = hits[k] as f64 / n as f64;
        let tol = binomial_tol(p, n, 4.0);
        eprintln!("distance {d} m: detection rate {measured:.4}, expected {p:.4} ± {tol:.4}");
        assert!(
            (measured - p).abs() <= tol,
            "d={d}: measured {measured}, expected {p} ± {tol}"
        );
    }
}

#[test]
fn occlusion_lowers_detection_by_visible_fraction() {
    let cfg = SimulatedDetectorConfig {
        occlusion_enabled: true,
        visible_fraction_min: 0.03,
        visible_fraction_full: 0.25,
        ..quiet_config()
    };
    let d = 2.0f32;
    // Small rectangles: the visible fraction against the chair's size prior is below "full".
    let rects: Vec<Rect> = (0..12)
        .map(|k| {
            Rect::new(
                k + 1,
                ObjectClass::Chair,
                (k as usize % 6) * 25 + 3,
                (k as usize / 6) * 50 + 5,
                10,
                10,
                d,
            )
        })
        .collect();
    let focal = th_types::CameraIntrinsics {
        width: W as u32,
        height: H as u32,
        ..Default::default()
    }
    .focal_px() as f64;
    let expected_px = cfg.size_prior_m2[&ObjectClass::Chair] * (focal / d as f64).powi(2);
    let vf = 100.0 / expected_px;
    let p = cfg.p_distance(Some(d as f64)) * ((vf - 0.03) / 0.22).clamp(0.0, 1.0);
    assert!(p > 0.1 && p < 0.9, "fixture must sit on the ramp, p = {p}");
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let mut hits = 0;
    let frames = 300;
    for step in 0..frames {
        f.draw(2, step, ObjectClass::Wall, 3.0, &rects);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        hits += rects.iter().filter(|r| f.label_in(r).0 != NO_CATEGORY).count();
    }
    let n = frames as usize * rects.len();
    let measured = hits as f64 / n as f64;
    let tol = binomial_tol(p, n, 4.0);
    eprintln!("visible fraction {vf:.3}: detection rate {measured:.4}, expected {p:.4} ± {tol:.4}");
    assert!((measured - p).abs() <= tol);
}

/// Confusion counts (per target category) over `episodes x steps` frames of `class` rectangles.
fn confusion_run(
    cfg: SimulatedDetectorConfig,
    class: ObjectClass,
    episodes: u64,
    steps: u32,
) -> Vec<Vec<u8>> {
    let rects = grid(class, 1, 4, 3, |_| 1.5);
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let mut labels = Vec::new(); // one row per (episode, instance): label per step
    for ep in 0..episodes {
        let mut rows = vec![Vec::new(); rects.len()];
        for step in 0..steps {
            f.draw(ep, step, ObjectClass::Wall, 3.0, &rects);
            det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
            for (k, r) in rects.iter().enumerate() {
                rows[k].push(f.label_in(r).0);
            }
        }
        labels.extend(rows);
    }
    labels
}

#[test]
fn confusion_rate_matches_table() {
    // One frame per episode: every (episode, instance) is an independent sticky draw.
    let cfg = SimulatedDetectorConfig {
        confusion: th_perception::default_confusions(),
        stickiness: 1.0,
        transient_confusion_scale: 0.0,
        ..quiet_config()
    };
    let table = cfg.confusion[&ObjectClass::Cabinet].clone();
    let labels = confusion_run(cfg, ObjectClass::Cabinet, 800, 1);
    let n = labels.iter().map(Vec::len).sum::<usize>();
    for (cat, &p) in &table {
        let got = labels.iter().flatten().filter(|&&l| l == cat.id()).count() as f64 / n as f64;
        let tol = binomial_tol(p, n, 4.0);
        eprintln!(
            "cabinet -> {}: rate {got:.4}, expected {p:.4} ± {tol:.4}",
            cat.name()
        );
        assert!((got - p).abs() <= tol);
    }
    let correct = labels
        .iter()
        .flatten()
        .filter(|&&l| l == Category::Cabinet.id())
        .count();
    let p_correct = 1.0 - table.values().sum::<f64>();
    assert!((correct as f64 / n as f64 - p_correct).abs() <= binomial_tol(p_correct, n, 4.0));
}

#[test]
fn confusions_are_sticky_per_instance() {
    // Fully sticky: an instance keeps one label through the episode; the share of confused
    // instances equals the table's total.
    let cfg = SimulatedDetectorConfig {
        confusion: th_perception::default_confusions(),
        stickiness: 1.0,
        transient_confusion_scale: 0.0,
        ..quiet_config()
    };
    let p = cfg.confusion[&ObjectClass::Sink].values().sum::<f64>();
    let labels = confusion_run(cfg, ObjectClass::Sink, 200, 4);
    for row in &labels {
        assert!(
            row.iter().all(|&l| l == row[0]),
            "label changed within an episode: {row:?}"
        );
    }
    let confused = labels.iter().filter(|r| r[0] != Category::Sink.id()).count() as f64 / labels.len() as f64;
    let tol = binomial_tol(p, labels.len(), 4.0);
    eprintln!("sink instances confused (stickiness 1): {confused:.4}, expected {p:.4} ± {tol:.4}");
    assert!((confused - p).abs() <= tol);

    // Partly sticky, no transients: a confusable instance shows its confusion in a share
    // `stickiness` of frames, always to the same category; the others never.
    let s = 0.7;
    let cfg = SimulatedDetectorConfig {
        confusion: th_perception::default_confusions(),
        stickiness: s,
        transient_confusion_scale: 0.0,
        ..quiet_config()
    };
    let p = cfg.confusion[&ObjectClass::Cabinet].values().sum::<f64>();
    let labels = confusion_run(cfg, ObjectClass::Cabinet, 100, 20);
    let truth = Category::Cabinet.id();
    let confusable: Vec<&Vec<u8>> = labels.iter().filter(|r| r.iter().any(|&l| l != truth)).collect();
    let share = confusable.len() as f64 / labels.len() as f64;
    assert!(
        (share - p).abs() <= binomial_tol(p, labels.len(), 4.0),
        "confusable share {share} vs {p}"
    );
    let (mut frames, mut shown) = (0usize, 0usize);
    for row in &confusable {
        let wrong: Vec<u8> = row.iter().copied().filter(|&l| l != truth).collect();
        assert!(
            wrong.iter().all(|&l| l == wrong[0]),
            "one sticky target per instance: {row:?}"
        );
        frames += row.len();
        shown += wrong.len();
    }
    let got = shown as f64 / frames as f64;
    let tol = binomial_tol(s, frames, 4.0);
    eprintln!(
        "confusable share {share:.4} (expected {p}); shown in {got:.4} of frames, expected {s} ± {tol:.4}"
    );
    assert!((got - s).abs() <= tol);
}

#[test]
fn transient_confusions_flicker_at_the_scaled_rate() {
    let t = 0.5;
    let cfg = SimulatedDetectorConfig {
        confusion: th_perception::default_confusions(),
        stickiness: 1.0,
        transient_confusion_scale: t,
        ..quiet_config()
    };
    let p = cfg.confusion[&ObjectClass::Cabinet].values().sum::<f64>();
    let labels = confusion_run(cfg, ObjectClass::Cabinet, 60, 20);
    let truth = Category::Cabinet.id();
    // Sticky instances (stickiness 1) are wrong in every frame; the rest flicker at t·p per frame.
    let others: Vec<&Vec<u8>> = labels.iter().filter(|r| r.contains(&truth)).collect();
    let n = others.len() * 20;
    let wrong = others
        .iter()
        .flat_map(|r| r.iter())
        .filter(|&&l| l != truth)
        .count();
    let (got, want) = (wrong as f64 / n as f64, t * p);
    let tol = binomial_tol(want, n, 4.0);
    eprintln!("transient confusion rate {got:.4}, expected {want:.4} ± {tol:.4}");
    assert!((got - want).abs() <= tol);
}

#[test]
fn spurious_rate_matches_config() {
    let rate = 0.4;
    let cfg = SimulatedDetectorConfig {
        spurious_rate: rate,
        spurious_object_fraction: 0.0,
        ..quiet_config()
    };
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let frames = 2000;
    let mut total = 0usize;
    let mut per_cat = [0usize; 6];
    for step in 0..frames {
        f.draw(9, step, ObjectClass::Wall, 2.5, &[]);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        for d in f.seg.detections() {
            assert!(Category::from_id(d.category).is_some_and(|c| c.is_goal()));
            assert!(d.pixels > 0 && d.score >= 0.5 && d.score <= 1.0);
            per_cat[d.category as usize] += 1;
        }
        total += f.seg.detections().len();
    }
    let mean = total as f64 / frames as f64;
    let tol = 4.0 * (rate / frames as f64).sqrt();
    eprintln!("spurious per frame: {mean:.4}, expected {rate} ± {tol:.4}; per goal {per_cat:?}");
    assert!((mean - rate).abs() <= tol);
    assert!(
        per_cat.iter().all(|&c| c > 0),
        "every goal category appears: {per_cat:?}"
    );
}

#[test]
fn spurious_objects_relabel_a_whole_other_object() {
    let cfg = SimulatedDetectorConfig {
        spurious_rate: 3.0,
        spurious_object_fraction: 1.0,
        ..quiet_config()
    };
    let rug = Rect::new(5, ObjectClass::Rug, 20, 60, 60, 30, 2.0);
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let mut relabelled = 0;
    for step in 0..50 {
        f.draw(4, step, ObjectClass::Floor, 2.0, &[rug]);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        let (label, n) = f.label_in(&rug);
        if n == rug.pixels() {
            relabelled += 1;
            assert!(Category::from_id(label).is_some_and(|c| c.is_goal()));
        }
    }
    assert!(
        relabelled > 40,
        "the rug should nearly always be the spurious object: {relabelled}"
    );
}

#[test]
fn partial_masks_stay_inside_the_object() {
    let cfg = SimulatedDetectorConfig {
        mask_side_cut_max: 0.12,
        mask_boundary_drop: 0.5,
        ..quiet_config()
    };
    let rects = grid(ObjectClass::Bed, 1, 3, 2, |_| 2.0);
    let mut det = SimulatedDetector::new(cfg).unwrap();
    let mut f = Fixture::new(W, H);
    let (mut kept, mut total) = (0usize, 0usize);
    for step in 0..50 {
        f.draw(5, step, ObjectClass::Floor, 2.0, &rects);
        det.segment(&f.obs, Some(&f.gt), &mut f.seg).unwrap();
        let labelled_total = f
            .seg
            .category_slice()
            .iter()
            .filter(|&&c| c != NO_CATEGORY)
            .count();
        let mut inside = 0;
        for r in &rects {
            let (label, n) = f.label_in(r);
            assert_eq!(label, Category::Bed.id());
            inside += n;
            kept += n;
            total += r.pixels();
        }
        assert_eq!(inside, labelled_total, "no label outside the ground-truth masks");
        for d in f.seg.detections() {
            let [x0, y0, x1, y1] = d.bbox.map(|v| v as usize);
            let n = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| y * W + x))
                .filter(|&i| f.seg.category[i] == d.category)
                .count();
            assert_eq!(n as u32, d.pixels, "pixel count = mask pixels in the box");
        }
    }
    let frac = kept as f64 / total as f64;
    eprintln!("partial masks keep {frac:.3} of object pixels");
    assert!(frac > 0.6 && frac < 0.97, "{frac}");
}
