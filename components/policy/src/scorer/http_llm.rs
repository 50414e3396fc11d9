//! [`HttpLlmScorer`]: asks an OpenAI-compatible chat endpoint the paper's question (§III-B-3) and
//! parses a probability. Errors are typed; the policy then falls back to the table scorer.

use super::{words, FrontierScorer};
use crate::endpoint::{Endpoint, EndpointCounters, EndpointFailure, EndpointSettings, EndpointSetupError};
use crate::error::ScorerError;
use th_types::Category;

/// Frontier scorer backed by a chat LLM server (llama.cpp, vLLM, a hosted endpoint, ...).
#[derive(Debug)]
pub struct HttpLlmScorer {
    endpoint: Endpoint,
}

impl HttpLlmScorer {
    pub fn new(settings: EndpointSettings) -> Result<Self, EndpointSetupError> {
        Ok(HttpLlmScorer {
            endpoint: Endpoint::new(settings)?,
        })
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
        let body = self.endpoint.body(serde_json::json!([
            {"role": "system", "content": "You estimate co-occurrence probabilities of household objects."},
            {"role": "user", "content": Self::prompt(objects, target)}
        ]));
        self.endpoint.ask(&body, parse_probability).map_err(|f| match f {
            EndpointFailure::Timeout { budget_ms, .. } => ScorerError::Timeout { ms: budget_ms },
            EndpointFailure::BadAnswer { answer, .. } => ScorerError::BadAnswer { answer },
            other => ScorerError::Http {
                url: self.endpoint.url().to_string(),
                why: other.to_string(),
            },
        })
    }

    fn name(&self) -> &'static str {
        "http"
    }

    fn reset_episode(&mut self) {
        self.endpoint.reset_counters();
    }

    fn endpoint_counters(&self) -> Option<EndpointCounters> {
        Some(self.endpoint.counters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::http::test_server::{chat_body, serve_once, settings};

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
        let mut s = HttpLlmScorer::new(settings("llm", &url, 2000)).unwrap();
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
        let mut s = HttpLlmScorer::new(settings("llm", &url, 150)).unwrap();
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::Timeout { .. })
        ));
        h.join().unwrap();
        let (url, h) = serve_once(500, "{}".into(), 0);
        let mut s = HttpLlmScorer::new(settings("llm", &url, 2000)).unwrap();
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::Http { .. })
        ));
        h.join().unwrap();
        let (url, h) = serve_once(200, chat_body("maybe"), 0);
        let mut s = HttpLlmScorer::new(settings("llm", &url, 2000)).unwrap();
        assert!(matches!(
            s.score(&[], Category::Bed),
            Err(ScorerError::BadAnswer { .. })
        ));
        h.join().unwrap();
    }
}
