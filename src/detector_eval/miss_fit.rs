//! Fitting the detector's miss model (`th_policy::miss_model`) from the bench frames' sightings:
//! per goal category, P(detected as the category | an instance of it in view) against distance
//! and visible width, and the rate at which the detector fires on look-alikes of it again.

use super::calibrate::Evidence;
use std::collections::BTreeMap;
use th_policy::miss_model::{fit_logistic, CategoryMissFit, MissModel, MissProvenance};
use th_types::Category;

/// Sightings with fewer visible pixels are left out (the simulated detector's `min_pixels`).
pub const MIN_PIXELS: usize = 60;
/// L2 penalty on the two slopes (keeps a category with few or separable sightings finite).
pub const RIDGE: f64 = 1.0;

/// Fits every goal category that has sightings.
pub fn fit(ev: &Evidence, provenance: MissProvenance) -> MissModel {
    let mut categories = BTreeMap::new();
    for &c in &Category::GOALS {
        let own: Vec<(f64, f64, bool)> = ev
            .sightings
            .iter()
            .filter(|s| s.class.category() == Some(c) && s.pixels >= MIN_PIXELS)
            .map(|s| (s.distance_m, s.width_px, s.detected.is_some_and(|(d, _)| d == c)))
            .collect();
        if own.is_empty() {
            continue;
        }
        let [intercept, per_m, per_ln_px] = fit_logistic(&own, RIDGE);
        categories.insert(
            c.name().to_string(),
            CategoryMissFit {
                intercept,
                per_m,
                per_ln_px,
                sightings: own.len(),
                detected: own.iter().filter(|s| s.2).count(),
                false_repeat_rate: false_repeat_rate(ev, c),
            },
        );
    }
    MissModel {
        provenance,
        categories,
    }
}

/// Over the classes (other than `c`'s own) that the detector took for `c` at least once: the
/// share of their sightings it took for `c`. Capped below 1 (0.95).
pub fn false_repeat_rate(ev: &Evidence, c: Category) -> f64 {
    let mut per: BTreeMap<th_types::ObjectClass, (usize, usize)> = BTreeMap::new();
    for s in ev
        .sightings
        .iter()
        .filter(|s| s.class.category() != Some(c) && s.pixels >= MIN_PIXELS)
    {
        let e = per.entry(s.class).or_default();
        e.0 += 1;
        e.1 += s.detected.is_some_and(|(d, _)| d == c) as usize;
    }
    let (n, k) = per
        .values()
        .filter(|(_, k)| *k > 0)
        .fold((0, 0), |(n, k), &(a, b)| (n + a, k + b));
    if n == 0 {
        0.0
    } else {
        (k as f64 / n as f64).min(0.95)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector_eval::calibrate::Sighting;
    use th_types::ObjectClass;

    #[test]
    fn near_wide_objects_are_detected_more_and_look_alikes_repeat() {
        let mut ev = Evidence::default();
        for i in 0..200 {
            let d = 0.5 + (i % 20) as f64 * 0.2;
            let w = 400.0 / d;
            ev.sightings.push(Sighting {
                class: ObjectClass::Toilet,
                distance_m: d,
                pixels: 5000,
                width_px: w,
                detected: (d < 2.0 || i % 7 == 0).then_some((Category::Toilet, 0.5)),
            });
            // Sinks taken for toilets one time in four; cabinets never.
            ev.sightings.push(Sighting {
                class: ObjectClass::Sink,
                distance_m: d,
                pixels: 5000,
                width_px: w,
                detected: (i % 4 == 0).then_some((Category::Toilet, 0.4)),
            });
            ev.sightings.push(Sighting {
                class: ObjectClass::Cabinet,
                distance_m: d,
                pixels: 5000,
                width_px: w,
                detected: None,
            });
        }
        let prov = MissProvenance {
            detector: "nanodet".into(),
            score_thresholds: BTreeMap::new(),
            frames: 200,
            houses: 1,
            first_seed: 0,
            furniture: "procedural".into(),
            preset: "hm3d-v2".into(),
        };
        let m = fit(&ev, prov);
        let t = m.category(Category::Toilet).expect("toilet fitted");
        assert!(
            t.p_detect(1.0, 400.0) > 0.8 && t.p_detect(3.5, 115.0) < 0.3,
            "{t:?}"
        );
        assert!(
            (t.false_repeat_rate - 0.25).abs() < 1e-9,
            "{}",
            t.false_repeat_rate
        );
        assert!(m.category(Category::Bed).is_none());
        let text = toml::to_string(&m).unwrap();
        assert_eq!(MissModel::parse(&text, "t").unwrap(), m);
    }
}
