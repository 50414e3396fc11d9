//! Configuration of the global policy (`[policy]` in `config/policy.toml`).
//!
//! `Default` gives the paper's values (TriHelper §IV); the released code's variants are exposed as
//! options named after the released L3MVN/TriHelper code. A method file under `config/methods/` overrides only
//! the keys that differ; [`PolicyConfig::apply_method`] sets the helper switches of a method.

use crate::error::PolicyError;
use serde::{Deserialize, Serialize};

/// Which navigation method the policy runs (baselines and ablations, paper §V Tables I-II).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Random walk: random goal points (or random actions, see [`RandomMode`]).
    Random,
    /// Frontier-based exploration (Yamauchi 1997): always the nearest frontier.
    Fbe,
    /// L3MVN: language-scored frontier, no helpers; any target cell in the map is the goal.
    L3mvn,
    /// L3MVN + Collision Helper only.
    Collision,
    /// L3MVN + Exploration Helper only.
    Exploration,
    /// L3MVN + Detection Helper only.
    Detection,
    /// All three helpers (the paper's method).
    Trihelper,
}

impl Method {
    /// (collision, exploration, detection) helper switches and the frontier rule of a method.
    pub fn switches(self) -> (bool, bool, bool, FrontierRule) {
        match self {
            Method::Random => (false, false, false, FrontierRule::Random),
            Method::Fbe => (false, false, false, FrontierRule::Nearest),
            Method::L3mvn => (false, false, false, FrontierRule::Language),
            Method::Collision => (true, false, false, FrontierRule::Language),
            Method::Exploration => (false, true, false, FrontierRule::Language),
            Method::Detection => (false, false, true, FrontierRule::Language),
            Method::Trihelper => (true, true, true, FrontierRule::Language),
        }
    }
}

/// How the policy picks among frontiers when no helper is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrontierRule {
    /// F_LLM = argmax P(F_i) (paper Eq. 2) with the released code's thresholds.
    Language,
    /// Nearest frontier by path cost (FBE, Yamauchi).
    Nearest,
    /// Best cost-utility score S^CU (paper Eq. 1) without language.
    CostUtility,
    /// Random goal points / random actions (random-walk baseline).
    Random,
}

/// What the random-walk baseline randomises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RandomMode {
    /// A uniformly random cell of the map window every `num_local_steps`, driven to by the planner.
    GoalPoints,
    /// A uniformly random action among forward / left / right every step (action override).
    Actions,
}

/// Which frontier scorer computes P(F_i).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScorerKind {
    /// The distilled prior table (`config/prior_table.toml`); no model needed.
    Table,
    /// The live all-MiniLM-L6-v2 model (cargo feature `minilm`).
    Minilm,
    /// An OpenAI-compatible chat endpoint; falls back to the table on error.
    Http,
}

/// Which verifier the Detection Helper asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VerifierKind {
    /// `second_look` when the perception stage runs a real detector, else `simulated_vlm`
    /// (resolved by the runtime's config loader; this crate alone treats it as `simulated_vlm`).
    Auto,
    /// A second COCO detector on an enlarged crop around the candidate (built by the runtime,
    /// which owns the detector; `[perception.second_look]`).
    SecondLook,
    /// Named sensor model over the world's ground truth ([`crate::SimulatedVlm`]).
    SimulatedVlm,
    /// OpenAI-compatible vision chat endpoint ([`crate::HttpVlm`]).
    HttpVlm,
    /// No double-check: every detection is accepted.
    None,
}

/// How a verifier's "unknown" (timeout, unparsable answer) is treated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnknownVerdict {
    /// Ask again at the next step the target is in view.
    Retry,
    /// Treat as yes.
    Accept,
    /// Treat as no (a false target).
    Reject,
}

/// The Collision Helper's response to a collision state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CollisionMode {
    /// Paper §IV-B-1: goal = centroid of G_max (Eq. 3-4).
    Centroid,
    /// Released code (released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`): after `untrap_block_threshold` blocked forwards,
    /// alternate turn and forward as an action override.
    Untrap,
    /// Both: the centroid goal and the untrap override.
    Both,
}

