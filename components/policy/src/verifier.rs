//! The Detection Helper's double-check (paper §IV-B-3): a [`Verifier`] judges whether the target
//! really is in the current frame.
//!
//! The paper uses Qwen-VL-Chat-Int4 with the prompt [`VERIFY_PROMPT`]. No VLM ships offline, so
//! the default is [`SimulatedVlm`], a NAMED SENSOR MODEL: it reads the world's ground truth (the
//! only place in this crate that does) and answers like a VLM with configurable true- and
//! false-positive rates and latency. [`crate::HttpVlm`] asks a real VLM server; [`NoVerifier`]
//! accepts everything.

use crate::error::VerifierError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use th_types::{Category, Detection, GtFrame, ObjectClass, Observation, Segmentation};

/// The paper's verification prompt; `{T}` is replaced by the target's name.
pub const VERIFY_PROMPT: &str = "Based on all the objects in this picture and the information of this \
room, judge whether {T} exists in this picture, and output only yes or no.";

/// The paper's prompt for `target`.
pub fn verify_prompt(target: Category) -> String {
    VERIFY_PROMPT.replace("{T}", &crate::scorer::words(target))
}

/// A verifier's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Yes,
    No,
    /// Timeout or an answer that is neither yes nor no.
    Unknown,
}

/// The sensor data of the current step, as the runtime has it.
///
/// `gt` is ground truth: only the named sensor model [`SimulatedVlm`] reads it; the policy itself
/// never looks at it and only passes it through.
#[derive(Clone, Copy, Default)]
pub struct SensorFrame<'a> {
    /// The RGB-D observation of this step (for [`crate::HttpVlm`]).
    pub obs: Option<&'a Observation>,
    /// Ground truth of this step's frame (for [`SimulatedVlm`] only).
    pub gt: Option<&'a GtFrame>,
}

/// One verification request: the target, the detection and the frames it came from.
#[derive(Clone, Copy)]
pub struct VerifyRequest<'a> {
    pub target: Category,
    pub detection: &'a Detection,
    pub seg: &'a Segmentation,
    pub frame: SensorFrame<'a>,
}

impl VerifyRequest<'_> {
    /// Pixel indices of the detection's mask: pixels inside its box labelled with its category.
    pub fn mask_pixels(&self) -> Vec<usize> {
        let (w, h) = (self.seg.width as usize, self.seg.height as usize);
        let [x0, y0, x1, y1] = self.detection.bbox.map(|v| v as usize);
        let (x1, y1) = (x1.min(w), y1.min(h));
        let cat = self.seg.category_slice();
        let mut out = Vec::new();
        for v in y0.min(y1)..y1 {
            for u in x0.min(x1)..x1 {
                let i = v * w + u;
                if cat.get(i) == Some(&self.detection.category) {
                    out.push(i);
                }
            }
        }
        out
    }
}

/// Double-checks a detection of the target.
pub trait Verifier {
    fn verify(&mut self, req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError>;
    fn name(&self) -> &'static str;
    /// Called at each episode start with a per-episode seed (noise models reseed here).
    fn reset_episode(&mut self, _seed: u64) {}
    /// This episode's endpoint counters, for verifiers that call a remote endpoint.
    fn endpoint_counters(&self) -> Option<crate::endpoint::EndpointCounters> {
        None
    }
}

/// No double-check: every detection is accepted (`verifier = "none"`).
#[derive(Debug, Clone, Default)]
pub struct NoVerifier;

impl Verifier for NoVerifier {
    fn verify(&mut self, _req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        Ok(Verdict::Yes)
    }

    fn name(&self) -> &'static str {
        "none"
    }
}

/// NAMED SENSOR MODEL of a VLM over the world's ground truth.
///
/// Truth: the majority ground-truth [`ObjectClass`] under the detection's mask pixels has the
/// target category. Answer: "yes" with probability `true_positive_rate` when true, and with
/// `false_positive_rate` when false. Each query sleeps `latency_ms` (a VLM's inference time,
/// which the runtime's deadlines must absorb).
#[derive(Debug, Clone)]
pub struct SimulatedVlm {
    true_positive_rate: f64,
    false_positive_rate: f64,
    latency_ms: u64,
    rng: ChaCha8Rng,
}

