//! Typed errors of the policy crate; each message says what to do next.

/// Errors of a [`crate::FrontierScorer`].
#[derive(Debug, thiserror::Error)]
pub enum ScorerError {
    #[error(
        "prior table {path}: {why}; rebuild it with `trihelper prior build` (needs the model: \
         scripts/fetch_models.sh)"
    )]
    Table { path: String, why: String },
    #[error(
        "cannot read prior table {path}: {why}; check [policy] prior_table_path, or leave it empty for \
         the built-in table"
    )]
    TableRead { path: String, why: String },
    #[error("cannot write prior table {path}: {why}; check that its folder exists and is writable (--out)")]
    TableWrite { path: String, why: String },
    #[error(transparent)]
    ModelMissing(#[from] th_types::data_files::NotFound),
    #[error("language model at {dir}: {why}; run scripts/fetch_models.sh or set [policy] minilm_model_dir")]
    Model { dir: String, why: String },
    #[error("the live MiniLM scorer needs the cargo feature `minilm`; rebuild with --features th-policy/minilm or use scorer = \"table\"")]
    FeatureDisabled,
    #[error("LLM endpoint timed out after {ms} ms; raise [policy] llm_timeout_ms or check the server")]
    Timeout { ms: u64 },
    #[error("LLM endpoint {url}: {why}; check [policy] llm_url and that the server is running")]
    Http { url: String, why: String },
    #[error("LLM answer has no probability in [0, 1]: {answer:?}; the table scorer is used instead")]
    BadAnswer { answer: String },
    #[error("scorer output is not a finite probability ({value}); check the model files")]
    NotFinite { value: f32 },
}

/// Errors of a [`crate::Verifier`].
#[derive(Debug, thiserror::Error)]
pub enum VerifierError {
    #[error(
        "the simulated VLM needs the ground-truth frame (GtFrame) of this step; pass it in SensorFrame::gt"
    )]
    MissingGroundTruth,
    #[error("the HTTP VLM needs the RGB observation of this step; pass it in SensorFrame::obs")]
    MissingImage,
    #[error(
        "frame sizes disagree: segmentation {seg_w}x{seg_h}, other {w}x{h}; pass frames of the same step"
    )]
    SizeMismatch { seg_w: u32, seg_h: u32, w: u32, h: u32 },
    #[error("VLM endpoint {url}: {why}; check [policy] vlm_url and that the server is running")]
    Http { url: String, why: String },
    #[error("could not encode the frame as PNG: {0}")]
    Encode(String),
    #[error("the second-look detector failed: {0}; check [perception.second_look] and the model files")]
    Detector(String),
}

/// Errors of the global policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("bad policy config: {0}; fix config/policy.toml or the method file")]
    Config(String),
    #[error("bad map view: {0}; the mapping stage must publish a valid MapView")]
    BadMap(String),
    #[error(transparent)]
    Scorer(#[from] ScorerError),
    #[error("could not read {path}: {why}")]
    Io { path: String, why: String },
}
