//! Parameters of the [`crate::SimulatedDetector`] sensor model, each with its unit.

use crate::error::PerceptionError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use th_types::{Category, ObjectClass};

/// Error model of the simulated detector. Defaults are this crate's calibration (no paper value
/// exists): they aim at the paper's detection failures without the Detection Helper (paper
/// ablation table, "No Helper": 16.95 % of HM3D episodes) by giving roughly 8–15 % of look-alike instances a sticky confusion to a
/// goal category.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulatedDetectorConfig {
    /// false = a perfect detector: every ground-truth instance with a category is labelled with
    /// its full mask and score 1, nothing is missed, confused or spurious.
    pub error_model: bool,
    /// Base seed (any u64). Each frame's draws are seeded by hash(seed, episode, step).
    pub seed: u64,
    /// Fail with a typed error when the GtFrame's episode/step differ from the observation's.
    pub check_frame_ids: bool,

    /// Detection probability at zero distance with full visibility, probability in [0, 1].
    /// Distance model: p(d) = p_max / (1 + exp((d - d50_m) / distance_width_m)).
    pub p_max: f64,
    /// Distance at which p(d) = p_max / 2, metres.
    pub d50_m: f64,
    /// Logistic width of the distance fall-off, metres (> 0).
    pub distance_width_m: f64,
    /// Distance assumed for an instance without a single valid depth pixel (depth 0, NaN, inf or
    /// negative), metres; the default is habitat's 5 m sensor range (no reading = out of range).
    pub unknown_distance_m: f64,

    /// Apply the occlusion factor. Visible fraction vf = visible pixels / (size prior · (f/d)²)
    /// with f the focal length in pixels; factor = clamp((vf - min) / (full - min), 0, 1).
    pub occlusion_enabled: bool,
    /// Visible fraction at and below which the instance is never detected, fraction in [0, 1).
    pub visible_fraction_min: f64,
    /// Visible fraction from which occlusion no longer lowers detection, fraction in (min, 1].
    pub visible_fraction_full: f64,
    /// Frontal area a fully visible instance shows the camera, m², per object class.
    pub size_prior_m2: BTreeMap<ObjectClass, f64>,
    /// Frontal area for classes missing from `size_prior_m2`, m².
    pub default_size_prior_m2: f64,
    /// Instances with fewer visible pixels are never detected, pixels at 640x480 (scaled by the
    /// frame's pixel count for other sizes).
    pub min_pixels: u32,

    /// Partial masks: each side of a detected instance's box is cut by a uniform random fraction
    /// in [0, max] of the box's extent, fraction of box width/height per side, in [0, 0.5).
    pub mask_side_cut_max: f64,
    /// Partial masks: probability that a mask pixel on the instance boundary (a 4-neighbour
    /// belongs to another instance or lies outside the image) is dropped, probability in [0, 1].
    pub mask_boundary_drop: f64,

    /// Look-alike confusions: class → (category → probability per instance and episode) that
    /// the instance gets a *sticky* confusion to that category (drawn once from a hash of seed,
    /// episode and instance). Per class the probabilities sum to at most 1. A table given in
    /// TOML replaces the default table whole.
    pub confusion: BTreeMap<ObjectClass, BTreeMap<Category, f64>>,
    /// Per-class `[p_max, d50_m]` of the distance model, replacing the global pair for that
    /// class (empty = global for all; `trihelper perception calibrate` fits it from the real
    /// detector).
    pub per_class: BTreeMap<ObjectClass, [f64; 2]>,
    /// Probability per frame that an instance with a sticky confusion shows it (otherwise its
    /// true label), probability in [0, 1]; 1 = always the same wrong label in the episode.
    pub stickiness: f64,
    /// Transient (one-frame) confusions of instances without a sticky one: per-frame confusion
    /// probability as a fraction of the table's probability, fraction in [0, 1]; 0 = none.
    /// Per-frame rate of confusion to c: p_c · (stickiness + (1 - Σp) · transient_confusion_scale).
    pub transient_confusion_scale: f64,

    /// Spurious detections (false positives): mean number per frame, Poisson, count per frame.
    pub spurious_rate: f64,
    /// Share of spurious detections that relabel a whole unlabelled object of another class
    /// (the rest are surface patches: wall, floor, ...), fraction in [0, 1].
    pub spurious_object_fraction: f64,
    /// Smallest side of a spurious surface patch, pixels at 640 px frame width (scaled).
    pub spurious_min_side_px: u32,
    /// Largest side of a spurious surface patch, pixels at 640 px frame width (scaled).
    pub spurious_max_side_px: u32,

    /// Mean score of a correct detection, score in [0, 1].
    pub score_true_mean: f64,
    /// Mean score of a confused detection, score in [0, 1].
    pub score_confused_mean: f64,
    /// Mean score of a spurious detection, score in [0, 1].
    pub score_spurious_mean: f64,
    /// Standard deviation of the Gaussian score noise, score units.
    pub score_std: f64,
    /// Scores are clamped to [score_min, 1], score units.
    pub score_min: f64,
}