impl SimulatedVlm {
    pub fn new(true_positive_rate: f64, false_positive_rate: f64, latency_ms: u64, seed: u64) -> Self {
        SimulatedVlm {
            true_positive_rate: true_positive_rate.clamp(0.0, 1.0),
            false_positive_rate: false_positive_rate.clamp(0.0, 1.0),
            latency_ms,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Reseeds the answer noise (per episode).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// Whether the target is truly under the mask (majority ground-truth class).
    pub fn ground_truth(gt: &GtFrame, pixels: &[usize], target: Category) -> bool {
        let mut votes: HashMap<u8, usize> = HashMap::new();
        let classes = &gt.class[..gt.pixels().min(gt.class.len())];
        for &i in pixels {
            if let Some(&c) = classes.get(i) {
                *votes.entry(c).or_default() += 1;
            }
        }
        let majority = votes
            .into_iter()
            .max_by_key(|&(c, n)| (n, std::cmp::Reverse(c)))
            .map(|(c, _)| c);
        majority.and_then(|c| ObjectClass::from_id(c).category()) == Some(target)
    }
}

impl Verifier for SimulatedVlm {
    fn verify(&mut self, req: &VerifyRequest<'_>) -> Result<Verdict, VerifierError> {
        let gt = req.frame.gt.ok_or(VerifierError::MissingGroundTruth)?;
        if gt.width != req.seg.width || gt.height != req.seg.height {
            return Err(VerifierError::SizeMismatch {
                seg_w: req.seg.width,
                seg_h: req.seg.height,
                w: gt.width,
                h: gt.height,
            });
        }
        if self.latency_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.latency_ms));
        }
        let truth = Self::ground_truth(gt, &req.mask_pixels(), req.target);
        let p_yes = if truth {
            self.true_positive_rate
        } else {
            self.false_positive_rate
        };
        Ok(if self.rng.gen_bool(p_yes) {
            Verdict::Yes
        } else {
            Verdict::No
        })
    }

    fn name(&self) -> &'static str {
        "simulated-vlm"
    }

    fn reset_episode(&mut self, seed: u64) {
        self.reseed(seed);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A 20x10 frame where a detection box (0..10, 0..10) is labelled `cat` and the ground truth
    /// under it is `class`.
    pub(crate) fn frame(cat: Category, class: ObjectClass) -> (Box<Segmentation>, Box<GtFrame>, Detection) {
        let mut seg = Segmentation::new_boxed();
        seg.clear(20, 10);
        let mut gt = GtFrame::new_boxed();
        gt.width = 20;
        gt.height = 10;
        for v in 0..10 {
            for u in 0..10 {
                seg.category[v * 20 + u] = cat.id();
                gt.class[v * 20 + u] = class as u8;
            }
        }
        let d = Detection {
            category: cat.id(),
            score: 0.9,
            bbox: [0, 0, 10, 10],
            pixels: 100,
            ..Default::default()
        };
        (seg, gt, d)
    }

    #[test]
    fn simulated_vlm_follows_ground_truth_and_rates() {
        let (seg, gt, d) = frame(Category::Toilet, ObjectClass::Cabinet);
        let req = VerifyRequest {
            target: Category::Toilet,
            detection: &d,
            seg: &seg,
            frame: SensorFrame {
                obs: None,
                gt: Some(&gt),
            },
        };
        assert_eq!(req.mask_pixels().len(), 100);
        let mut perfect = SimulatedVlm::new(1.0, 0.0, 0, 1);
        assert_eq!(perfect.verify(&req).unwrap(), Verdict::No);
        let (seg2, gt2, d2) = frame(Category::Toilet, ObjectClass::Toilet);
        let req2 = VerifyRequest {
            detection: &d2,
            seg: &seg2,
            frame: SensorFrame {
                obs: None,
                gt: Some(&gt2),
            },
            ..req
        };
        assert_eq!(perfect.verify(&req2).unwrap(), Verdict::Yes);
        // A 30 % false-positive rate shows up in the answers.
        let mut noisy = SimulatedVlm::new(1.0, 0.3, 0, 7);
        let yes = (0..2000)
            .filter(|_| noisy.verify(&req).unwrap() == Verdict::Yes)
            .count();
        assert!((500..700).contains(&yes), "{yes} yes of 2000");
        let no_gt = VerifyRequest {
            frame: SensorFrame::default(),
            ..req
        };
        assert!(matches!(
            perfect.verify(&no_gt),
            Err(VerifierError::MissingGroundTruth)
        ));
    }

    #[test]
    fn latency_is_applied() {
        let (seg, gt, d) = frame(Category::Bed, ObjectClass::Bed);
        let req = VerifyRequest {
            target: Category::Bed,
            detection: &d,
            seg: &seg,
            frame: SensorFrame {
                obs: None,
                gt: Some(&gt),
            },
        };
        let mut v = SimulatedVlm::new(1.0, 0.0, 30, 0);
        let t = std::time::Instant::now();
        assert_eq!(v.verify(&req).unwrap(), Verdict::Yes);
        assert!(t.elapsed().as_millis() >= 30);
    }
}
