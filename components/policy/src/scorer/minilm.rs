//! [`MiniLmScorer`]: the live all-MiniLM-L6-v2 sentence encoder (candle + tokenizers), feature
//! `minilm`. See the module docs of `scorer` for the sentence construction.

use super::{context_sentence, goal_index, label_sentence, softmax, FrontierScorer};
use crate::error::ScorerError;
use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::bert::{BertModel, Config};
use std::collections::HashMap;
use std::path::Path;
use th_types::{Category, NUM_GOAL_CATEGORIES};
use tokenizers::Tokenizer;

/// all-MiniLM-L6-v2 loaded from a model folder holding `model.safetensors`, `config.json` and
/// `tokenizer.json` (as `scripts/fetch_models.sh` leaves them).
pub struct MiniLmScorer {
    model: BertModel,
    tokenizer: Tokenizer,
    device: Device,
    temperature: f32,
    labels: Vec<Vec<f32>>,
    cache: HashMap<String, Vec<f32>>,
    dir: String,
}

impl MiniLmScorer {
    /// Loads the model from `dir`; `temperature` is the softmax temperature over the six labels.
    pub fn load(dir: &Path, temperature: f32) -> Result<Self, ScorerError> {
        let d = dir.display().to_string();
        let err = |why: String| ScorerError::Model { dir: d.clone(), why };
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(err(format!("temperature {temperature} must be > 0")));
        }
        let cfg_text =
            std::fs::read_to_string(dir.join("config.json")).map_err(|e| err(format!("config.json: {e}")))?;
        let config: Config = serde_json::from_str(&cfg_text).map_err(|e| err(format!("config.json: {e}")))?;
        let mut tokenizer = Tokenizer::from_file(dir.join("tokenizer.json"))
            .map_err(|e| err(format!("tokenizer.json: {e}")))?;
        // The packaged tokenizer pads to a fixed 128 and truncates at 128: turn both off so the
        // mean pool sees only the sentence's own tokens (the model package's own tokenizer files).
        tokenizer.with_padding(None);
        tokenizer
            .with_truncation(None)
            .map_err(|e| err(format!("tokenizer truncation: {e}")))?;
        let device = Device::Cpu;
        let weights = dir.join("model.safetensors");
        if !weights.is_file() {
            return Err(err("model.safetensors is missing".into()));
        }
        // SAFETY: the weights file is memory-mapped read-only; it must not change while loaded.
        let vb = unsafe { VarBuilder::from_mmaped_safetensors(&[weights], DType::F32, &device) }
            .map_err(|e| err(format!("model.safetensors: {e}")))?;
        let model = BertModel::load(vb, &config).map_err(|e| err(format!("BERT weights: {e}")))?;
        let mut s = MiniLmScorer {
            model,
            tokenizer,
            device,
            temperature,
            labels: Vec::new(),
            cache: HashMap::new(),
            dir: d,
        };
        let mut labels = Vec::with_capacity(NUM_GOAL_CATEGORIES);
        for g in Category::GOALS {
            labels.push(s.embed(&label_sentence(g))?);
        }
        s.labels = labels;
        Ok(s)
    }

    /// Mean-pooled (attention mask), L2-normalised 384-d embedding of one sentence.
    pub fn embed(&mut self, sentence: &str) -> Result<Vec<f32>, ScorerError> {
        if let Some(v) = self.cache.get(sentence) {
            return Ok(v.clone());
        }
        let v = self.embed_uncached(sentence).map_err(|why| ScorerError::Model {
            dir: self.dir.clone(),
            why,
        })?;
        self.cache.insert(sentence.to_string(), v.clone());
        Ok(v)
    }

    fn embed_uncached(&self, sentence: &str) -> Result<Vec<f32>, String> {
        let enc = self
            .tokenizer
            .encode(sentence, true)
            .map_err(|e| format!("tokenize: {e}"))?;
        let n = enc.get_ids().len();
        let t = |v: &[u32]| {
            Tensor::from_vec(
                v.iter().map(|&x| x as i64).collect::<Vec<i64>>(),
                (1, n),
                &self.device,
            )
        };
        let ids = t(enc.get_ids()).map_err(|e| e.to_string())?;
        let types = t(enc.get_type_ids()).map_err(|e| e.to_string())?;
        let mask = t(enc.get_attention_mask()).map_err(|e| e.to_string())?;
        let hidden = self
            .model
            .forward(&ids, &types, Some(&mask))
            .map_err(|e| e.to_string())?;
        let pooled = mean_pool(&hidden, &mask).map_err(|e| e.to_string())?;
        let mut v: Vec<f32> = pooled
            .flatten_all()
            .and_then(|x| x.to_vec1())
            .map_err(|e| e.to_string())?;
        let norm = v.iter().map(|x| x * x).sum::<f32>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(format!("embedding norm {norm} for {sentence:?}"));
        }
        v.iter_mut().for_each(|x| *x /= norm);
        Ok(v)
    }

    /// P(g | objects) over the six goals (softmax of cosine / temperature).
    pub fn distribution(&mut self, objects: &[Category]) -> Result<Vec<f32>, ScorerError> {
        let ctx = self.embed(&context_sentence(objects))?;
        let cos: Vec<f32> = self
            .labels
            .iter()
            .map(|l| l.iter().zip(&ctx).map(|(a, b)| a * b).sum())
            .collect();
        Ok(softmax(&cos, self.temperature))
    }
}

/// Mean over the tokens whose attention mask is 1: sum(h * m) / sum(m).
fn mean_pool(hidden: &Tensor, mask: &Tensor) -> candle_core::Result<Tensor> {
    let m = mask.to_dtype(DType::F32)?.unsqueeze(2)?;
    let summed = hidden.broadcast_mul(&m)?.sum(1)?;
    let count = m.sum(1)?.clamp(1e-9, f64::MAX)?;
    summed.broadcast_div(&count)
}

impl FrontierScorer for MiniLmScorer {
    fn score(&mut self, objects: &[Category], target: Category) -> Result<f32, ScorerError> {
        let g = goal_index(target).ok_or(ScorerError::BadAnswer {
            answer: format!("{} is not a goal category", target.name()),
        })?;
        let p = self.distribution(objects)?[g];
        if !p.is_finite() {
            return Err(ScorerError::NotFinite { value: p });
        }
        Ok(p)
    }

    fn name(&self) -> &'static str {
        "minilm"
    }
}