impl Default for SimulatedDetectorConfig {
    fn default() -> Self {
        SimulatedDetectorConfig {
            error_model: true,
            seed: 17,
            check_frame_ids: true,
            p_max: 0.95,
            d50_m: 4.0,
            distance_width_m: 0.6,
            unknown_distance_m: 5.0,
            occlusion_enabled: true,
            visible_fraction_min: 0.03,
            visible_fraction_full: 0.25,
            size_prior_m2: default_size_priors(),
            default_size_prior_m2: 0.5,
            min_pixels: 60,
            mask_side_cut_max: 0.12,
            mask_boundary_drop: 0.5,
            confusion: default_confusions(),
            per_class: BTreeMap::new(),
            stickiness: 0.85,
            transient_confusion_scale: 0.01,
            spurious_rate: 0.003,
            spurious_object_fraction: 0.5,
            spurious_min_side_px: 24,
            spurious_max_side_px: 96,
            score_true_mean: 0.93,
            score_confused_mean: 0.85,
            score_spurious_mean: 0.8,
            score_std: 0.05,
            score_min: 0.5,
        }
    }
}

/// Default frontal areas, m² (rough sizes of the furniture the embedded world places).
pub fn default_size_priors() -> BTreeMap<ObjectClass, f64> {
    use ObjectClass as O;
    [
        (O::Chair, 0.45),
        (O::Armchair, 0.7),
        (O::Sofa, 1.6),
        (O::Bed, 2.0),
        (O::PottedPlant, 0.35),
        (O::Shrub, 0.6),
        (O::Vase, 0.1),
        (O::Toilet, 0.3),
        (O::Sink, 0.25),
        (O::Bathtub, 0.9),
        (O::Tv, 0.6),
        (O::Picture, 0.4),
        (O::Table, 0.9),
        (O::LowTable, 0.45),
        (O::Cabinet, 0.9),
        (O::ChestOfDrawers, 0.8),
        (O::Shelf, 1.2),
        (O::Rug, 1.2),
        (O::Step, 0.4),
    ]
    .into_iter()
    .collect()
}

/// Default look-alike confusions, probability per instance. Goal targets (chair, bed, plant,
/// toilet, tv_monitor, sofa) make false targets; the look-alike classes' totals to a goal are
/// 0.06–0.15. `low_table` is already a table in ground truth, so its entries go elsewhere.
pub fn default_confusions() -> BTreeMap<ObjectClass, BTreeMap<Category, f64>> {
    use Category as C;
    use ObjectClass as O;
    let rows: [(ObjectClass, &[(Category, f64)]); 14] = [
        (O::Armchair, &[(C::Sofa, 0.15)]),
        (O::Chair, &[(C::Sofa, 0.03)]),
        (O::Sofa, &[(C::Chair, 0.04), (C::Bed, 0.04)]),
        (O::Bed, &[(C::Sofa, 0.04)]),
        (O::Cabinet, &[(C::Toilet, 0.06), (C::TvMonitor, 0.04)]),
        (O::Sink, &[(C::Toilet, 0.12)]),
        (O::Bathtub, &[(C::Toilet, 0.06), (C::Bed, 0.02)]),
        (O::Toilet, &[(C::Sink, 0.03)]),
        (O::Picture, &[(C::TvMonitor, 0.15)]),
        (O::Vase, &[(C::Plant, 0.12)]),
        (O::Shrub, &[(C::Plant, 0.15)]),
        (O::ChestOfDrawers, &[(C::Cabinet, 0.15), (C::TvMonitor, 0.03)]),
        (O::LowTable, &[(C::Bed, 0.04), (C::Sofa, 0.04)]),
        (O::Shelf, &[(C::Cabinet, 0.10), (C::TvMonitor, 0.03)]),
    ];
    rows.into_iter()
        .map(|(class, row)| (class, row.iter().copied().collect()))
        .collect()
}

