//! `trihelper bench verifier`: the second look's answers on the first detector's goal-class
//! candidates, split by what the candidate really is, and the simulated VLM's rates fitted to
//! them.
//!
//! A candidate is a NanoDet box of a goal category at the detector's score threshold. Its truth:
//! `on_target` when the majority ground-truth class inside the box has the category;
//! `target_elsewhere` when not, but the frame shows the category (the bench's positive-frame
//! rule); otherwise `look_alike` when that majority class is paired with the category in the
//! simulated detector's confusion table, else `other`. The simulated VLM answers "is there a T
//! in this view", so its true-positive rate is fitted on the first two together. Answer correlation: over consecutive questions about the same
//! instance (majority instance in the box) in one house, `rho = (agree - agree_indep) / (1 -
//! agree_indep)`, where `agree_indep` is the agreement that independent answers at the measured
//! rates would give.

use super::frames;
use super::score::FrameTruth;
use anyhow::Context;
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::time::Instant;
use th_perception::coco_assemble::CocoModel;
use th_perception::{
    coco_to_category, CocoDetector, CocoOutput, DetectorConfig, Look, SecondLook, SecondLookConfig,
};
use th_types::clock::ms_since;
use th_types::stats::quantile;
use th_types::{Category, ObjectClass};
use th_world::render::Frame;
use th_world::WorldConfig;

/// Answers of one truth class.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct AnswerCounts {
    pub yes: usize,
    pub unsure: usize,
    pub no: usize,
}

impl AnswerCounts {
    fn add(&mut self, l: Look) {
        match l {
            Look::Yes => self.yes += 1,
            Look::Unsure => self.unsure += 1,
            Look::No => self.no += 1,
        }
    }

    pub fn total(&self) -> usize {
        self.yes + self.unsure + self.no
    }

    /// P(yes | a yes-or-no answer), `None` without one.
    pub fn yes_rate(&self) -> Option<f64> {
        let n = self.yes + self.no;
        (n > 0).then(|| self.yes as f64 / n as f64)
    }
}

/// The simulated VLM's rates fitted to the second look (`[policy] sim_vlm_*`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FittedRates {
    pub sim_vlm_true_positive_rate: f64,
    pub sim_vlm_false_positive_rate: f64,
    pub sim_vlm_look_alike_false_positive_rate: f64,
    pub sim_vlm_unsure_rate: f64,
    pub sim_vlm_answer_correlation: f64,
}

/// What the bench measured; the command's last stdout line.
#[derive(Debug, Clone, Serialize)]
pub struct VerifierReport {
    pub first_model: String,
    pub second_model: String,
    pub frames: usize,
    pub candidates: usize,
    /// Answers per truth class (`in_view`, `look_alike`, `other`).
    pub answers: BTreeMap<String, AnswerCounts>,
    /// Per goal category and truth class.
    pub answers_by_category: BTreeMap<String, BTreeMap<String, AnswerCounts>>,
    /// Consecutive questions about one instance: pairs and how many agreed.
    pub repeat_pairs: usize,
    pub repeat_agree: usize,
    pub fitted: FittedRates,
    /// One second look (crop, inference, matching), ms.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
    /// Per candidate: goal category, whether the target was really there (on the box or in
    /// view), and the second look's best matching score (0 = none above the floor).
    #[serde(skip)]
    pub scores: Vec<(Category, bool, f32)>,
}

/// The per-target `[yes_score, unsure_score]` chosen on the bench's candidates: the `yes_score`
/// on a 0.05 grid from 0.20 to 0.70 with the largest Youden index (true-yes rate minus false-yes
/// rate; ties: the lower), with `unsure_score = yes_score / 2` (the default's ratio). A target
/// with fewer than `min_per_side` positives or negatives keeps the shared default. Returns per
/// category `(yes, unsure, true-yes rate, false-yes rate, positives, negatives)`.
pub fn choose_scores(
    r: &VerifierReport,
    default: &SecondLookConfig,
    min_per_side: usize,
) -> BTreeMap<String, (f32, f32, f64, f64, usize, usize)> {
    let mut out = BTreeMap::new();
    for &c in &Category::GOALS {
        let mine: Vec<(bool, f32)> = r.scores.iter().filter(|s| s.0 == c).map(|s| (s.1, s.2)).collect();
        let pos = mine.iter().filter(|s| s.0).count();
        let neg = mine.len() - pos;
        let rates = |t: f32| {
            let tp = mine.iter().filter(|s| s.0 && s.1 >= t).count() as f64 / pos.max(1) as f64;
            let fp = mine.iter().filter(|s| !s.0 && s.1 >= t).count() as f64 / neg.max(1) as f64;
            (tp, fp)
        };
        let (yes, unsure) = if pos < min_per_side || neg < min_per_side {
            (default.yes_score, default.unsure_score)
        } else {
            let mut best = (f64::NEG_INFINITY, default.yes_score);
            for t in (4..=14).map(|k| k as f32 * 0.05) {
                let (tp, fp) = rates(t);
                if tp - fp > best.0 + 1e-12 {
                    best = (tp - fp, t);
                }
            }
            (best.1, best.1 / 2.0)
        };
        let (tp, fp) = rates(yes);
        out.insert(c.name().to_string(), (yes, unsure, tp, fp, pos, neg));
    }
    out
}

