//! [`HttpVlm`]: the Detection Helper's verifier backed by an OpenAI-compatible vision chat endpoint.
//! The current RGB frame goes as a base64 PNG data URL with the paper's prompt; a timeout or an
//! answer that is neither yes nor no is [`Verdict::Unknown`].

use crate::config::VlmImage;
use crate::endpoint::{Endpoint, EndpointCounters, EndpointFailure, EndpointSettings, EndpointSetupError};
use crate::error::VerifierError;
use crate::verifier::{verify_prompt, Verdict, Verifier, VerifyRequest};
use base64::engine::general_purpose::STANDARD as BASE64;
use base64::Engine as _;
use th_types::Observation;

/// A VLM server (e.g. a Qwen-VL deployment).
#[derive(Debug)]
pub struct HttpVlm {
    endpoint: Endpoint,
    image: VlmImage,
}

impl HttpVlm {
    pub fn new(settings: EndpointSettings, image: VlmImage) -> Result<Self, EndpointSetupError> {
        Ok(HttpVlm {
            endpoint: Endpoint::new(settings)?,
            image,
        })
    }
}

/// The observation's RGB image as PNG bytes.
pub fn encode_png(obs: &Observation) -> Result<Vec<u8>, VerifierError> {
    let (w, h) = (obs.width() as u32, obs.height() as u32);
    encode_png_region(obs, [0, 0, w, h])
}

/// The region `[x0, y0, x1, y1)` of the observation's RGB image as PNG bytes.
pub fn encode_png_region(obs: &Observation, bbox: [u32; 4]) -> Result<Vec<u8>, VerifierError> {
    use image::ImageEncoder;
    let (w, h) = (obs.width() as u32, obs.height() as u32);
    if w == 0 || h == 0 || obs.pixels() > th_types::MAX_PIXELS {
        return Err(VerifierError::Encode(format!("bad image size {w}x{h}")));
    }
    let (x0, y0) = (bbox[0].min(w - 1), bbox[1].min(h - 1));
    let (x1, y1) = (bbox[2].clamp(x0 + 1, w), bbox[3].clamp(y0 + 1, h));
    let rgb = obs.rgb_slice();
    let mut px = Vec::with_capacity(((x1 - x0) * (y1 - y0) * 3) as usize);
    for v in y0..y1 {
        let row = (v * w) as usize * 3;
        px.extend_from_slice(&rgb[row + x0 as usize * 3..row + x1 as usize * 3]);
    }
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&px, x1 - x0, y1 - y0, image::ExtendedColorType::Rgb8)
        .map_err(|e| VerifierError::Encode(e.to_string()))?;
    Ok(out)
}

/// A detection box enlarged by half its size on each side (the crop the VLM sees).
pub fn crop_box(bbox: [u16; 4]) -> [u32; 4] {
    let [x0, y0, x1, y1] = bbox.map(u32::from);
    let (mx, my) = ((x1.saturating_sub(x0)) / 2, (y1.saturating_sub(y0)) / 2);
    [x0.saturating_sub(mx), y0.saturating_sub(my), x1 + mx, y1 + my]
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
        let png = match self.image {
            VlmImage::View => encode_png(obs)?,
            VlmImage::Crop => encode_png_region(obs, crop_box(req.detection.bbox))?,
        };
        let body = self
            .endpoint
            .body(serde_json::json!([{"role": "user", "content": [
                {"type": "text", "text": verify_prompt(req.target)},
                {"type": "image_url", "image_url": {"url": format!("data:image/png;base64,{}", BASE64.encode(&png))}}
            ]}]));
        let yes_no = |a: &str| Some(parse_yes_no(a)).filter(|v| *v != Verdict::Unknown);
        match self.endpoint.ask(&body, yes_no) {
            Ok(v) => Ok(v),
            // The documented fallback: no usable answer within the budget is "unknown".
            Err(EndpointFailure::Timeout { .. } | EndpointFailure::BadAnswer { .. }) => Ok(Verdict::Unknown),
            Err(other) => Err(VerifierError::Http {
                url: self.endpoint.url().to_string(),
                why: other.to_string(),
            }),
        }
    }

    fn name(&self) -> &'static str {
        "http-vlm"
    }

    fn reset_episode(&mut self, _seed: u64) {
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
        let mut v = HttpVlm::new(settings("vlm", &url, 2000), VlmImage::View).unwrap();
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
        // The data URL is padded standard base64 (RFC 4648 §4) of exactly the frame's PNG.
        let b64 = text
            .split("data:image/png;base64,")
            .nth(1)
            .and_then(|t| t.split('"').next())
            .unwrap();
        assert_eq!(BASE64.decode(b64).unwrap(), encode_png(&obs).unwrap());
        // A slow server is "unknown", not an error.
        let (url, h) = serve_once(200, chat_body("Yes"), 800);
        let mut slow = HttpVlm::new(settings("vlm", &url, 150), VlmImage::View).unwrap();
        assert_eq!(slow.verify(&req).unwrap(), Verdict::Unknown);
        h.join().unwrap();
        let no_img = VerifyRequest {
            frame: SensorFrame::default(),
            ..req
        };
        assert!(matches!(v.verify(&no_img), Err(VerifierError::MissingImage)));
        // An answer in another language is neither yes nor no: "unknown", not an error.
        let (url, h) = serve_once(200, chat_body("Oui, il y en a une."), 0);
        let mut fr = HttpVlm::new(settings("vlm", &url, 2000), VlmImage::Crop).unwrap();
        assert_eq!(fr.verify(&req).unwrap(), Verdict::Unknown);
        assert_eq!(fr.endpoint_counters().map(|c| c.bad_answers), Some(1));
        assert!(h.join().unwrap().contains("data:image/png;base64,iVBOR"));
    }
}