fn check_prob(field: &str, v: f64) -> Result<(), PerceptionError> {
    if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
        return Err(PerceptionError::config(
            field,
            v,
            "must be a probability in [0, 1]",
        ));
    }
    Ok(())
}

fn check_pos(field: &str, v: f64) -> Result<(), PerceptionError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(PerceptionError::config(field, v, "must be finite and > 0"));
    }
    Ok(())
}

impl SimulatedDetectorConfig {
    /// Checks every value; the error names the field and what range it needs.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        check_prob("simulated.p_max", self.p_max)?;
        for (class, [p, d50]) in &self.per_class {
            check_prob(&format!("simulated.per_class.{}", class.name()), *p)?;
            if !d50.is_finite() {
                return Err(PerceptionError::config(
                    format!("simulated.per_class.{}", class.name()),
                    d50,
                    "[p_max, d50_m]: d50_m must be a finite distance in metres",
                ));
            }
        }
        if !self.d50_m.is_finite() {
            return Err(PerceptionError::config(
                "simulated.d50_m",
                self.d50_m,
                "must be finite",
            ));
        }
        check_pos("simulated.distance_width_m", self.distance_width_m)?;
        if !(self.unknown_distance_m.is_finite() && self.unknown_distance_m >= 0.0) {
            let v = self.unknown_distance_m;
            return Err(PerceptionError::config(
                "simulated.unknown_distance_m",
                v,
                "must be finite and >= 0",
            ));
        }
        check_prob("simulated.visible_fraction_min", self.visible_fraction_min)?;
        check_prob("simulated.visible_fraction_full", self.visible_fraction_full)?;
        if self.visible_fraction_full <= self.visible_fraction_min {
            let v = self.visible_fraction_full;
            return Err(PerceptionError::config(
                "simulated.visible_fraction_full",
                v,
                "must be greater than visible_fraction_min",
            ));
        }
        for (class, &a) in &self.size_prior_m2 {
            check_pos(&format!("simulated.size_prior_m2.{}", class.name()), a)?;
        }
        check_pos("simulated.default_size_prior_m2", self.default_size_prior_m2)?;
        if !(self.mask_side_cut_max.is_finite() && (0.0..0.5).contains(&self.mask_side_cut_max)) {
            let v = self.mask_side_cut_max;
            return Err(PerceptionError::config(
                "simulated.mask_side_cut_max",
                v,
                "must be in [0, 0.5)",
            ));
        }
        check_prob("simulated.mask_boundary_drop", self.mask_boundary_drop)?;
        for (class, row) in &self.confusion {
            let mut sum = 0.0;
            for (cat, &p) in row {
                check_prob(&format!("simulated.confusion.{}.{}", class.name(), cat.name()), p)?;
                if class.category() == Some(*cat) {
                    let f = format!("simulated.confusion.{}.{}", class.name(), cat.name());
                    return Err(PerceptionError::config(
                        f,
                        p,
                        "a class cannot be confused with its own category",
                    ));
                }
                sum += p;
            }
            if sum > 1.0 + 1e-9 {
                let f = format!("simulated.confusion.{}", class.name());
                return Err(PerceptionError::config(
                    f,
                    sum,
                    "probabilities of one class must sum to <= 1",
                ));
            }
        }
        check_prob("simulated.stickiness", self.stickiness)?;
        check_prob(
            "simulated.transient_confusion_scale",
            self.transient_confusion_scale,
        )?;
        if !(self.spurious_rate.is_finite() && (0.0..=20.0).contains(&self.spurious_rate)) {
            let v = self.spurious_rate;
            return Err(PerceptionError::config(
                "simulated.spurious_rate",
                v,
                "must be in [0, 20] per frame",
            ));
        }
        check_prob(
            "simulated.spurious_object_fraction",
            self.spurious_object_fraction,
        )?;
        if self.spurious_min_side_px == 0 || self.spurious_min_side_px > self.spurious_max_side_px {
            let v = self.spurious_min_side_px;
            return Err(PerceptionError::config(
                "simulated.spurious_min_side_px",
                v,
                "must be >= 1 and <= spurious_max_side_px",
            ));
        }
        check_prob("simulated.score_true_mean", self.score_true_mean)?;
        check_prob("simulated.score_confused_mean", self.score_confused_mean)?;
        check_prob("simulated.score_spurious_mean", self.score_spurious_mean)?;
        check_prob("simulated.score_min", self.score_min)?;
        if !(self.score_std.is_finite() && self.score_std >= 0.0) {
            return Err(PerceptionError::config(
                "simulated.score_std",
                self.score_std,
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }

    /// Detection probability from distance alone (the logistic of `p_max`, `d50_m`,
    /// `distance_width_m`); `None` distance uses `unknown_distance_m`.
    pub fn p_distance(&self, distance_m: Option<f64>) -> f64 {
        self.p_distance_of(None, distance_m)
    }

    /// [`Self::p_distance`] with `class`'s own `[p_max, d50_m]` from `per_class` when it has one.
    pub fn p_distance_of(&self, class: Option<ObjectClass>, distance_m: Option<f64>) -> f64 {
        let d = distance_m.unwrap_or(self.unknown_distance_m);
        let [p_max, d50] = class
            .and_then(|c| self.per_class.get(&c).copied())
            .unwrap_or([self.p_max, self.d50_m]);
        // p(d) = p_max / (1 + exp((d - d50) / width))
        p_max / (1.0 + ((d - d50) / self.distance_width_m).exp())
    }

    /// Occlusion factor in [0, 1] for a visible fraction (1 when occlusion is off).
    pub fn occlusion_factor(&self, visible_fraction: f64) -> f64 {
        if !self.occlusion_enabled {
            return 1.0;
        }
        let (lo, hi) = (self.visible_fraction_min, self.visible_fraction_full);
        ((visible_fraction - lo) / (hi - lo)).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_values_fail() {
        let c = SimulatedDetectorConfig::default();
        c.validate().unwrap();
        let mut bad = c.clone();
        bad.p_max = 1.5;
        assert!(bad.validate().is_err());
        let mut bad = c.clone();
        bad.distance_width_m = 0.0;
        assert!(bad.validate().is_err());
        let mut bad = c.clone();
        bad.confusion
            .entry(ObjectClass::Sink)
            .or_default()
            .insert(Category::Chair, 0.95);
        assert!(bad.validate().is_err());
        let mut bad = c.clone();
        bad.confusion
            .entry(ObjectClass::Chair)
            .or_default()
            .insert(Category::Chair, 0.1);
        assert!(bad.validate().is_err());
        let mut bad = c;
        bad.visible_fraction_full = 0.01;
        assert!(bad.validate().is_err());
    }

    #[test]
    fn distance_model_is_logistic() {
        let c = SimulatedDetectorConfig::default();
        assert!((c.p_distance(Some(c.d50_m)) - c.p_max / 2.0).abs() < 1e-12);
        assert!(c.p_distance(Some(1.0)) > c.p_distance(Some(3.0)));
        assert_eq!(c.p_distance(None), c.p_distance(Some(c.unknown_distance_m)));
        assert_eq!(c.occlusion_factor(0.0), 0.0);
        assert_eq!(c.occlusion_factor(1.0), 1.0);
    }
}