/// Where the Exploration Helper measures d from (paper Eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DormantReference {
    /// The live agent pose (paper).
    LivePose,
    /// The fixed centre cell of the map window (released code: cell (240, 240)).
    WindowCentre,
}

/// What "explore freely" means while the LLM sleeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FreeExploreRule {
    /// The frontier with the best S^CU (paper Eq. 1) that is not the stale F_LLM; a random
    /// window cell when there is none.
    BestCostUtility,
    /// A random window cell (released code: `sigmoid(6·randn)` global goal, here uniform).
    Random,
}

/// What to do when the map has no frontier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoFrontierRule {
    /// A random window cell (released L3MVN `main_llm_zeroshot.py`).
    RandomGoal,
    /// No goal: the planner turns in place.
    Turn,
}

/// The `[policy]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// Navigation method; sets the three helper switches and the frontier rule (paper §V).
    pub method: Method,
    /// Steps between long-term goal updates (paper §IV-A: 10; released L3MVN `main_llm_zeroshot.py`).
    pub num_local_steps: u32,
    /// Seed of the policy's random choices (random goals); mixed with the episode id.
    pub seed: u64,

    /// Frontier scorer for P(F_i) (paper §III-B-3).
    pub scorer: ScorerKind,
    /// Prior table file, relative to the working directory; empty (the default): the shipped
    /// `config/prior_table.toml`, compiled in (`trihelper prior build` writes it).
    pub prior_table_path: String,
    /// Model folder of all-MiniLM-L6-v2 (`scripts/fetch_models.sh` fills it); empty (the
    /// default): [`crate::scorer::MINILM_MODEL`] in the data folders (`th_types::data_files`).
    pub minilm_model_dir: String,
    /// Softmax temperature over the six goal labels' cosine similarities (our choice; see
    /// `scorer` module docs).
    pub minilm_temperature: f32,
    /// OpenAI-compatible chat-completions URL of the LLM scorer (http:// or https://).
    pub llm_url: String,
    /// Model name sent to the LLM endpoint.
    pub llm_model: String,
    /// Request timeout of the LLM scorer, ms; on timeout the table scorer is used.
    pub llm_timeout_ms: u64,
    /// Environment variable with the LLM endpoint's API key (sent as `Authorization: Bearer`);
    /// empty: no key. The key itself never goes into a config file.
    pub llm_api_key_env: String,
    /// Sampling temperature of the LLM query (0: deterministic answers, cacheable).
    pub llm_temperature: f64,
    /// Most tokens the LLM may answer with.
    pub llm_max_tokens: u32,
    /// Retries of a failed LLM query (timeout, 429, 5xx, unusable answer) within its budget.
    pub llm_retries: u32,
    /// First retry backoff, ms; doubles per retry, a longer `Retry-After` wins.
    pub llm_retry_backoff_ms: u64,
    /// Budget of one LLM query with all its retries, ms; then the table scorer answers. In
    /// realtime mode keep it within the policy's decision deadline.
    pub llm_budget_ms: u64,
    /// PEM file of extra root certificates for the LLM endpoint (a self-signed server).
    pub llm_ca_file: String,
    /// Answer cache of both endpoints: off, read or readwrite (`--llm-cache`).
    pub llm_cache: crate::answer_cache::CacheMode,
    /// Answer cache folder; empty: none (`trihelper eval` uses `OUT/llm_cache`).
    pub llm_cache_dir: String,
    /// JSON-lines log of every endpoint query; empty: none (`trihelper eval` uses
    /// `OUT/endpoint_calls.jsonl`).
    pub llm_call_log: String,
    /// Argmax only if max P(F_i) exceeds this (released L3MVN `main_llm_zeroshot.py`: 0.3).
    pub llm_select_threshold: f32,
    /// Else the best-S^CU frontier scoring above this (released L3MVN `main_llm_zeroshot.py`: 0.1).
    pub llm_floor_threshold: f32,
    /// Score of a frontier with no objects: base + span * S^CU / max S^CU (the released L3MVN/TriHelper code
    /// §6.2: 0.1).
    pub no_object_score_base: f32,
    /// See `no_object_score_base` (released L3MVN `main_llm_zeroshot.py`: 0.1).
    pub no_object_score_span: f32,
    /// Rule when no frontier exists (released L3MVN `main_llm_zeroshot.py`: random goal).
    pub no_frontier: NoFrontierRule,
    /// Random-walk baseline flavour.
    pub random_mode: RandomMode,

    /// Collision Helper switch (set by `method`).
    pub collision_helper: bool,
    /// Collision Helper variant (paper: centroid; released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`: untrap).
    pub collision_mode: CollisionMode,
    /// move_forward moving less than this is a collision state (paper §IV-C-1: 0.25 m).
    pub collision_move_threshold_m: f32,
    /// Odometry tolerance subtracted from the threshold so an unobstructed 0.25 m step counts as a
    /// full step (our choice: 0.01 m).
    pub collision_move_tolerance_m: f32,
    /// Consecutive collision steps before the helper fires (paper: 1).
    pub collision_min_consecutive: u32,
    /// Treat the planner's no_path as a collision state (paper §IV-C-1: true).
    pub collision_on_no_path: bool,
    /// Steps the G_max goal is kept before normal selection resumes (our choice: 10 = one global step).
    pub collision_hold_steps: u32,
    /// The G_max goal counts as reached within this distance, m (our choice: 0.5).
    pub collision_reach_m: f32,
    /// Blocked-forward threshold of the untrap routine (released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`: 6).
    pub untrap_block_threshold: u32,
    /// A forward moving less than this is "blocked" for untrap (released L3MVN `agents/sem_exp.py`: 0.10 m).
    pub untrap_block_move_m: f32,

    /// Exploration Helper switch (set by `method`).
    pub exploration_helper: bool,
    /// d < this puts the LLM to sleep (paper §V-B: 0.5 m; released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`: 2.5 m).
    pub dormant_threshold_m: f32,
    /// Where d is measured from (paper: live pose; released TriHelper `agents/sem_exp.py`, `main_llm_zeroshot.py`: window centre).
    pub dormant_reference: DormantReference,
    /// Sleep length in steps (paper §V-B: 20).
    pub sleep_time: u32,
    /// F_LLM counts as unchanged when it moved at most this many cells (our choice: 0 = same cell).
    pub unchanged_tolerance_cells: u32,
    /// What the agent does while the LLM sleeps.
    pub free_explore: FreeExploreRule,

    /// Detection Helper switch (set by `method`).
    pub detection_helper: bool,
    /// Verifier of the Detection Helper (paper: Qwen-VL-Chat-Int4).
    pub verifier: VerifierKind,
    /// How an "unknown" verdict is treated.
    pub unknown_verdict: UnknownVerdict,
    /// Steps after which a recorded false target becomes the goal (paper §V-B: 400).
    pub detection_threshold: u32,
    /// Minimum target pixels of a detection to trigger verification (our choice: 1 = any).
    pub min_detection_pixels: u32,
    /// Simulated VLM: P(yes | the target is in the view) (measured: the second look's rate on
    /// `trihelper bench verifier`'s frames).
    pub sim_vlm_true_positive_rate: f64,
    /// Simulated VLM: P(yes | no target in the view, the candidate is not a look-alike) (measured, as above).
    pub sim_vlm_false_positive_rate: f64,
    /// Simulated VLM: P(yes | no target in the view, the candidate is a look-alike of the target
    /// in the detector's confusion table) (measured, as above).
    pub sim_vlm_look_alike_false_positive_rate: f64,
    /// Simulated VLM: P(unsure) of any answer (measured, as above).
    pub sim_vlm_unsure_rate: f64,
    /// Simulated VLM: P(a repeated question about the same object repeats the last answer)
    /// (measured, as above: answers about one instance agree more often than independent ones).
    pub sim_vlm_answer_correlation: f64,
    /// Simulated VLM: target pixels in the view (scaled from 640x480) that make "is there a T in
    /// this view" true (our choice: the bench's positive-frame rule, 1500).
    pub sim_vlm_view_min_pixels: u32,
    /// Simulated VLM: what it answers, the paper's "is there a T in this view" (`view`) or "is
    /// the object under this box a T" (`box`, the model of earlier rounds).
    pub sim_vlm_question: VlmQuestion,
    /// Simulated VLM latency per query, ms (our assumption for Qwen-VL-Chat-Int4 on a GPU: 400).
    pub sim_vlm_latency_ms: u64,
    /// OpenAI-compatible chat-completions URL of the VLM verifier (http:// or https://).
    pub vlm_url: String,
    /// Model name sent to the VLM endpoint.
    pub vlm_model: String,
    /// Request timeout of the VLM verifier, ms; a timeout is an "unknown" verdict.
    pub vlm_timeout_ms: u64,
    /// Environment variable with the VLM endpoint's API key; empty: no key.
    pub vlm_api_key_env: String,
    /// Sampling temperature of the VLM query.
    pub vlm_temperature: f64,
    /// Most tokens the VLM may answer with.
    pub vlm_max_tokens: u32,
    /// Retries of a failed VLM query within its budget.
    pub vlm_retries: u32,
    /// First retry backoff of the VLM, ms.
    pub vlm_retry_backoff_ms: u64,
    /// Budget of one VLM query with all its retries, ms; then the verdict is "unknown".
    pub vlm_budget_ms: u64,
    /// PEM file of extra root certificates for the VLM endpoint.
    pub vlm_ca_file: String,
    /// What the VLM sees: the whole view (the paper) or a crop around the detection.
    pub vlm_image: VlmImage,
    /// Target-centric fusion of the Detection Helper's evidence over views.
    pub target_fusion: crate::fusion::FusionConfig,
    /// The active second look at undecided fused objects.
    pub active_look: crate::active_look::ActiveLookConfig,
}

