//! [`HttpVlm`]: the Detection Helper's verifier backed by an OpenAI-compatible vision chat endpoint.
//! The current RGB frame goes as a base64 PNG data URL with the paper's prompt; a timeout or an
//! answer that is neither yes nor no is [`Verdict::Unknown`].

use crate::error::VerifierError;
use crate::http::{base64, chat_content, post_json, HttpFailure};
use crate::verifier::{verify_prompt, Verdict, Verifier, VerifyRequest};
use std::time::Duration;
use th_types::Observation;

/// A VLM server (e.g. a Qwen-VL deployment) at `url`.
#[derive(Debug, Clone)]
pub struct HttpVlm {
    url: String,
    model: String,
    timeout_ms: u64,
}

impl HttpVlm {
    pub fn new(url: &str, model: &str, timeout_ms: u64) -> Self {
        HttpVlm {
            url: url.to_string(),
            model: model.to_string(),
            timeout_ms: timeout_ms.max(1),
        }
    }
}

/// The observation's RGB image as PNG bytes.
pub fn encode_png(obs: &Observation) -> Result<Vec<u8>, VerifierError> {
    use image::ImageEncoder;
    let (w, h) = (obs.width() as u32, obs.height() as u32);
    if w == 0 || h == 0 || obs.pixels() > th_types::MAX_PIXELS {
        return Err(VerifierError::Encode(format!("bad image size {w}x{h}")));
    }
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(obs.rgb_slice(), w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| VerifierError::Encode(e.to_string()))?;
    Ok(out)
}

/// Reads a yes/no answer: the first word "yes" or "no" (case-insensitive, punctuation ignored).
pub fn parse_yes_no(text: &str) -> Verdict {
    for w in text.split(|c: char| !c.is_ascii_alphabetic()) {
        match w.to_ascii_lowercase().as_str() {
            "yes" | "true" => return Verdict::Yes,
            "no" | "not" | "false" => return Verdict::No,
            _ => {}
        }
    }
    Verdict::Unknown
}

impl Verifier for HttpVlm {
    fn verify(&mut self, req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        let obs = req.frame.obs.ok_or(VerifierError::MissingImage)?;
        let png = encode_png(obs)?;
        let body = serde_json::json!({
            "model": self.model,
            "temperature": 0,
            "max_tokens": 8,
            "messages": [{"role": "user", "content": [
                {"type": "text", "text": verify_prompt(req.target)},
                {"type": "image_url", "image_url": {"url": format!("data:image/png;base64,{}", base64(&png))}}
            ]}]
        });
        match post_json(&self.url, &body, Duration::from_millis(self.timeout_ms)) {
            Ok(text) => Ok(chat_content(&text)
                .map(|a| parse_yes_no(&a))
                .unwrap_or(Verdict::Unknown)),
            Err(HttpFailure::Timeout) => Ok(Verdict::Unknown),
            Err(HttpFailure::Other(why)) => Err(VerifierError::Http {
                url: self.url.clone(),
                why,
            }),
        }
    }

    fn name(&self) -> &'static str {
        "http-vlm"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::http::test_server::{chat_body, serve_once};
    use crate::verifier::tests::frame;
    use crate::verifier::SensorFrame;
    use th_types::{Category, ObjectClass};

    #[test]
    fn yes_no_parsing() {
        assert_eq!(parse_yes_no("Yes."), Verdict::Yes);
        assert_eq!(parse_yes_no("no"), Verdict::No);
        assert_eq!(parse_yes_no("  NO, there is none"), Verdict::No);
        assert_eq!(parse_yes_no("I cannot tell"), Verdict::Unknown);
    }

    #[test]
    fn sends_image_and_prompt() {
        let mut obs = Observation::new_boxed();
        obs.set_size(20, 10).unwrap();
        let (seg, _gt, d) = frame(Category::Toilet, ObjectClass::Toilet);
        let (url, h) = serve_once(200, chat_body("Yes"), 0);
        let mut v = HttpVlm::new(&url, "qwen", 2000);
        let req = VerifyRequest {
            target: Category::Toilet,
            detection: &d,
            seg: &seg,
            frame: SensorFrame {
                obs: Some(&obs),
                gt: None,
            },
        };
        assert_eq!(v.verify(&req).unwrap(), Verdict::Yes);
        let text = h.join().unwrap();
        assert!(text.contains("judge whether toilet exists in this picture"));
        assert!(
            text.contains("data:image/png;base64,iVBOR"),
            "PNG data URL missing"
        );
        // A slow server is "unknown", not an error.
        let (url, h) = serve_once(200, chat_body("Yes"), 800);
        let mut slow = HttpVlm::new(&url, "qwen", 150);
        assert_eq!(slow.verify(&req).unwrap(), Verdict::Unknown);
        h.join().unwrap();
        let no_img = VerifyRequest {
            frame: SensorFrame::default(),
            ..req
        };
        assert!(matches!(v.verify(&no_img), Err(VerifierError::MissingImage)));
    }
}
