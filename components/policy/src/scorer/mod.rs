//! Frontier scoring by a language model (paper §III-B-3): P(F_i) for the objects O_1..O_j seen near
//! frontier F_i and the target T; F_LLM = argmax_i P(F_i) (paper Eq. 2).
//!
//! The paper queries an LLM ("What is the probability that O_1, ..., O_j, T exist in a frontier
//! area at the same time?"); the released code scores L3MVN's sentence "A room containing
//! O_1, ..., and L." with GPT-2 for each goal label L and takes a softmax (released L3MVN `main_llm_zeroshot.py`).
//! No masked or causal LM ships offline, so the default scorers use the sentence encoder
//! all-MiniLM-L6-v2 instead (an embedding-similarity substitute):
//!
//! * context sentence `s(O)` = [`context_sentence`]: "A room containing sofa, table, and tv
//!   monitor." (no objects: "A room."; names with underscores read as words);
//! * label sentence `s(L)` = [`label_sentence`]: "A room containing a bed.";
//! * `P(L | O) = softmax_L(cos(e(s(O)), e(s(L))) / temperature)` over the six goal labels, with
//!   `e` the mean-pooled, L2-normalised MiniLM embedding; the frontier score is `P(T | O)`.
//!
//! [`PriorTableScorer`] (the default) reads a table distilled from that model by
//! `trihelper prior build`; [`HttpLlmScorer`] asks a chat endpoint the paper's question.

mod http_llm;
#[cfg(feature = "minilm")]
mod minilm;
mod prior_table;

pub use http_llm::{parse_probability, HttpLlmScorer};
#[cfg(feature = "minilm")]
pub use minilm::MiniLmScorer;
pub use prior_table::{CombineRule, PriorTable, PriorTableScorer};

use crate::error::ScorerError;
use th_types::data_files::{self, DataItem};
use th_types::{Category, NUM_GOAL_CATEGORIES};

/// The all-MiniLM-L6-v2 folder in a data folder (`scripts/fetch_models.sh` fills the
/// repository's).
pub const MINILM_MODEL: DataItem = DataItem {
    what: "MiniLM model folder",
    rel: "models/all-minilm-l6-v2",
    key: "[policy] minilm_model_dir",
    get: "run `bash scripts/fetch_models.sh` once",
    system: None,
};

/// The MiniLM model folder: `explicit` when non-empty, else the first data folder holding the
/// model's weights. The error lists every place looked in.
pub fn locate_minilm(explicit: &str) -> Result<std::path::PathBuf, ScorerError> {
    Ok(data_files::locate(&MINILM_MODEL, explicit, "model.safetensors")?)
}

/// Computes P(F_i): how likely the objects seen near a frontier and the target co-occur.
pub trait FrontierScorer {
    /// Probability in [0, 1] that `target` is found near a frontier where `objects` were seen.
    fn score(&mut self, objects: &[Category], target: Category) -> Result<f32, ScorerError>;

    /// Short name for logs and reports.
    fn name(&self) -> &'static str;

    /// Called at each episode start (per-episode counters reset here).
    fn reset_episode(&mut self) {}

    /// This episode's endpoint counters, for scorers that call a remote endpoint.
    fn endpoint_counters(&self) -> Option<crate::endpoint::EndpointCounters> {
        None
    }
}

/// A category's name as words ("chest_of_drawers" -> "chest of drawers").
pub fn words(c: Category) -> String {
    c.name().replace('_', " ")
}

/// The context sentence built from the objects near a frontier (module docs).
pub fn context_sentence(objects: &[Category]) -> String {
    let names: Vec<String> = objects.iter().map(|&c| words(c)).collect();
    match names.len() {
        0 => "A room.".to_string(),
        1 => format!("A room containing {}.", names[0]),
        2 => format!("A room containing {} and {}.", names[0], names[1]),
        n => format!(
            "A room containing {}, and {}.",
            names[..n - 1].join(", "),
            names[n - 1]
        ),
    }
}

/// The sentence describing one goal label (module docs).
pub fn label_sentence(goal: Category) -> String {
    format!("A room containing a {}.", words(goal))
}

/// Objects of a frontier's `objects_mask` (bit c = category c), in category-id order.
pub fn objects_from_mask(mask: u32) -> Vec<Category> {
    Category::ALL
        .iter()
        .copied()
        .filter(|c| mask & (1 << c.id()) != 0)
        .collect()
}

/// Softmax of `x / temperature`, numerically stable; uniform when inputs are not finite.
pub fn softmax(x: &[f32], temperature: f32) -> Vec<f32> {
    let t = if temperature.is_finite() && temperature > 0.0 {
        temperature
    } else {
        1.0
    };
    if x.is_empty() || x.iter().any(|v| !v.is_finite()) {
        return vec![1.0 / x.len().max(1) as f32; x.len()];
    }
    let m = x.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let e: Vec<f32> = x.iter().map(|v| ((v - m) / t).exp()).collect();
    let s: f32 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

/// Index of a goal category among the six goals; `None` for a context-only category.
pub fn goal_index(target: Category) -> Option<usize> {
    let i = target.id() as usize;
    (i < NUM_GOAL_CATEGORIES).then_some(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sentences() {
        assert_eq!(context_sentence(&[]), "A room.");
        assert_eq!(context_sentence(&[Category::Sofa]), "A room containing sofa.");
        assert_eq!(
            context_sentence(&[Category::Sofa, Category::Table, Category::TvMonitor]),
            "A room containing sofa, table, and tv monitor."
        );
        assert_eq!(label_sentence(Category::Bed), "A room containing a bed.");
        assert_eq!(
            objects_from_mask(0b1000_0000_0010),
            vec![Category::Bed, Category::Shelf]
        );
    }

    #[test]
    fn softmax_is_a_distribution() {
        let p = softmax(&[0.1, 0.5, 0.2], 0.1);
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(p[1] > p[2] && p[2] > p[0]);
        let q = softmax(&[f32::NAN, 1.0], 0.1);
        assert_eq!(q, vec![0.5, 0.5]);
    }
}