/// The bench's inputs.
pub struct VerifierSpec {
    pub set: frames::FrameSet,
    pub detector: DetectorConfig,
    pub second_look: SecondLookConfig,
    pub look_alikes: Vec<(ObjectClass, Category)>,
}

/// Runs the bench; `progress` gets one line per house.
pub fn run(spec: &VerifierSpec, progress: &mut dyn FnMut(&str)) -> anyhow::Result<VerifierReport> {
    let mut first = CocoDetector::load(&spec.detector).context("loading the first detector")?;
    let mut second =
        SecondLook::load(&spec.detector, &spec.second_look).context("loading the second look")?;
    let wcfg = WorldConfig::default();
    let intr = wcfg.intrinsics();
    let mut frame = Frame::new(&intr);
    let (w, h) = (intr.width as usize, intr.height as usize);
    let catalog = frames::catalog(&spec.set, &wcfg)?;
    let mut out = CocoOutput::default();
    let mut answers: BTreeMap<String, AnswerCounts> = BTreeMap::new();
    let mut by_cat: BTreeMap<String, BTreeMap<String, AnswerCounts>> = BTreeMap::new();
    let mut lat = Vec::new();
    let mut view_true = AnswerCounts::default();
    let mut scores = Vec::new();
    let (mut pairs, mut agree, mut frames_done, mut candidates) = (0usize, 0usize, 0usize, 0usize);
    for k in 0..spec.set.houses {
        let mut house = frames::house(&spec.set, k, &wcfg, catalog.as_ref())?;
        let mut last: HashMap<(u16, u8), Look> = HashMap::new();
        for pose in house.poses.clone() {
            frames::render(&mut house, &pose, &intr, &mut frame)?;
            frames_done += 1;
            let truth = FrameTruth::from_frame(&frame);
            out.clear(w, h);
            first.detect(&frame.rgb, w, h, &mut out)?;
            for b in out.boxes.clone() {
                let Some(cat) = coco_to_category(b.class_id).filter(|c| Category::GOALS.contains(c)) else {
                    continue;
                };
                let (inst, class) = majority_in_box(&frame, b.bbox);
                let on_target = class.is_some_and(|c| c.category() == Some(cat));
                let in_view = truth.category_pixels.get(&cat).copied().unwrap_or(0) >= truth.positive_pixels;
                let kind = if on_target {
                    "on_target"
                } else if in_view {
                    "target_elsewhere"
                } else if class.is_some_and(|c| spec.look_alikes.contains(&(c, cat))) {
                    "look_alike"
                } else {
                    "other"
                };
                let t0 = Instant::now();
                let a = second.look(&frame.rgb, w as u32, h as u32, b.bbox, cat)?;
                lat.push(ms_since(t0));
                candidates += 1;
                scores.push((cat, in_view || on_target, a.score));
                answers.entry(kind.into()).or_default().add(a.look);
                if in_view || on_target {
                    view_true.add(a.look);
                }
                by_cat
                    .entry(cat.name().into())
                    .or_default()
                    .entry(kind.into())
                    .or_default()
                    .add(a.look);
                if inst != 0 {
                    if let Some(prev) = last.insert((inst, cat.id()), a.look) {
                        pairs += 1;
                        agree += (prev == a.look) as usize;
                    }
                }
            }
        }
        progress(&format!(
            "house {}/{}: {frames_done} frames, {candidates} candidates",
            k + 1,
            spec.set.houses
        ));
    }
    let all = answers
        .values()
        .fold(AnswerCounts::default(), |a, b| AnswerCounts {
            yes: a.yes + b.yes,
            unsure: a.unsure + b.unsure,
            no: a.no + b.no,
        });
    let n = all.total().max(1) as f64;
    let (py, pu, pn) = (all.yes as f64 / n, all.unsure as f64 / n, all.no as f64 / n);
    let indep = py * py + pu * pu + pn * pn;
    let observed = if pairs > 0 {
        agree as f64 / pairs as f64
    } else {
        indep
    };
    let rho = if indep < 1.0 {
        ((observed - indep) / (1.0 - indep)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let rate = |k: &str| answers.get(k).and_then(|a| a.yes_rate()).unwrap_or(0.0);
    let fitted = FittedRates {
        sim_vlm_true_positive_rate: view_true.yes_rate().unwrap_or(0.0),
        sim_vlm_false_positive_rate: rate("other"),
        sim_vlm_look_alike_false_positive_rate: rate("look_alike"),
        sim_vlm_unsure_rate: pu,
        sim_vlm_answer_correlation: rho,
    };
    lat.sort_by(f64::total_cmp);
    let q = |p: f64| quantile(&lat, p).unwrap_or(f64::NAN);
    Ok(VerifierReport {
        first_model: spec.detector.model.name().into(),
        second_model: spec.second_look.model.name().into(),
        frames: frames_done,
        candidates,
        answers,
        answers_by_category: by_cat,
        repeat_pairs: pairs,
        repeat_agree: agree,
        fitted,
        latency_p50_ms: q(0.5),
        latency_p99_ms: q(0.99),
        scores,
    })
}

/// The majority (instance, class) of the ground-truth object pixels inside `bbox`.
fn majority_in_box(f: &Frame, bbox: [f32; 4]) -> (u16, Option<ObjectClass>) {
    let w = f.width as usize;
    let h = f.class.len() / w.max(1);
    let c = |v: f32, hi: usize| {
        if v.is_finite() {
            (v.max(0.0) as usize).min(hi)
        } else {
            0
        }
    };
    let (x0, y0, x1, y1) = (c(bbox[0], w), c(bbox[1], h), c(bbox[2], w), c(bbox[3], h));
    let mut votes: HashMap<(u16, u8), usize> = HashMap::new();
    for v in y0..y1 {
        for u in x0..x1 {
            let i = v * w + u;
            if f.class[i] != 0 {
                *votes.entry((f.instance[i], f.class[i])).or_default() += 1;
            }
        }
    }
    votes
        .into_iter()
        .max_by_key(|&(k, n)| (n, std::cmp::Reverse(k)))
        .map_or((0, None), |((i, c), _)| (i, Some(ObjectClass::from_id(c))))
}

/// The report as a Markdown table.
pub fn table(r: &VerifierReport) -> String {
    let mut s = format!(
        "second look ({}) on {} candidates of {} in {} frames\n\n| candidate | n | yes | unsure | no | P(yes | yes or no) |\n|---|---|---|---|---|---|",
        r.second_model, r.candidates, r.first_model, r.frames
    );
    for (k, a) in &r.answers {
        s += &format!(
            "\n| {k} | {} | {} | {} | {} | {} |",
            a.total(),
            a.yes,
            a.unsure,
            a.no,
            a.yes_rate().map_or("–".into(), |v| format!("{v:.2}"))
        );
    }
    let f = &r.fitted;
    s += &format!(
        "\n\nrepeated questions about one instance: {} of {} agree\nfitted simulated VLM: true_positive {:.2}, false_positive {:.2}, look_alike_false_positive {:.2}, unsure {:.2}, correlation {:.2}\nlatency per second look: p50 {:.1} ms, p99 {:.1} ms",
        r.repeat_agree,
        r.repeat_pairs,
        f.sim_vlm_true_positive_rate,
        f.sim_vlm_false_positive_rate,
        f.sim_vlm_look_alike_false_positive_rate,
        f.sim_vlm_unsure_rate,
        f.sim_vlm_answer_correlation,
        r.latency_p50_ms,
        r.latency_p99_ms
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scores_maximise_youden_and_small_classes_keep_the_default() {
        let mut scores = Vec::new();
        // Chair: positives score 0.5-0.9, negatives 0.1-0.4: the lowest perfect cut is 0.45.
        for k in 0..30 {
            scores.push((Category::Chair, true, 0.5 + (k % 5) as f32 * 0.1));
            scores.push((Category::Chair, false, 0.1 + (k % 7) as f32 * 0.05));
        }
        // Plant: overlapping scores (positives 0.37-0.67, negatives 0.22-0.42): 0.35 gives
        // J = 1 - 1/3, 0.45 gives 3/4 - 0, 0.5 gives 1/2 - 0.
        for k in 0..40 {
            scores.push((Category::Plant, true, 0.37 + (k % 4) as f32 * 0.1));
            scores.push((Category::Plant, false, 0.22 + (k % 3) as f32 * 0.1));
        }
        // Bed: too few negatives.
        for k in 0..30 {
            scores.push((Category::Bed, k > 2, 0.9));
        }
        let r = VerifierReport {
            first_model: "nanodet".into(),
            second_model: "centernet".into(),
            frames: 1,
            candidates: scores.len(),
            answers: BTreeMap::new(),
            answers_by_category: BTreeMap::new(),
            repeat_pairs: 0,
            repeat_agree: 0,
            fitted: FittedRates {
                sim_vlm_true_positive_rate: 0.0,
                sim_vlm_false_positive_rate: 0.0,
                sim_vlm_look_alike_false_positive_rate: 0.0,
                sim_vlm_unsure_rate: 0.0,
                sim_vlm_answer_correlation: 0.0,
            },
            latency_p50_ms: 0.0,
            latency_p99_ms: 0.0,
            scores,
        };
        let d = SecondLookConfig::default();
        let c = choose_scores(&r, &d, 20);
        let chair = c["chair"];
        assert!(
            (chair.0 - 0.45).abs() < 1e-6 && chair.2 == 1.0 && chair.3 == 0.0,
            "{chair:?}"
        );
        let plant = c["plant"];
        assert!(
            (plant.0 - 0.45).abs() < 1e-6 && plant.2 == 0.75 && plant.3 == 0.0,
            "{plant:?}"
        );
        assert_eq!((c["bed"].0, c["bed"].1), (d.yes_score, d.unsure_score));
    }
}
