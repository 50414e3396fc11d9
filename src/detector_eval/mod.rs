//! `trihelper bench detector`: the shipped COCO detector against the world's ground truth.

pub mod calibrate;
pub mod frames;
pub mod miss_fit;
pub mod score;
pub mod verifier;

use anyhow::Context;
use score::{FrameTruth, MaskTally, Tally};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;
use th_perception::coco_assemble::CocoModel;
use th_perception::{CocoDetector, CocoOutput, DetectorConfig};
use th_types::clock::ms_since;
use th_types::stats::quantile;
use th_types::Category;
use th_world::render::Frame;
use th_world::WorldConfig;

/// What the bench measured. The last stdout line of the command is this, as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct DetectorReport {
    pub model: String,
    pub engine: String,
    pub furniture: String,
    pub frames: usize,
    pub thresholds: Vec<f32>,
    /// Per threshold (as text), per category: recall over positive frames (`null`: none).
    pub recall_by_threshold: BTreeMap<String, BTreeMap<String, Option<f64>>>,
    pub precision_by_threshold: BTreeMap<String, BTreeMap<String, Option<f64>>>,
    pub fp_per_frame_by_threshold: BTreeMap<String, BTreeMap<String, f64>>,
    pub positive_frames: BTreeMap<String, usize>,
    /// Recall and precision at the first (lower) threshold.
    pub recall: BTreeMap<String, Option<f64>>,
    pub precision: BTreeMap<String, Option<f64>>,
    /// Mean mask IoU of the depth cut and of the box fill over true detections (lower threshold).
    pub mask_iou_depth_cut: f64,
    pub mask_iou_box_fill: f64,
    pub masks_scored: usize,
    /// Latency of one frame (resize, inference, decode, NMS), ms, per thread count.
    pub latency_ms_by_threads: BTreeMap<String, [f64; 2]>,
    /// p50 / p99 on one thread.
    pub latency_p50_ms: f64,
    pub latency_p99_ms: f64,
}

/// The bench's inputs.
pub struct BenchSpec {
    pub set: frames::FrameSet,
    pub detector: DetectorConfig,
    pub thresholds: Vec<f32>,
    pub threads: Vec<usize>,
}

