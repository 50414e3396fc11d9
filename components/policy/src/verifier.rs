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

/// The simulated VLM's answer rates (`[policy] sim_vlm_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimVlmRates {
    /// P(yes | the target is in the view).
    pub true_positive: f64,
    /// P(yes | no target in the view, the candidate is not a look-alike).
    pub false_positive: f64,
    /// P(yes | no target in the view, the candidate is a look-alike of the target).
    pub look_alike_false_positive: f64,
    /// P(unsure) of a fresh answer.
    pub unsure: f64,
    /// P(a repeated question about the same object repeats the last answer).
    pub correlation: f64,
    /// Target pixels (scaled from 640x480) that put the target "in the view".
    pub view_min_pixels: u32,
    /// What it answers.
    pub question: crate::config::VlmQuestion,
}

impl SimVlmRates {
    pub fn from_config(cfg: &crate::PolicyConfig) -> SimVlmRates {
        SimVlmRates {
            true_positive: cfg.sim_vlm_true_positive_rate,
            false_positive: cfg.sim_vlm_false_positive_rate,
            look_alike_false_positive: cfg.sim_vlm_look_alike_false_positive_rate,
            unsure: cfg.sim_vlm_unsure_rate,
            correlation: cfg.sim_vlm_answer_correlation,
            view_min_pixels: cfg.sim_vlm_view_min_pixels,
            question: cfg.sim_vlm_question,
        }
    }
}

/// NAMED SENSOR MODEL of a VLM over the world's ground truth.
///
/// It answers the paper's question, "is there a T in this view?": true when the frame shows at
/// least `view_min_pixels` (scaled from 640x480) of the target's category (with
/// `question = Box`: when the majority ground-truth class under the mask is the target). Its errors follow
/// the detector's: when the target is not in view, the object under the candidate (the majority
/// ground-truth instance of the detection's mask pixels) fools it with
/// `look_alike_false_positive` when the detector's confusion table pairs its class with the
/// target, else with `false_positive`. A fresh answer is unsure with `unsure`. Asked again about
/// the same instance, it repeats its last answer with probability `correlation` (a VLM shown
/// the same object from a similar view tends to say the same thing). Each query sleeps
/// `latency_ms` (a VLM's inference time, which the runtime's deadlines must absorb).
#[derive(Debug, Clone)]
pub struct SimulatedVlm {
    rates: SimVlmRates,
    latency_ms: u64,
    rng: ChaCha8Rng,
    look_alikes: std::collections::HashSet<(u8, u8)>,
    last: HashMap<u16, Verdict>,
}

impl SimulatedVlm {
    /// "Is this box a T", independent answers with one false-positive rate, no unsure answers
    /// (the model of earlier rounds).
    pub fn new(true_positive_rate: f64, false_positive_rate: f64, latency_ms: u64, seed: u64) -> Self {
        Self::with_rates(
            SimVlmRates {
                true_positive: true_positive_rate,
                false_positive: false_positive_rate,
                look_alike_false_positive: false_positive_rate,
                unsure: 0.0,
                correlation: 0.0,
                view_min_pixels: 1500,
                question: crate::config::VlmQuestion::Box,
            },
            latency_ms,
            seed,
        )
    }

    pub fn with_rates(rates: SimVlmRates, latency_ms: u64, seed: u64) -> Self {
        let c = |v: f64| if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
        SimulatedVlm {
            rates: SimVlmRates {
                true_positive: c(rates.true_positive),
                false_positive: c(rates.false_positive),
                look_alike_false_positive: c(rates.look_alike_false_positive),
                unsure: c(rates.unsure),
                correlation: c(rates.correlation),
                view_min_pixels: rates.view_min_pixels,
                question: rates.question,
            },
            latency_ms,
            rng: ChaCha8Rng::seed_from_u64(seed),
            look_alikes: Default::default(),
            last: HashMap::new(),
        }
    }

    /// The (object class, goal category) pairs the detector confuses.
    pub fn with_look_alikes(mut self, pairs: impl IntoIterator<Item = (ObjectClass, Category)>) -> Self {
        self.look_alikes = pairs.into_iter().map(|(c, g)| (c as u8, g.id())).collect();
        self
    }

    /// Reseeds the answer noise and forgets earlier answers (per episode).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.last.clear();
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

