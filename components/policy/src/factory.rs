//! Builds the configured scorer and verifier.

use crate::config::{PolicyConfig, ScorerKind, VerifierKind};
use crate::error::PolicyError;
use crate::http_vlm::HttpVlm;
use crate::scorer::{FrontierScorer, HttpLlmScorer, PriorTableScorer};
use crate::verifier::{NoVerifier, SimVlmRates, SimulatedVlm, Verifier};

/// A frontier scorer the policy can own and move between threads.
pub type BoxedScorer = Box<dyn FrontierScorer + Send>;
/// A verifier the policy can own and move between threads.
pub type BoxedVerifier = Box<dyn Verifier + Send>;

/// The configured primary scorer and the table fallback (`prior_table_path`, empty = built in).
pub fn build_scorer(cfg: &PolicyConfig) -> Result<(BoxedScorer, Option<PriorTableScorer>), PolicyError> {
    let table = PriorTableScorer::load(&cfg.prior_table_path)?;
    Ok(match cfg.scorer {
        ScorerKind::Table => (Box::new(table), None),
        ScorerKind::Http => (
            Box::new(HttpLlmScorer::new(cfg.llm_endpoint()).map_err(|e| PolicyError::Config(e.to_string()))?),
            Some(table),
        ),
        ScorerKind::Minilm => (build_minilm(cfg)?, Some(table)),
    })
}

#[cfg(feature = "minilm")]
fn build_minilm(cfg: &PolicyConfig) -> Result<BoxedScorer, PolicyError> {
    let dir = crate::scorer::locate_minilm(&cfg.minilm_model_dir)?;
    let s = crate::scorer::MiniLmScorer::load(&dir, cfg.minilm_temperature)?;
    Ok(Box::new(s))
}

#[cfg(not(feature = "minilm"))]
fn build_minilm(_cfg: &PolicyConfig) -> Result<BoxedScorer, PolicyError> {
    Err(crate::error::ScorerError::FeatureDisabled.into())
}

/// The configured verifier; `seed` seeds the simulated VLM's answer noise.
pub fn build_verifier(cfg: &PolicyConfig, seed: u64) -> Result<BoxedVerifier, PolicyError> {
    Ok(match cfg.verifier {
        VerifierKind::SimulatedVlm | VerifierKind::Auto => Box::new(SimulatedVlm::with_rates(
            SimVlmRates::from_config(cfg),
            cfg.sim_vlm_latency_ms,
            seed,
        )),
        VerifierKind::SecondLook => {
            return Err(PolicyError::Config(
                "[policy] verifier = \"second_look\" needs the detector, which the runtime builds: \
                 pass it to GlobalPolicy::with_parts (the trihelper binary does)"
                    .into(),
            ))
        }
        VerifierKind::HttpVlm => Box::new(
            HttpVlm::new(cfg.vlm_endpoint(), cfg.vlm_image)
                .map_err(|e| PolicyError::Config(e.to_string()))?,
        ),
        VerifierKind::None => Box::new(NoVerifier),
    })
}