/// Runs the bench; `progress` gets one line per house; `evidence` (calibration) collects every
/// sighting at the detector's configured score threshold.
pub fn run(
    spec: &BenchSpec,
    mut evidence: Option<&mut calibrate::Evidence>,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<DetectorReport> {
    let low = spec.thresholds.iter().copied().fold(f32::INFINITY, f32::min);
    let mut dets: Vec<CocoDetector> = Vec::new();
    for &t in &spec.threads {
        let cfg = DetectorConfig {
            threads: t,
            ..spec.detector.clone()
        };
        let mut d = CocoDetector::load(&cfg).context("loading the detector")?;
        d.set_score_threshold(low);
        dets.push(d);
    }
    let engine = dets.first().map_or("none", |d| d.engine_name()).to_string();
    let wcfg = WorldConfig::default();
    let intr = wcfg.intrinsics();
    let mut frame = Frame::new(&intr);
    let mut tallies: Vec<Tally> = spec.thresholds.iter().map(|&t| Tally::new(t)).collect();
    let mut masks = MaskTally::default();
    let mut lat: Vec<Vec<f64>> = vec![Vec::new(); dets.len()];
    let mut out = CocoOutput::default();
    let (w, h) = (intr.width as usize, intr.height as usize);
    let catalog = frames::catalog(&spec.set, &wcfg)?;
    for k in 0..spec.set.houses {
        let mut house = frames::house(&spec.set, k, &wcfg, catalog.as_ref())?;
        let poses = house.poses.clone();
        for pose in &poses {
            frames::render(&mut house, pose, &intr, &mut frame)?;
            let truth = FrameTruth::from_frame(&frame);
            for (j, d) in dets.iter_mut().enumerate() {
                out.clear(w, h);
                let t0 = Instant::now();
                d.detect(&frame.rgb, w, h, &mut out)?;
                lat[j].push(ms_since(t0));
            }
            for t in &mut tallies {
                t.add(&truth, &out.boxes);
            }
            masks.add(&truth, &frame, &out.boxes, &spec.detector.depth_cut, low);
            if let Some(ev) = evidence.as_deref_mut() {
                ev.add(&truth, &out.boxes, &spec.detector, w);
            }
        }
        progress(&format!(
            "house {}/{} (seed {}): {} frames",
            k + 1,
            spec.set.houses,
            spec.set.first_seed + k as u64,
            tallies[0].frames
        ));
    }
    let name = |c: Category| c.name().to_string();
    let key = |t: f32| format!("{t:.2}");
    let mut r = DetectorReport {
        model: spec.detector.model.name().into(),
        engine,
        furniture: if spec.set.furniture_dir.is_empty() {
            "procedural".into()
        } else {
            "sweethome3d".into()
        },
        frames: tallies[0].frames,
        thresholds: spec.thresholds.clone(),
        recall_by_threshold: BTreeMap::new(),
        precision_by_threshold: BTreeMap::new(),
        fp_per_frame_by_threshold: BTreeMap::new(),
        positive_frames: Category::GOALS
            .iter()
            .map(|&c| (name(c), tallies[0].per.get(&c).map_or(0, |e| e.positive_frames)))
            .collect(),
        recall: BTreeMap::new(),
        precision: BTreeMap::new(),
        mask_iou_depth_cut: masks.mean().0,
        mask_iou_box_fill: masks.mean().1,
        masks_scored: masks.masks,
        latency_ms_by_threads: BTreeMap::new(),
        latency_p50_ms: f64::NAN,
        latency_p99_ms: f64::NAN,
    };
    for t in &tallies {
        let g = &Category::GOALS;
        r.recall_by_threshold.insert(
            key(t.threshold),
            g.iter().map(|&c| (name(c), t.recall(c))).collect(),
        );
        r.precision_by_threshold.insert(
            key(t.threshold),
            g.iter().map(|&c| (name(c), t.precision(c))).collect(),
        );
        r.fp_per_frame_by_threshold.insert(
            key(t.threshold),
            g.iter().map(|&c| (name(c), t.fp_per_frame(c))).collect(),
        );
    }
    r.recall = r.recall_by_threshold[&key(low)].clone();
    r.precision = r.precision_by_threshold[&key(low)].clone();
    for (j, &t) in spec.threads.iter().enumerate() {
        lat[j].sort_by(f64::total_cmp);
        let p = [0.5, 0.99].map(|q| quantile(&lat[j], q).unwrap_or(f64::NAN));
        r.latency_ms_by_threads.insert(t.to_string(), p);
        if j == 0 {
            (r.latency_p50_ms, r.latency_p99_ms) = (p[0], p[1]);
        }
    }
    Ok(r)
}

/// Per goal category, the threshold of `r.thresholds` with the highest F-beta (ties: the
/// lower), with its recall, precision and F-beta; categories with no positive frame or no
/// detection at any threshold are left out. `beta < 1` weighs precision more than recall.
pub fn choose_thresholds(r: &DetectorReport, beta: f64) -> BTreeMap<String, (f32, f64, f64, f64)> {
    let b2 = beta * beta;
    let mut out = BTreeMap::new();
    let mut ts = r.thresholds.clone();
    ts.sort_by(f32::total_cmp);
    for &c in &Category::GOALS {
        let n = c.name();
        let mut best: Option<(f32, f64, f64, f64)> = None;
        for &t in &ts {
            let k = format!("{t:.2}");
            let (Some(Some(rec)), Some(Some(prec))) = (
                r.recall_by_threshold.get(&k).and_then(|m| m.get(n)),
                r.precision_by_threshold.get(&k).and_then(|m| m.get(n)),
            ) else {
                continue;
            };
            let den = b2 * prec + rec;
            let f1 = if den > 0.0 {
                (1.0 + b2) * prec * rec / den
            } else {
                0.0
            };
            if best.is_none_or(|b| f1 > b.3 + 1e-12) {
                best = Some((t, *rec, *prec, f1));
            }
        }
        if let Some(b) = best {
            out.insert(n.to_string(), b);
        }
    }
    out
}

/// The report as a Markdown table (the README's).
pub fn table(r: &DetectorReport) -> String {
    let mut s = format!(
        "{} on {}, {} furniture, {} frames\n\n| category | positive frames |",
        r.model, r.engine, r.furniture, r.frames
    );
    for t in &r.thresholds {
        s += &format!(" recall @{t} | precision @{t} | FP/frame @{t} |");
    }
    s += "\n|---|---|";
    for _ in &r.thresholds {
        s += "---|---|---|";
    }
    let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    for &c in &Category::GOALS {
        let n = c.name();
        s += &format!("\n| {n} | {} |", r.positive_frames.get(n).copied().unwrap_or(0));
        for t in &r.thresholds {
            let k = format!("{t:.2}");
            s += &format!(
                " {} | {} | {:.3} |",
                f(r.recall_by_threshold[&k][n]),
                f(r.precision_by_threshold[&k][n]),
                r.fp_per_frame_by_threshold[&k][n]
            );
        }
    }
    s += &format!(
        "\n\nmask IoU over {} true detections: depth cut {:.3}, box fill {:.3}\nlatency ms (p50, p99):",
        r.masks_scored, r.mask_iou_depth_cut, r.mask_iou_box_fill
    );
    for (t, [p50, p99]) in &r.latency_ms_by_threads {
        s += &format!(" {t} thread(s) {p50:.1} / {p99:.1};");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thresholds_follow_f_beta_per_category() {
        let per = |v: [Option<f64>; 3]| -> BTreeMap<String, BTreeMap<String, Option<f64>>> {
            ["0.20", "0.30", "0.40"]
                .iter()
                .zip(v)
                .map(|(k, x)| (k.to_string(), [("chair".to_string(), x)].into_iter().collect()))
                .collect()
        };
        let r = DetectorReport {
            model: "nanodet".into(),
            engine: "ort".into(),
            furniture: "procedural".into(),
            frames: 10,
            thresholds: vec![0.4, 0.2, 0.3],
            // Recall falls and precision rises with the threshold.
            recall_by_threshold: per([Some(0.8), Some(0.6), Some(0.3)]),
            precision_by_threshold: per([Some(0.4), Some(0.7), Some(0.9)]),
            fp_per_frame_by_threshold: BTreeMap::new(),
            positive_frames: BTreeMap::new(),
            recall: BTreeMap::new(),
            precision: BTreeMap::new(),
            mask_iou_depth_cut: 0.0,
            mask_iou_box_fill: 0.0,
            masks_scored: 0,
            latency_ms_by_threads: BTreeMap::new(),
            latency_p50_ms: 0.0,
            latency_p99_ms: 0.0,
        };
        // F1: 0.533, 0.646, 0.45 -> 0.3. F2 (recall first): 0.667, 0.618, 0.346 -> 0.2.
        assert_eq!(choose_thresholds(&r, 1.0)["chair"].0, 0.3);
        assert_eq!(choose_thresholds(&r, 2.0)["chair"].0, 0.2);
        // F0.5 (precision first): 0.444, 0.677, 0.643 -> 0.3; with 0.9 precision at 0.4 and
        // recall 0.5 it moves up.
        assert_eq!(choose_thresholds(&r, 0.5)["chair"].0, 0.3);
        let mut r2 = r.clone();
        r2.recall_by_threshold = per([Some(0.8), Some(0.6), Some(0.5)]);
        assert_eq!(choose_thresholds(&r2, 0.5)["chair"].0, 0.4);
        assert!(!choose_thresholds(&r, 1.0).contains_key("bed"));
    }
}