/// The simulated VLM's question.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VlmQuestion {
    /// "Is there a T in this view" (paper §IV-B-3): true when the frame shows the target.
    View,
    /// "Is this box a T": true when the majority ground-truth class under the mask is the target.
    Box,
}

/// The image sent with a VLM query.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VlmImage {
    /// The whole RGB view, as the paper asks "is there a T in this picture".
    View,
    /// The detection's box, enlarged by half its size on each side, clipped to the frame.
    Crop,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig {
            method: Method::Trihelper,
            num_local_steps: 10,
            seed: 0,
            scorer: ScorerKind::Table,
            prior_table_path: String::new(),
            minilm_model_dir: String::new(),
            minilm_temperature: 0.05,
            llm_url: "http://127.0.0.1:8000/v1/chat/completions".into(),
            llm_model: "local-llm".into(),
            llm_timeout_ms: 2000,
            llm_api_key_env: String::new(),
            llm_temperature: 0.0,
            llm_max_tokens: 16,
            llm_retries: 2,
            llm_retry_backoff_ms: 200,
            llm_budget_ms: 6000,
            llm_ca_file: String::new(),
            llm_cache: crate::answer_cache::CacheMode::Readwrite,
            llm_cache_dir: String::new(),
            llm_call_log: String::new(),
            llm_select_threshold: 0.3,
            llm_floor_threshold: 0.1,
            no_object_score_base: 0.1,
            no_object_score_span: 0.1,
            no_frontier: NoFrontierRule::RandomGoal,
            random_mode: RandomMode::GoalPoints,
            collision_helper: true,
            collision_mode: CollisionMode::Centroid,
            collision_move_threshold_m: 0.25,
            collision_move_tolerance_m: 0.01,
            collision_min_consecutive: 1,
            collision_on_no_path: true,
            collision_hold_steps: 10,
            collision_reach_m: 0.5,
            untrap_block_threshold: 6,
            untrap_block_move_m: 0.10,
            exploration_helper: true,
            dormant_threshold_m: 0.5,
            dormant_reference: DormantReference::LivePose,
            sleep_time: 20,
            unchanged_tolerance_cells: 0,
            free_explore: FreeExploreRule::BestCostUtility,
            detection_helper: true,
            verifier: VerifierKind::Auto,
            unknown_verdict: UnknownVerdict::Retry,
            detection_threshold: 400,
            min_detection_pixels: 1,
            sim_vlm_true_positive_rate: 0.56,
            sim_vlm_false_positive_rate: 0.12,
            sim_vlm_look_alike_false_positive_rate: 0.19,
            sim_vlm_unsure_rate: 0.37,
            sim_vlm_answer_correlation: 0.34,
            sim_vlm_view_min_pixels: 1500,
            sim_vlm_question: VlmQuestion::View,
            sim_vlm_latency_ms: 400,
            vlm_url: "http://127.0.0.1:8001/v1/chat/completions".into(),
            vlm_model: "local-vlm".into(),
            vlm_timeout_ms: 5000,
            vlm_api_key_env: String::new(),
            vlm_temperature: 0.0,
            vlm_max_tokens: 8,
            vlm_retries: 2,
            vlm_retry_backoff_ms: 200,
            vlm_budget_ms: 12000,
            vlm_ca_file: String::new(),
            vlm_image: VlmImage::View,
            target_fusion: Default::default(),
            active_look: Default::default(),
        }
    }
}

