//! The composed application config: every component's section plus `[runtime]` and `[eval]`.
//!
//! Layers, later wins: built-in defaults (each struct's `Default` = the paper's values) ← the file
//! given with `--config` ← the method file `config/methods/<method>.toml` (compiled in; or
//! `<methods_dir>/<method>.toml` when a folder is given) ← CLI overrides (`section.key=value`).
//! Every layer is checked on its own first, so an unknown key is reported with the key and the
//! file it came from. Nothing here reads a file the user did not name: the binary runs the same
//! from any working directory.

pub mod methods;
pub mod runtime;

use methods::method_layer;
pub use methods::BUILTIN_METHODS;
pub use runtime::{
    ExternalConfig, Mode, OverrunPolicy, RenderRgb, RuntimeConfig, StageTable, WorldBackendKind,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use th_mapping::MappingConfig;
use th_perception::PerceptionConfig;
use th_planner::PlannerConfig;
use th_policy::{Method, PolicyConfig};
use th_world::WorldConfig;

/// Why a config could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}; check the path given with --config")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("invalid config in {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("bad override `{0}`: write it as section.key=value, e.g. runtime.mode=\"realtime\"")]
    Override(String),
    #[error("invalid value in section [{section}]: {message}")]
    Invalid { section: &'static str, message: String },
}

/// Everything one run needs, one field per TOML section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AppConfig {
    /// `[world]`: the embedded world (scene preset, episodes, camera), th-world.
    pub world: WorldConfig,
    /// `[perception]` (th-perception).
    pub perception: PerceptionConfig,
    /// `[mapping]` (th-mapping).
    pub mapping: MappingConfig,
    /// `[planner]` (th-planner).
    pub planner: PlannerConfig,
    /// `[policy]` (th-policy).
    pub policy: PolicyConfig,
    /// `[runtime]`: scheduler budgets, deadlines, overrun policies, mode.
    pub runtime: RuntimeConfig,
    /// `[eval]`: evaluation harness settings.
    pub eval: EvalConfig,
}

impl AppConfig {
    /// Whether some stage of this config reads the observation's colour image (the recorder is
    /// the runner's business: it sets `render_rgb = "always"`).
    pub fn needs_rgb(&self) -> bool {
        self.runtime.render_rgb == RenderRgb::Always
            || self.perception.backend == th_perception::Backend::Coco
            || matches!(
                self.policy.verifier,
                th_policy::config::VerifierKind::HttpVlm | th_policy::config::VerifierKind::SecondLook
            )
    }

    /// `policy.verifier = "auto"`: the second look when a real detector runs (README "Real
    /// perception", the verifier ablation), else the simulated VLM.
    fn resolve_verifier(&mut self) {
        use th_policy::config::VerifierKind;
        if self.policy.verifier == VerifierKind::Auto {
            self.policy.verifier = if self.perception.backend == th_perception::Backend::Coco {
                VerifierKind::SecondLook
            } else {
                VerifierKind::SimulatedVlm
            };
        }
    }
}

/// `[eval]`: failure-class parameters and what pictures to draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// An episode "ended stuck" (collision failure class) when the agent stayed within
    /// `no_progress_radius_m` of its final position for at least this many trailing steps
    /// (our choice: 50 = TriHelper's replan limit, released L3MVN `agents/sem_exp.py`).
    pub no_progress_steps: u32,
    /// Radius of "no progress", metres (our choice: 0.25 m = one forward step, paper §IV-C-1).
    pub no_progress_radius_m: f32,
    /// Trajectory pictures drawn for successes (our choice: 4).
    pub success_pictures: usize,
    /// Trajectory pictures drawn per failure class (our choice: 3).
    pub failure_pictures: usize,
    /// Resamples of the bootstrap behind every 95 % interval (our choice: 2000; the interval's
    /// ends move by well under a point between seeds at this count, docs/eval.md).
    pub bootstrap_resamples: usize,
    /// Seed of the bootstrap's resampling (fixed, so a summary is reproducible).
    pub bootstrap_seed: u64,
    /// A detection failure "stopped at" the nearest object when it lies within this distance of
    /// the final position, metres; farther, it stopped at nothing (our choice: 1.0 m, about
    /// the distance at which the agent's view of an object fills the frame).
    pub stop_object_radius_m: f32,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            no_progress_steps: 50,
            no_progress_radius_m: 0.25,
            success_pictures: 4,
            failure_pictures: 3,
            bootstrap_resamples: 2000,
            bootstrap_seed: 0x7e5a,
            stop_object_radius_m: 1.0,
        }
    }
}