    /// Whether the frame shows the target ("is there a T in this view").
    pub fn in_view(gt: &GtFrame, target: Category, min_pixels_640x480: u32) -> bool {
        let n = gt.pixels().min(gt.class.len());
        let need = ((min_pixels_640x480 as usize * n) / (640 * 480)).max(1);
        gt.class[..n]
            .iter()
            .filter(|&&c| ObjectClass::from_id(c).category() == Some(target))
            .take(need)
            .count()
            >= need
    }
}

/// The majority (instance, class) under `pixels`.
fn majority(gt: &GtFrame, pixels: &[usize]) -> Option<(u16, u8)> {
    let n = gt.pixels().min(gt.class.len());
    let mut votes: HashMap<(u16, u8), usize> = HashMap::new();
    for &i in pixels.iter().filter(|&&i| i < n) {
        *votes.entry((gt.instance[i], gt.class[i])).or_default() += 1;
    }
    votes
        .into_iter()
        .max_by_key(|&(k, n)| (n, std::cmp::Reverse(k)))
        .map(|(k, _)| k)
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
        let pixels = req.mask_pixels();
        let under = majority(gt, &pixels);
        let instance = under.map_or(0, |(i, _)| i);
        if instance != 0 && self.rates.correlation > 0.0 {
            if let Some(&v) = self.last.get(&instance) {
                if self.rng.gen_bool(self.rates.correlation) {
                    return Ok(v);
                }
            }
        }
        let r = self.rates;
        let verdict = if r.unsure > 0.0 && self.rng.gen_bool(r.unsure) {
            Verdict::Unknown
        } else {
            let truth = match r.question {
                crate::config::VlmQuestion::View => Self::in_view(gt, req.target, r.view_min_pixels),
                crate::config::VlmQuestion::Box => Self::ground_truth(gt, &pixels, req.target),
            };
            let p_yes = if truth {
                r.true_positive
            } else if under.is_some_and(|(_, c)| self.look_alikes.contains(&(c, req.target.id()))) {
                r.look_alike_false_positive
            } else {
                r.false_positive
            };
            if self.rng.gen_bool(p_yes) {
                Verdict::Yes
            } else {
                Verdict::No
            }
        };
        if instance != 0 {
            self.last.insert(instance, verdict);
        }
        Ok(verdict)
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
    fn look_alikes_fool_it_more_and_repeats_are_correlated() {
        let (seg, gt, d) = frame(Category::Sofa, ObjectClass::Bed);
        let mut gt = gt;
        for v in 0..10 {
            for u in 0..10 {
                gt.instance[v * 20 + u] = 7;
            }
        }
        let req = VerifyRequest {
            target: Category::Sofa,
            detection: &d,
            seg: &seg,
            frame: SensorFrame {
                obs: None,
                gt: Some(&gt),
            },
        };
        let rates = SimVlmRates {
            true_positive: 0.9,
            false_positive: 0.0,
            look_alike_false_positive: 0.5,
            unsure: 0.0,
            correlation: 0.0,
            view_min_pixels: 1500,
            question: crate::config::VlmQuestion::View,
        };
        let mut plain = SimulatedVlm::with_rates(rates, 0, 3);
        assert!((0..200).all(|_| plain.verify(&req).unwrap() == Verdict::No));
        let mut fooled =
            SimulatedVlm::with_rates(rates, 0, 3).with_look_alikes([(ObjectClass::Bed, Category::Sofa)]);
        let yes = (0..2000)
            .filter(|_| fooled.verify(&req).unwrap() == Verdict::Yes)
            .count();
        assert!((850..1150).contains(&yes), "{yes}");
        // Correlated: consecutive answers about one instance agree far more often than 50 %.
        let mut sticky = SimulatedVlm::with_rates(
            SimVlmRates {
                correlation: 0.9,
                ..rates
            },
            0,
            3,
        )
        .with_look_alikes([(ObjectClass::Bed, Category::Sofa)]);
        let answers: Vec<_> = (0..2000).map(|_| sticky.verify(&req).unwrap()).collect();
        let same = answers.windows(2).filter(|w| w[0] == w[1]).count();
        assert!(same > 1800, "{same} of 1999 repeats");
        // Unsure answers at their rate.
        let mut unsure = SimulatedVlm::with_rates(SimVlmRates { unsure: 0.3, ..rates }, 0, 9);
        let n = (0..2000)
            .filter(|_| unsure.verify(&req).unwrap() == Verdict::Unknown)
            .count();
        assert!((500..700).contains(&n), "{n}");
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