#[derive(Deserialize)]
struct PolicyFile {
    policy: toml::Value,
}

impl PolicyConfig {
    /// The LLM scorer's endpoint settings.
    pub fn llm_endpoint(&self) -> crate::endpoint::EndpointSettings {
        crate::endpoint::EndpointSettings {
            name: "llm",
            url: self.llm_url.clone(),
            model: self.llm_model.clone(),
            api_key_env: self.llm_api_key_env.clone(),
            temperature: self.llm_temperature,
            max_tokens: self.llm_max_tokens,
            timeout_ms: self.llm_timeout_ms,
            retries: self.llm_retries,
            backoff_ms: self.llm_retry_backoff_ms,
            budget_ms: self.llm_budget_ms,
            ca_file: self.llm_ca_file.clone(),
            cache: self.llm_cache,
            cache_dir: self.llm_cache_dir.clone(),
            call_log: self.llm_call_log.clone(),
        }
    }

    /// The VLM verifier's endpoint settings (cache and call log shared with the LLM's).
    pub fn vlm_endpoint(&self) -> crate::endpoint::EndpointSettings {
        crate::endpoint::EndpointSettings {
            name: "vlm",
            url: self.vlm_url.clone(),
            model: self.vlm_model.clone(),
            api_key_env: self.vlm_api_key_env.clone(),
            temperature: self.vlm_temperature,
            max_tokens: self.vlm_max_tokens,
            timeout_ms: self.vlm_timeout_ms,
            retries: self.vlm_retries,
            backoff_ms: self.vlm_retry_backoff_ms,
            budget_ms: self.vlm_budget_ms,
            ca_file: self.vlm_ca_file.clone(),
            cache: self.llm_cache,
            cache_dir: self.llm_cache_dir.clone(),
            call_log: self.llm_call_log.clone(),
        }
    }