/// Where the layers come from.
#[derive(Debug, Clone, Default)]
pub struct ConfigSources {
    /// The `--config` file (any subset of the sections).
    pub file: Option<PathBuf>,
    /// `--method`: sets `policy.method` and applies the method's file (built in, or
    /// `<methods_dir>/<method>.toml` when that folder is given and holds it).
    pub method: Option<Method>,
    /// Folder of the method files; `None` (the default): the method files of `config/methods`
    /// compiled into the binary ([`BUILTIN_METHODS`]).
    pub methods_dir: Option<PathBuf>,
    /// CLI overrides, applied last, as (dotted key, value).
    pub overrides: Vec<(String, toml::Value)>,
}

impl ConfigSources {
    /// Adds an override from `section.key=value` text (the value is TOML; bare words are strings).
    pub fn push_override_str(&mut self, text: &str) -> Result<(), ConfigError> {
        let (k, v) = text
            .split_once('=')
            .ok_or_else(|| ConfigError::Override(text.to_string()))?;
        let k = k.trim();
        if k.split('.').count() < 2 || k.split('.').any(str::is_empty) {
            return Err(ConfigError::Override(text.to_string()));
        }
        let v = parse_value(v.trim());
        self.overrides.push((k.to_string(), v));
        Ok(())
    }

    /// Adds an override with a typed value.
    pub fn set(&mut self, key: &str, value: impl Into<toml::Value>) {
        self.overrides.push((key.to_string(), value.into()));
    }
}

/// Parses a CLI value as TOML, falling back to a plain string.
fn parse_value(v: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("x = {v}")) {
        Ok(mut t) => t
            .remove("x")
            .unwrap_or_else(|| toml::Value::String(v.to_string())),
        Err(_) => toml::Value::String(v.to_string()),
    }
}

