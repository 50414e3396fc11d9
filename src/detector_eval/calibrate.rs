//! Fitting the simulated detector's parameters from the real detector's measured behaviour on
//! the bench frames: per-class detection probability against distance (the sensor model's
//! logistic, with its occlusion factor), the confusion table, spurious detections per frame and
//! the score means.

use super::score::FrameTruth;
use std::collections::BTreeMap;
use th_perception::detector::decode::iou;
use th_perception::{coco_to_category, CocoBox, DetectorConfig, SimulatedDetectorConfig, COCO_TO_CATEGORY};
use th_types::{Category, ObjectClass};

/// One visible instance in one frame and what the real detector said about it.
#[derive(Debug, Clone)]
pub struct Sighting {
    pub class: ObjectClass,
    pub distance_m: f64,
    pub pixels: usize,
    /// Width of its visible pixels' box, pixels of a 640-pixel-wide image.
    pub width_px: f64,
    /// Category and score of the best-overlapping detection (box IoU ≥ 0.3), if any.
    pub detected: Option<(Category, f32)>,
}

/// What calibration collects over the frames.
#[derive(Debug, Clone, Default)]
pub struct Evidence {
    pub frames: usize,
    pub sightings: Vec<Sighting>,
    /// Detections that overlap no instance of any class with a category.
    pub spurious: usize,
}

impl Evidence {
    /// Adds one frame of an image `image_width` pixels wide (detections at the detector's own
    /// score thresholds, per category).
    pub fn add(
        &mut self,
        truth: &FrameTruth,
        dets: &[CocoBox],
        detector: &DetectorConfig,
        image_width: usize,
    ) {
        self.frames += 1;
        let dets: Vec<_> = dets
            .iter()
            .filter_map(|d| Some((coco_to_category(d.class_id)?, d)))
            .filter(|(c, d)| d.score >= detector.threshold_for(Some(*c)))
            .collect();
        let to_640 = th_policy::miss_model::REFERENCE_WIDTH_PX as f64 / image_width.max(1) as f64;
        for inst in &truth.instances {
            let Some(distance_m) = inst.distance_m else {
                continue;
            };
            let detected = dets
                .iter()
                .map(|(c, d)| (*c, d.score, iou(&inst.bbox, &d.bbox)))
                .filter(|&(_, _, v)| v >= super::score::MATCH_IOU)
                .max_by(|a, b| a.2.total_cmp(&b.2))
                .map(|(c, s, _)| (c, s));
            self.sightings.push(Sighting {
                class: inst.class,
                distance_m: distance_m as f64,
                pixels: inst.pixels,
                width_px: (inst.bbox[2] - inst.bbox[0]).max(0.0) as f64 * to_640,
                detected,
            });
        }
        self.spurious += dets
            .iter()
            .filter(|(_, d)| {
                truth
                    .instances
                    .iter()
                    .all(|i| iou(&i.bbox, &d.bbox) < super::score::MATCH_IOU)
            })
            .count();
    }
}

/// The fitted values and how much evidence each rests on.
#[derive(Debug, Clone)]
pub struct Fit {
    pub config: SimulatedDetectorConfig,
    /// Per class: sightings used, detected, fitted `[p_max, d50_m]`.
    pub per_class: BTreeMap<ObjectClass, (usize, usize, [f64; 2])>,
}

/// Fewer sightings than this keep the global distance model for the class.
pub const MIN_SIGHTINGS: usize = 20;