    /// A config for `method`: the defaults with the method's switches applied.
    pub fn for_method(method: Method) -> PolicyConfig {
        let mut c = PolicyConfig {
            method,
            ..PolicyConfig::default()
        };
        c.apply_method();
        c
    }

    /// Sets the three helper switches from `method` (the frontier rule follows `method` directly).
    pub fn apply_method(&mut self) {
        let (c, e, d, _) = self.method.switches();
        self.collision_helper = c;
        self.exploration_helper = e;
        self.detection_helper = d;
    }

    /// The frontier rule of the configured method.
    pub fn frontier_rule(&self) -> FrontierRule {
        self.method.switches().3
    }

    /// Parses `policy.toml` text (a `[policy]` table), optionally overlaid by a method file's
    /// `[policy]` table; then applies the method switches unless the overlay set them explicitly.
    pub fn from_toml(base: &str, overlay: Option<&str>) -> Result<PolicyConfig, PolicyError> {
        let mut merged: toml::Value = toml::from_str::<PolicyFile>(base)
            .map_err(|e| PolicyError::Config(format!("policy.toml: {e}")))?
            .policy;
        let mut explicit_switch = false;
        if let Some(o) = overlay {
            let over = toml::from_str::<PolicyFile>(o)
                .map_err(|e| PolicyError::Config(format!("method file: {e}")))?
                .policy;
            if let (Some(m), Some(ov)) = (merged.as_table_mut(), over.as_table()) {
                for (k, v) in ov {
                    explicit_switch |= k.ends_with("_helper");
                    m.insert(k.clone(), v.clone());
                }
            }
        }
        let mut cfg: PolicyConfig = merged
            .try_into()
            .map_err(|e| PolicyError::Config(format!("[policy]: {e}")))?;
        if !explicit_switch {
            cfg.apply_method();
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks ranges; the error names the key to fix.
    pub fn validate(&self) -> Result<(), PolicyError> {
        let bad = |k: &str, why: &str| Err(PolicyError::Config(format!("[policy] {k}: {why}")));
        if self.num_local_steps == 0 {
            return bad("num_local_steps", "must be >= 1");
        }
        let pos = [
            ("minilm_temperature", self.minilm_temperature),
            ("collision_move_threshold_m", self.collision_move_threshold_m),
            ("dormant_threshold_m", self.dormant_threshold_m),
            ("collision_reach_m", self.collision_reach_m),
            ("untrap_block_move_m", self.untrap_block_move_m),
        ];
        for (k, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return bad(k, "must be a finite number > 0");
            }
        }
        let unit = [
            ("llm_select_threshold", self.llm_select_threshold as f64),
            ("llm_floor_threshold", self.llm_floor_threshold as f64),
            ("no_object_score_base", self.no_object_score_base as f64),
            ("no_object_score_span", self.no_object_score_span as f64),
            ("sim_vlm_true_positive_rate", self.sim_vlm_true_positive_rate),
            ("sim_vlm_false_positive_rate", self.sim_vlm_false_positive_rate),
            (
                "sim_vlm_look_alike_false_positive_rate",
                self.sim_vlm_look_alike_false_positive_rate,
            ),
            ("sim_vlm_unsure_rate", self.sim_vlm_unsure_rate),
            ("sim_vlm_answer_correlation", self.sim_vlm_answer_correlation),
        ];
        for (k, v) in unit {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(k, "must lie in [0, 1]");
            }
        }
        if !(self.collision_move_tolerance_m.is_finite() && self.collision_move_tolerance_m >= 0.0) {
            return bad("collision_move_tolerance_m", "must be a finite number >= 0");
        }
        self.target_fusion.validate().map_err(PolicyError::Config)?;
        self.active_look.validate().map_err(PolicyError::Config)?;
        if self.collision_min_consecutive == 0 {
            return bad("collision_min_consecutive", "must be >= 1");
        }
        if self.untrap_block_threshold == 0 {
            return bad("untrap_block_threshold", "must be >= 1");
        }
        for (k, v) in [
            ("llm_temperature", self.llm_temperature),
            ("vlm_temperature", self.vlm_temperature),
        ] {
            if !(v.is_finite() && (0.0..=2.0).contains(&v)) {
                return bad(k, "must lie in [0, 2]");
            }
        }
        for (k, v) in [
            ("llm_timeout_ms", self.llm_timeout_ms),
            ("llm_budget_ms", self.llm_budget_ms),
            ("vlm_timeout_ms", self.vlm_timeout_ms),
            ("vlm_budget_ms", self.vlm_budget_ms),
            ("llm_max_tokens", self.llm_max_tokens as u64),
            ("vlm_max_tokens", self.vlm_max_tokens as u64),
        ] {
            if v == 0 {
                return bad(k, "must be >= 1");
            }
        }
        Ok(())
    }
}