impl AppConfig {
    /// Loads and merges all layers, then validates every section.
    pub fn load(src: &ConfigSources) -> Result<AppConfig, ConfigError> {
        let mut merged = toml::Table::new();
        let mut explicit_switch = false;
        if let Some(path) = &src.file {
            let t = read_layer(path)?;
            explicit_switch |= sets_helper_switch(&t);
            merge(&mut merged, t);
        }
        if let Some(m) = src.method {
            let name = method_name(m);
            let mut t = toml::Table::new();
            let mut p = toml::Table::new();
            p.insert("method".into(), toml::Value::String(name.clone()));
            t.insert("policy".into(), toml::Value::Table(p));
            merge(&mut merged, t);
            if let Some(t) = method_layer(src.methods_dir.as_deref(), &name)? {
                explicit_switch |= sets_helper_switch(&t);
                merge(&mut merged, t);
            }
        }
        if !src.overrides.is_empty() {
            let mut t = toml::Table::new();
            for (k, v) in &src.overrides {
                insert_dotted(&mut t, k, v.clone())?;
            }
            check_layer(&t, "command-line overrides")?;
            explicit_switch |= sets_helper_switch(&t);
            merge(&mut merged, t);
        }
        let mut cfg: AppConfig = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse {
                origin: "merged config".into(),
                message: e.to_string(),
            })?;
        if !explicit_switch {
            cfg.policy.apply_method();
        }
        cfg.resolve_furniture();
        cfg.validate()?;
        Ok(cfg)
    }

    /// With a real detector, the perception budget is at least
    /// `runtime.perception_budget_detector_ms`.
    fn resolve_detector_budget(&mut self) {
        if self.perception.backend == th_perception::Backend::Coco {
            let b = &mut self.runtime.budgets_ms.perception;
            *b = b.max(self.runtime.perception_budget_detector_ms);
        }
    }

    /// `world.furniture = "auto"` with a real detector: the Sweet Home 3D catalog (the detector
    /// finds procedural box furniture far less often; README "Real perception"), when installed.
    pub fn resolve_furniture(&mut self) {
        self.resolve_derived();
        let w = &mut self.world;
        if w.furniture != th_world::FurnitureChoice::Auto
            || !w.furniture_dir.is_empty()
            || self.perception.backend != th_perception::Backend::Coco
        {
            return;
        }
        match th_world::assets::locate_sh3d_catalog("") {
            Ok(_) => w.furniture = th_world::FurnitureChoice::Sweethome3d,
            Err(missing) => tracing::warn!(
                "the COCO detector runs on procedural box furniture, where its recall is much lower: \
                 {missing}"
            ),
        }
    }

    /// Parses one TOML text as the whole config (defaults for what it leaves out).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<AppConfig, ConfigError> {
        let t: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let explicit = sets_helper_switch(&t);
        let mut cfg: AppConfig =
            toml::Value::Table(t)
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    origin: origin.to_string(),
                    message: e.to_string(),
                })?;
        if !explicit {
            cfg.policy.apply_method();
        }
        cfg.resolve_derived();
        cfg.validate()?;
        Ok(cfg)
    }

    /// What follows from other keys, for every way a config is read ([`AppConfig::load`] and
    /// [`AppConfig::from_toml_str`]; a config built in code calls it before use): the detector's
    /// perception budget and `verifier = "auto"`. Idempotent.
    pub fn resolve_derived(&mut self) {
        self.resolve_detector_budget();
        self.resolve_verifier();
    }

    /// Runs every section's own validation.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let inv = |section, e: &dyn std::fmt::Display| ConfigError::Invalid {
            section,
            message: e.to_string(),
        };
        self.world.validate().map_err(|e| inv("world", &e))?;
        self.perception.validate().map_err(|e| inv("perception", &e))?;
        self.mapping.validate().map_err(|e| inv("mapping", &e))?;
        self.planner.validate().map_err(|e| inv("planner", &e))?;
        self.policy.validate().map_err(|e| inv("policy", &e))?;
        self.runtime.validate().map_err(|e| inv("runtime", &e))?;
        self.check_miss_model().map_err(|e| inv("policy", &e))?;
        if self.runtime.world_backend == WorldBackendKind::External {
            self.runtime.external.validate().map_err(|e| inv("runtime", &e))?;
            // An external peer sends no ground truth: the sensor models that read it cannot run.
            if self.perception.backend == th_perception::Backend::Simulated {
                return Err(inv(
                    "perception",
                    &"the simulated detector reads ground truth, which an external environment does not send:                       use perception.backend = \"coco\" (--perception coco; bash scripts/fetch_models.sh --detector)",
                ));
            }
            if self.policy.verifier == th_policy::config::VerifierKind::SimulatedVlm {
                return Err(inv(
                    "policy",
                    &"the simulated VLM reads ground truth, which an external environment does not send: use                       verifier = \"second_look\" or \"http_vlm\"",
                ));
            }
        }
        if !(self.eval.no_progress_radius_m.is_finite() && self.eval.no_progress_radius_m > 0.0) {
            return Err(inv(
                "eval",
                &"no_progress_radius_m must be a positive number of metres",
            ));
        }
        if self.eval.bootstrap_resamples < 100 {
            return Err(inv(
                "eval",
                &format!(
                    "bootstrap_resamples = {} is too few for a 95 % interval: use at least 100 (default 2000)",
                    self.eval.bootstrap_resamples
                ),
            ));
        }
        if !(self.eval.stop_object_radius_m.is_finite() && self.eval.stop_object_radius_m > 0.0) {
            return Err(inv(
                "eval",
                &"stop_object_radius_m must be a positive number of metres",
            ));
        }
        Ok(())
    }

    /// With the real detector, a detector miss model must have been fitted for that detector and
    /// its thresholds (docs/detection.md "The miss model").
    fn check_miss_model(&self) -> Result<(), String> {
        let f = &self.policy.target_fusion;
        let used = self.policy.detection_helper
            && f.enabled
            && f.miss_model == th_policy::fusion::MissModelKind::Detector
            && self.perception.backend == th_perception::Backend::Coco;
        if !used {
            return Ok(());
        }
        let m = th_policy::miss_model::MissModel::load(&f.miss_model_path).map_err(|e| e.to_string())?;
        let coco = &self.perception.coco;
        m.check_fits(coco.model.name(), &coco.goal_thresholds()).map_err(|why| {
            format!(
                "target_fusion miss model {}: {why}; fit one for this detector with `trihelper perception                  fit-miss-model` and the same --config/--set, then point miss_model_path at it",
                if f.miss_model_path.is_empty() { "(built in)" } else { f.miss_model_path.as_str() }
            )
        })
    }

    /// The global-policy cadence in steps (`[policy] num_local_steps`, paper §IV-A: 10).
    pub fn cadence(&self) -> u32 {
        self.policy.num_local_steps.max(1)
    }

    /// The whole config as TOML text (what a run actually used).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# config could not be serialised: {e}\n"))
    }
}