/// Fits `base`'s detection, confusion, spurious and score parameters to `ev`; `focal_px` is
/// the bench camera's focal length.
pub fn fit(ev: &Evidence, base: &SimulatedDetectorConfig, focal_px: f64) -> Fit {
    let mut cfg = base.clone();
    let min_px = base.min_pixels as usize;
    let mut by_class: BTreeMap<ObjectClass, Vec<&Sighting>> = BTreeMap::new();
    for s in ev.sightings.iter().filter(|s| s.pixels >= min_px) {
        by_class.entry(s.class).or_default().push(s);
    }
    let occl = |s: &Sighting| {
        let prior = base
            .size_prior_m2
            .get(&s.class)
            .copied()
            .unwrap_or(base.default_size_prior_m2);
        let d = s.distance_m.max(0.1);
        base.occlusion_factor(s.pixels as f64 / (prior * (focal_px / d).powi(2)))
    };
    let mut per_class = BTreeMap::new();
    cfg.per_class.clear();
    for (&class, list) in &by_class {
        let hits = list.iter().filter(|s| s.detected.is_some()).count();
        if list.len() < MIN_SIGHTINGS {
            continue;
        }
        // Maximum likelihood over a grid: p = p_max / (1 + exp((d - d50)/width)) · occlusion.
        let mut best = (f64::NEG_INFINITY, [base.p_max, base.d50_m]);
        for pi in 1..=50 {
            let p_max = pi as f64 * 0.02;
            for di in 1..=40 {
                let d50 = di as f64 * 0.25;
                let trial = SimulatedDetectorConfig {
                    p_max,
                    d50_m: d50,
                    ..SimulatedDetectorConfig::default()
                };
                let ll: f64 = list
                    .iter()
                    .map(|s| {
                        let p = (trial.p_distance(Some(s.distance_m)) * occl(s)).clamp(1e-4, 1.0 - 1e-4);
                        if s.detected.is_some() {
                            p.ln()
                        } else {
                            (1.0 - p).ln()
                        }
                    })
                    .sum();
                if ll > best.0 {
                    best = (ll, [p_max, d50]);
                }
            }
        }
        cfg.per_class.insert(class, best.1);
        per_class.insert(class, (list.len(), hits, best.1));
    }
    // Confusions: per class, how often a detected instance got another category; the sensor
    // model shows a sticky confusion on `stickiness` of the frames, so the per-instance
    // probability is the observed rate over the stickiness.
    cfg.confusion.clear();
    for (&class, list) in &by_class {
        let detected: Vec<_> = list.iter().filter_map(|s| s.detected).collect();
        if detected.len() < 5 {
            continue;
        }
        let mut row = BTreeMap::new();
        for &c in &Category::ALL {
            if Some(c) == class.category() {
                continue;
            }
            let k = detected.iter().filter(|(d, _)| *d == c).count();
            if k >= 2 {
                let rate = k as f64 / detected.len() as f64;
                row.insert(c, (rate / base.stickiness.max(1e-6)).min(1.0));
            }
        }
        let sum: f64 = row.values().sum();
        if sum > 1.0 {
            row.values_mut().for_each(|v| *v /= sum);
        }
        if !row.is_empty() {
            cfg.confusion.insert(class, row);
        }
    }
    // A COCO detector never outputs the categories it has no class for (cabinet, shelf, ...):
    // such an instance is either confused (its row then sums to 1) or never labelled.
    for class in (0..ObjectClass::COUNT as u8).map(ObjectClass::from_id) {
        let Some(cat) = class.category() else { continue };
        if COCO_TO_CATEGORY.iter().any(|&(_, c)| c == cat) {
            continue;
        }
        match cfg.confusion.get_mut(&class) {
            Some(row) => {
                let sum: f64 = row.values().sum();
                row.values_mut().for_each(|v| *v /= sum);
            }
            None => {
                cfg.per_class.insert(class, [0.0, base.d50_m]);
            }
        }
    }
    cfg.spurious_rate = ev.spurious as f64 / ev.frames.max(1) as f64;
    let scores = |confused: bool| -> Vec<f64> {
        ev.sightings
            .iter()
            .filter_map(|s| {
                s.detected
                    .map(|(c, sc)| (Some(c) != s.class.category(), sc as f64))
            })
            .filter(|&(k, _)| k == confused)
            .map(|(_, v)| v)
            .collect()
    };
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let (t, f) = (scores(false), scores(true));
    if let Some(m) = mean(&t) {
        cfg.score_true_mean = m;
        let var = t.iter().map(|v| (v - m).powi(2)).sum::<f64>() / t.len() as f64;
        cfg.score_std = var.sqrt();
    }
    if let Some(m) = mean(&f) {
        cfg.score_confused_mean = m;
    }
    cfg.score_min = base
        .score_min
        .min(cfg.score_true_mean)
        .min(cfg.score_confused_mean);
    Fit {
        config: cfg,
        per_class,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sight(class: ObjectClass, d: f64, det: Option<Category>) -> Sighting {
        Sighting {
            class,
            distance_m: d,
            pixels: 20_000,
            width_px: 150.0,
            detected: det.map(|c| (c, 0.5)),
        }
    }

    #[test]
    fn fit_recovers_a_distance_fall_off_and_confusions() {
        let mut ev = Evidence {
            frames: 100,
            spurious: 7,
            ..Evidence::default()
        };
        // Chairs: always seen below 2 m, never beyond 3 m.
        for i in 0..100 {
            let d = 0.5 + i as f64 * 0.04;
            let det = (d < 2.5).then_some(Category::Chair);
            ev.sightings.push(sight(ObjectClass::Chair, d, det));
        }
        // Sofas detected as beds half of the time.
        for i in 0..40 {
            let det = if i % 2 == 0 { Category::Bed } else { Category::Sofa };
            ev.sightings.push(sight(ObjectClass::Sofa, 1.5, Some(det)));
        }
        let base = SimulatedDetectorConfig {
            occlusion_enabled: false,
            ..SimulatedDetectorConfig::default()
        };
        let fit = fit(&ev, &base, 400.0);
        let [p_max, d50] = fit.config.per_class[&ObjectClass::Chair];
        assert!(p_max > 0.9 && (d50 - 2.5).abs() <= 0.5, "{p_max} {d50}");
        let bed = fit.config.confusion[&ObjectClass::Sofa][&Category::Bed];
        assert!((bed - 0.5 / base.stickiness).abs() < 1e-9, "{bed}");
        assert!((fit.config.spurious_rate - 0.07).abs() < 1e-12);
        fit.config.validate().expect("fitted config is valid");
    }
}
