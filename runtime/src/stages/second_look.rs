//! The `second_look` verifier: th-perception's [`SecondLook`] (a second detector on a crop
//! around the candidate) behind th-policy's [`Verifier`] trait. It runs inside the policy stage,
//! on the policy's decision deadline, never on the per-frame perception path.

use crate::config::AppConfig;
use th_perception::{Look, SecondLook};
use th_policy::config::VerifierKind;
use th_policy::factory::{build_verifier, BoxedVerifier};
use th_policy::{SimVlmRates, SimulatedVlm, Verdict, Verifier, VerifierError, VerifyRequest};
use th_types::{Category, ObjectClass};

/// A second look at the candidate's box in the current RGB frame.
pub struct SecondLookVerifier {
    look: SecondLook,
}

impl SecondLookVerifier {
    pub fn new(look: SecondLook) -> SecondLookVerifier {
        SecondLookVerifier { look }
    }
}

impl Verifier for SecondLookVerifier {
    fn verify(&mut self, req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        let obs = req.frame.obs.ok_or(VerifierError::MissingImage)?;
        let (w, h) = (obs.camera.width, obs.camera.height);
        if w != req.seg.width || h != req.seg.height {
            return Err(VerifierError::SizeMismatch {
                seg_w: req.seg.width,
                seg_h: req.seg.height,
                w,
                h,
            });
        }
        let n = (w as usize * h as usize * 3).min(obs.rgb.len());
        let bbox = req.detection.bbox.map(|v| v as f32);
        let a = self
            .look
            .look(&obs.rgb[..n], w, h, bbox, req.target)
            .map_err(|e| VerifierError::Detector(e.to_string()))?;
        Ok(match a.look {
            Look::Yes => Verdict::Yes,
            Look::No => Verdict::No,
            Look::Unsure => Verdict::Unknown,
        })
    }

    fn name(&self) -> &'static str {
        "second-look"
    }
}

/// The look-alike pairs of the simulated detector's confusion table (the simulated VLM is
/// fooled by the same objects).
pub fn look_alikes(cfg: &AppConfig) -> Vec<(ObjectClass, Category)> {
    cfg.perception
        .simulated
        .confusion
        .iter()
        .flat_map(|(c, row)| row.iter().filter(|(_, &p)| p > 0.0).map(move |(g, _)| (*c, *g)))
        .collect()
}

/// The configured verifier: the second look and the simulated VLM are built here (they need the
/// detector and the perception stage's confusion table); the others by th-policy.
pub fn build(cfg: &AppConfig, seed: u64) -> Result<BoxedVerifier, super::StageError> {
    let p = &cfg.policy;
    Ok(match p.verifier {
        VerifierKind::SecondLook => {
            let look = SecondLook::load(&cfg.perception.coco, &cfg.perception.second_look)?;
            Box::new(SecondLookVerifier::new(look))
        }
        // Both ways of reading a config resolve "auto" (`AppConfig::resolve_derived`): one that
        // arrives here unresolved was built by hand, and guessing could pair the real detector
        // with the ground-truth verifier.
        VerifierKind::Auto => {
            return Err(super::StageError::Policy(th_policy::PolicyError::Config(
                "policy.verifier = \"auto\" reached the policy stage unresolved: read the config with \
                 AppConfig::load or AppConfig::from_toml_str, or name the verifier"
                    .into(),
            )))
        }
        VerifierKind::SimulatedVlm => Box::new(
            SimulatedVlm::with_rates(SimVlmRates::from_config(p), p.sim_vlm_latency_ms, seed)
                .with_look_alikes(look_alikes(cfg)),
        ),
        _ => build_verifier(p, seed)?,
    })
}
