//! The detector's miss model: how likely the detector was to fire on a goal object that was in
//! view, so that target-centric fusion can weigh a frame that did not detect it
//! (docs/detection.md "The miss model").
//!
//! Per goal category, `P(detect | d, w) = σ(a + b·d + c·ln w)`: `d` the distance to the object
//! (metres), `w` its visible width in pixels at a 640-pixel-wide image. The file is written by
//! `trihelper perception fit-miss-model` from the bench frames and the real detector, with the
//! detector and score threshold it was fitted for (its provenance), and a miss is then worth
//! `ln((1 − P(detect)) / (1 − q))` log-odds, `q` the rate at which the detector fires again on an
//! object that is not of the category but was once taken for it (a look-alike's repeat rate,
//! measured on the same frames).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use th_types::Category;

/// The shipped model (fitted to NanoDet at the default threshold; regenerate with
/// `trihelper perception fit-miss-model`).
const BUILTIN: &str = include_str!("../../../config/miss_model.toml");

/// Image width the visible widths are measured at, pixels.
pub const REFERENCE_WIDTH_PX: f32 = 640.0;

/// Where a miss model came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissProvenance {
    /// Detector model name (`nanodet`, `centernet`).
    pub detector: String,
    /// Score threshold per goal category the detector ran at (category name → score).
    pub score_thresholds: BTreeMap<String, f32>,
    /// Bench frames, houses, first seed, furniture and preset the fit used.
    pub frames: usize,
    pub houses: usize,
    pub first_seed: u64,
    pub furniture: String,
    pub preset: String,
}

/// One category's fitted detection probability and look-alike repeat rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategoryMissFit {
    /// Logistic coefficients: intercept, per metre of distance, per unit of ln(width px).
    pub intercept: f64,
    pub per_m: f64,
    pub per_ln_px: f64,
    /// Sightings the fit rests on, and how many the detector detected.
    pub sightings: usize,
    pub detected: usize,
    /// P(the detector fires as this category | an object of another class it once took for
    /// this category is in view), in [0, 1).
    pub false_repeat_rate: f64,
}

impl CategoryMissFit {
    /// `P(detect)` at distance `d` metres and visible width `w` pixels (at 640 wide).
    pub fn p_detect(&self, d: f32, w: f32) -> f64 {
        let z = self.intercept + self.per_m * d as f64 + self.per_ln_px * (w.max(1.0) as f64).ln();
        1.0 / (1.0 + (-z).exp())
    }
}

/// The whole model file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissModel {
    pub provenance: MissProvenance,
    /// Goal category name → fit.
    pub categories: BTreeMap<String, CategoryMissFit>,
}

/// A miss model that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum MissModelError {
    #[error("miss model {path}: {source} (regenerate it with `trihelper perception fit-miss-model`)")]
    Read { path: String, source: std::io::Error },
    #[error("miss model {path}: {msg} (regenerate it with `trihelper perception fit-miss-model`)")]
    Parse { path: String, msg: String },
}

