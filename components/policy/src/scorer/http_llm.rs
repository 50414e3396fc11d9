//! [`HttpLlmScorer`]: asks an OpenAI-compatible chat endpoint the paper's question (§III-C) and
//! parses a probability. Errors are typed; the policy then falls back to the table scorer.

use super::{words, FrontierScorer};
use crate::error::ScorerError;
use crate::http::{chat_content, post_json, HttpFailure};
use std::time::Duration;
use th_types::Category;

/// Frontier scorer backed by a chat LLM server (llama.cpp, vLLM, ... at `url`).
#[derive(Debug, Clone)]
pub struct HttpLlmScorer {
    url: String,
    model: String,
    timeout_ms: u64,
}

impl HttpLlmScorer {
    pub fn new(url: &str, model: &str, timeout_ms: u64) -> Self {
        HttpLlmScorer {
            url: url.to_string(),
            model: model.to_string(),
            timeout_ms: timeout_ms.max(1),
        }
    }

    /// The paper's prompt: "What is the probability that O_1, ..., O_j, T exist in a frontier area
    /// at the same time?" plus an instruction on the answer format.
    pub fn prompt(objects: &[Category], target: Category) -> String {
        let mut names: Vec<String> = objects.iter().map(|&c| words(c)).collect();
        names.push(words(target));
        format!(
            "What is the probability that {} exist in a frontier area at the same time? \
             Answer with one number between 0 and 1 only.",
            names.join(", ")
        )
    }
}

/// The first number in `text` read as a probability: a value in [0, 1], or a percentage
/// ("70%" -> 0.7). `None` when there is no such number.
pub fn parse_probability(text: &str) -> Option<f32> {
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            let v: f32 = text[start..i].trim_end_matches('.').parse().ok()?;
            let pct = text[i..].trim_start().starts_with('%');
            let p = if pct { v / 100.0 } else { v };
            return (p.is_finite() && (0.0..=1.0).contains(&p)).then_some(p);
        }
        i += 1;
    }
    None
}

impl FrontierScorer for HttpLlmScorer {
    fn score(&mut self, objects: &[Category], target: Category) -> Result<f32, ScorerError> {
        let body = serde_json::json!({
            "model": self.model,
            "temperature": 0,
            "max_tokens": 16,
            "messages": [
                {"role": "system", "content": "You estimate co-occurrence probabilities of household objects."},
                {"role": "user", "content": Self::prompt(objects, target)}
            ]
        });
        let text =
            post_json(&self.url, &body, Duration::from_millis(self.timeout_ms)).map_err(|e| match e {
                HttpFailure::Timeout => ScorerError::Timeout { ms: self.timeout_ms },
                HttpFailure::Other(why) => ScorerError::Http {
                    url: self.url.clone(),
                    why,
                },
            })?;
        let answer = chat_content(&text).ok_or_else(|| ScorerError::BadAnswer {
            answer: text.chars().take(200).collect(),
        })?;
        parse_probability(&answer).ok_or(ScorerError::BadAnswer { answer })
    }

    fn name(&self) -> &'static str {
        "http"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::http::test_server::{chat_body, serve_once};

    #[test]
    fn parses_numbers() {
        assert_eq!(parse_probability("0.72"), Some(0.72));
        assert_eq!(parse_probability("The probability is 0.3."), Some(0.3));
        assert_eq!(parse_probability("about 70%"), Some(0.7));
        assert_eq!(parse_probability(".5"), Some(0.5));
        assert_eq!(parse_probability("1"), Some(1.0));
        assert_eq!(parse_probability("7"), None);
        assert_eq!(parse_probability("no idea"), None);
    }

    #[test]
    fn asks_the_paper_prompt_and_parses_the_answer() {
        let (url, h) = serve_once(200, chat_body("0.85"), 0);
        let mut s = HttpLlmScorer::new(&url, "m", 2000);
        let p = s
            .score(&[Category::Sink, Category::Bathtub], Category::Toilet)
            .unwrap();
        assert!((p - 0.85).abs() < 1e-6);
        let req = h.join().unwrap();
        assert!(
            req.contains("What is the probability that sink, bathtub, toilet exist"),
            "{req}"
        );
    }

    #[test]
    fn timeout_and_errors_are_typed() {
        let (url, h) = serve_once(200, chat_body("0.5"), 800);
        let mut s = HttpLlmScorer::new(&url, "m", 150);
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::Timeout { .. })
        ));
        h.join().unwrap();
        let (url, h) = serve_once(500, "{}".into(), 0);
        let mut s = HttpLlmScorer::new(&url, "m", 2000);
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::Http { .. })
        ));
        h.join().unwrap();
        let (url, h) = serve_once(200, chat_body("maybe"), 0);
        let mut s = HttpLlmScorer::new(&url, "m", 2000);
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::BadAnswer { .. })
        ));
        h.join().unwrap();
    }
}