/// The method's snake_case name (`trihelper`, `l3mvn`, ...).
pub fn method_name(m: Method) -> String {
    match toml::Value::try_from(m) {
        Ok(toml::Value::String(s)) => s,
        _ => format!("{m:?}").to_ascii_lowercase(),
    }
}

/// Parses a method from its snake_case name.
pub fn parse_method(name: &str) -> Option<Method> {
    toml::Value::String(name.trim().to_ascii_lowercase())
        .try_into()
        .ok()
}

pub(crate) fn read_layer(path: &Path) -> Result<toml::Table, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_layer(&text, &path.display().to_string())
}

pub(crate) fn parse_layer(text: &str, origin: &str) -> Result<toml::Table, ConfigError> {
    let t: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
        origin: origin.to_string(),
        message: e.to_string(),
    })?;
    check_layer(&t, origin)?;
    Ok(t)
}

/// Deserialises one layer alone so that an unknown key is reported against its own origin.
fn check_layer(t: &toml::Table, origin: &str) -> Result<(), ConfigError> {
    toml::Value::Table(t.clone())
        .try_into::<AppConfig>()
        .map(|_| ())
        .map_err(|e| ConfigError::Parse {
            origin: origin.to_string(),
            message: e.to_string(),
        })
}

fn sets_helper_switch(t: &toml::Table) -> bool {
    t.get("policy")
        .and_then(|p| p.as_table())
        .is_some_and(|p| p.keys().any(|k| k.ends_with("_helper")))
}

/// Deep merge: tables merge key by key, anything else is replaced.
fn merge(dst: &mut toml::Table, src: toml::Table) {
    for (k, v) in src {
        match (dst.get_mut(&k), v) {
            (Some(toml::Value::Table(d)), toml::Value::Table(s)) => merge(d, s),
            (_, v) => {
                dst.insert(k, v);
            }
        }
    }
}

fn insert_dotted(t: &mut toml::Table, key: &str, v: toml::Value) -> Result<(), ConfigError> {
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts
        .split_last()
        .ok_or_else(|| ConfigError::Override(key.to_string()))?;
    let mut cur = t;
    for p in path {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| ConfigError::Override(key.to_string()))?;
    }
    cur.insert(last.to_string(), v);
    Ok(())
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;