impl MissModel {
    /// Loads `path` ("" = the built-in model).
    pub fn load(path: &str) -> Result<MissModel, MissModelError> {
        if path.is_empty() {
            return Self::parse(BUILTIN, "built-in config/miss_model.toml");
        }
        let text = std::fs::read_to_string(path).map_err(|source| MissModelError::Read {
            path: path.into(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks a model file's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<MissModel, MissModelError> {
        let err = |msg: String| MissModelError::Parse {
            path: origin.into(),
            msg,
        };
        let m: MissModel = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        for (name, f) in &m.categories {
            if Category::from_name(name).is_none() {
                return Err(err(format!("unknown category `{name}`")));
            }
            let finite = [f.intercept, f.per_m, f.per_ln_px].iter().all(|v| v.is_finite());
            if !finite || !(0.0..1.0).contains(&f.false_repeat_rate) {
                return Err(err(format!(
                    "category `{name}`: coefficients must be finite and false_repeat_rate in [0, 1)"
                )));
            }
        }
        Ok(m)
    }

    /// The fit of `c`, if the model has one.
    pub fn category(&self, c: Category) -> Option<&CategoryMissFit> {
        self.categories.get(c.name())
    }

    /// The log-odds a miss of a `c` object at `d` metres, `w` pixels wide (at 640) is worth:
    /// `ln((1 − p) / (1 − q))`, clamped to `[floor, 0]`; `None` when the model has no fit for `c`.
    pub fn miss_logodds(&self, c: Category, d: f32, w: f32, floor: f64) -> Option<f64> {
        let f = self.category(c)?;
        let p = f.p_detect(d, w).clamp(0.0, 1.0 - 1e-6);
        let v = ((1.0 - p) / (1.0 - f.false_repeat_rate)).ln();
        Some(v.clamp(floor.min(0.0), 0.0))
    }

    /// Whether the model was fitted for `detector` at these per-category thresholds (within
    /// 0.005); the mismatching part otherwise, for an error message.
    pub fn check_fits(&self, detector: &str, thresholds: &BTreeMap<String, f32>) -> Result<(), String> {
        let p = &self.provenance;
        if p.detector != detector {
            return Err(format!("fitted for {}, the detector is {detector}", p.detector));
        }
        for (c, t) in thresholds {
            match p.score_thresholds.get(c) {
                Some(f) if (f - t).abs() <= 0.005 => {}
                f => {
                    return Err(format!(
                        "fitted at {c} score {}, the detector runs at {t}",
                        f.map_or("(none)".to_string(), |v| v.to_string())
                    ))
                }
            }
        }
        Ok(())
    }
}

/// Logistic regression `P(y) = σ(β·x)` with `x = (1, d, ln w)` by Newton's method (IRLS), with
/// an L2 penalty `ridge` on the two slopes (not the intercept), which keeps a category with few
/// sightings or perfectly separated ones finite. `samples` are `(d, w, detected)`.
pub fn fit_logistic(samples: &[(f64, f64, bool)], ridge: f64) -> [f64; 3] {
    let mut beta = [0.0f64; 3];
    let n = samples.len().max(1) as f64;
    let rate = samples.iter().filter(|s| s.2).count() as f64 / n;
    beta[0] = (rate.clamp(0.01, 0.99) / (1.0 - rate.clamp(0.01, 0.99))).ln();
    for _ in 0..50 {
        let mut g = [0.0f64; 3];
        let mut h = [[0.0f64; 3]; 3];
        for &(d, w, y) in samples {
            let x = [1.0, d, w.max(1.0).ln()];
            let z: f64 = (0..3).map(|k| beta[k] * x[k]).sum();
            let p = 1.0 / (1.0 + (-z).exp());
            let r = y as u8 as f64 - p;
            let v = (p * (1.0 - p)).max(1e-9);
            for ((ga, ha), xa) in g.iter_mut().zip(h.iter_mut()).zip(x) {
                *ga += r * xa;
                for (hab, xb) in ha.iter_mut().zip(x) {
                    *hab += v * xa * xb;
                }
            }
        }
        // The ridge on the two slopes.
        g[1] -= ridge * beta[1];
        g[2] -= ridge * beta[2];
        h[1][1] += ridge;
        h[2][2] += ridge;
        h[0][0] += 1e-9;
        let Some(step) = solve3(h, g) else { break };
        for (b, d) in beta.iter_mut().zip(step) {
            *b += d;
        }
        if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-9 {
            break;
        }
    }
    beta
}

/// Solves `a · x = b` for a 3×3 system (Gaussian elimination with partial pivoting).
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let piv = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let (pivot, pb) = (a[col], b[col]);
        for (ar, br) in a.iter_mut().zip(b.iter_mut()).skip(col + 1) {
            let f = ar[col] / pivot[col];
            for (v, p) in ar.iter_mut().zip(pivot).skip(col) {
                *v -= f * p;
            }
            *br -= f * pb;
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let s: f64 = (row + 1..3).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logistic_fit_recovers_a_known_model() {
        // y ~ σ(1 − 0.8 d + 0.5 ln w) on a grid, with fractional outcomes by repetition.
        let truth = |d: f64, w: f64| 1.0 / (1.0 + (-(1.0 - 0.8 * d + 0.5 * w.ln())).exp());
        let mut s = Vec::new();
        for di in 0..10 {
            for wi in 0..8 {
                let (d, w) = (0.5 + di as f64 * 0.4, 10.0 * 2f64.powi(wi));
                let p = truth(d, w);
                for k in 0..40 {
                    s.push((d, w, (k as f64 + 0.5) / 40.0 < p));
                }
            }
        }
        let b = fit_logistic(&s, 1e-6);
        assert!(
            (b[0] - 1.0).abs() < 0.2 && (b[1] + 0.8).abs() < 0.08 && (b[2] - 0.5).abs() < 0.06,
            "{b:?}"
        );
        // Perfect separation stays finite with a ridge.
        let sep: Vec<_> = (0..20).map(|i| (i as f64 * 0.2, 50.0, i < 10)).collect();
        assert!(fit_logistic(&sep, 1.0).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn the_builtin_model_loads_and_a_wider_view_makes_a_miss_weigh_more() {
        let m = MissModel::load("").expect("built-in miss model");
        for c in Category::GOALS {
            // At one distance, the wider the object in the image, the likelier the detector was
            // to fire, so the more a miss counts against it.
            let wide = m
                .miss_logodds(c, 2.0, 300.0, -3.0)
                .expect("every goal category is fitted");
            let narrow = m.miss_logodds(c, 2.0, 30.0, -3.0).unwrap();
            assert!(
                wide <= narrow && narrow <= 0.0 && wide >= -3.0,
                "{c:?}: wide {wide} narrow {narrow}"
            );
            assert!(m.category(c).unwrap().sightings > 0);
        }
    }

    #[test]
    fn bad_files_are_refused_with_the_command_to_run() {
        let e = MissModel::parse("provenance = 3", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("fit-miss-model"), "{e}");
        let mut m = MissModel::load("").unwrap();
        let mut t = m.provenance.score_thresholds.clone();
        assert!(m.check_fits(&m.provenance.detector.clone(), &t).is_ok());
        t.insert("bed".into(), 0.9);
        assert!(m
            .check_fits(&m.provenance.detector.clone(), &t)
            .unwrap_err()
            .contains("bed"));
        assert!(m.check_fits("other", &BTreeMap::new()).is_err());
        m.categories.get_mut("bed").unwrap().false_repeat_rate = 1.5;
        let text = toml::to_string(&m).unwrap();
        assert!(MissModel::parse(&text, "y.toml").is_err());
        assert!(MissModel::load("/nonexistent/miss.toml").is_err());
    }
}
