//! `[policy.target_fusion]`: the weights and switches of target-centric fusion
//! ([`crate::fusion`]) and its miss model ([`crate::miss_model`]).

use crate::miss_model::{MissModel, MissModelError};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How a frame that should have shown an object and did not detect it counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MissModelKind {
    /// Every miss is worth `miss_logodds`.
    #[default]
    Constant,
    /// A miss is worth `ln((1 - P(detect)) / (1 - q))` from the detector's fitted miss model
    /// (`miss_model_path`; docs/detection.md "The miss model").
    Detector,
}

/// `[policy.target_fusion]` config section. All weights are our choice (no paper value).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FusionConfig {
    /// false = the paper's per-frame rule (one yes verifies, one no marks every live cell).
    pub enabled: bool,
    /// Log-odds per frame that detected the object.
    pub hit_logodds: f64,
    /// At most this much log-odds from hits in total.
    pub max_hit_logodds: f64,
    /// Log-odds per frame that should have seen it and did not detect it (<= 0).
    pub miss_logodds: f64,
    /// Log-odds of a verifier yes / no / unsure answer.
    pub yes_logodds: f64,
    pub no_logodds: f64,
    pub unsure_logodds: f64,
    /// Commit (target goal) at this log-odds or more; release below `commit - hysteresis`.
    pub commit_logodds: f64,
    pub hysteresis_logodds: f64,
    /// False target at this log-odds or less.
    pub reject_logodds: f64,
    /// Steps between two verifier queries about one object.
    pub requery_steps: u32,
    /// Back-projected mask pixels (every second pixel, every second row) that must land on an
    /// object to tie a detection to it.
    pub min_votes: u32,
    /// A miss counts only for objects between these ranges from the camera, metres.
    pub miss_min_range_m: f32,
    pub miss_max_range_m: f32,
    /// `constant` (`miss_logodds` per miss) or `detector` (the fitted miss model).
    pub miss_model: MissModelKind,
    /// The miss model file ("" = the built-in `config/miss_model.toml`).
    pub miss_model_path: String,
    /// The detector miss model's log-odds per miss are clamped to `[miss_floor_logodds, 0]`.
    pub miss_floor_logodds: f64,
    /// The loaded miss model (set by [`FusionConfig::load_miss_model`]; not a config key).
    #[serde(skip)]
    pub loaded_miss_model: Option<Arc<MissModel>>,
}

impl Default for FusionConfig {
    fn default() -> Self {
        FusionConfig {
            enabled: false,
            hit_logodds: 0.4,
            max_hit_logodds: 4.0,
            miss_logodds: -0.2,
            yes_logodds: 2.0,
            no_logodds: -2.0,
            unsure_logodds: 0.0,
            commit_logodds: 2.0,
            hysteresis_logodds: 1.0,
            reject_logodds: -2.0,
            requery_steps: 5,
            min_votes: 3,
            miss_min_range_m: 0.5,
            miss_max_range_m: 3.0,
            miss_model: MissModelKind::Constant,
            miss_model_path: String::new(),
            miss_floor_logodds: -3.0,
            loaded_miss_model: None,
        }
    }
}

impl FusionConfig {
    /// Loads the miss model when fusion uses it and it is not loaded yet.
    pub fn load_miss_model(&mut self) -> Result<(), MissModelError> {
        if self.enabled && self.miss_model == MissModelKind::Detector && self.loaded_miss_model.is_none() {
            self.loaded_miss_model = Some(Arc::new(MissModel::load(&self.miss_model_path)?));
        }
        Ok(())
    }

    /// The miss model in use, if any.
    pub fn detector_miss_model(&self) -> Option<&MissModel> {
        match self.miss_model {
            MissModelKind::Detector => self.loaded_miss_model.as_deref(),
            MissModelKind::Constant => None,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let all = [
            self.hit_logodds,
            self.max_hit_logodds,
            self.miss_logodds,
            self.yes_logodds,
            self.no_logodds,
            self.unsure_logodds,
            self.commit_logodds,
            self.hysteresis_logodds,
            self.reject_logodds,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("target_fusion: every log-odds must be a finite number".into());
        }
        if self.reject_logodds >= self.commit_logodds - self.hysteresis_logodds.max(0.0) {
            return Err(format!(
                "target_fusion: reject_logodds {} must be below commit_logodds - hysteresis_logodds ({})",
                self.reject_logodds,
                self.commit_logodds - self.hysteresis_logodds
            ));
        }
        if self.hit_logodds < 0.0 || self.miss_logodds > 0.0 || self.hysteresis_logodds < 0.0 {
            return Err(
                "target_fusion: hit_logodds and hysteresis_logodds must be >= 0, miss_logodds <= 0".into(),
            );
        }
        if !(self.miss_floor_logodds.is_finite() && self.miss_floor_logodds < 0.0) {
            return Err(format!(
                "target_fusion: miss_floor_logodds {} must be a negative number",
                self.miss_floor_logodds
            ));
        }
        let r = (self.miss_min_range_m, self.miss_max_range_m);
        if !(r.0.is_finite() && r.1.is_finite() && 0.0 <= r.0 && r.0 < r.1) {
            return Err(format!(
                "target_fusion: miss ranges {r:?} must be 0 <= min < max metres"
            ));
        }
        Ok(())
    }
}
