//! The second look (the Detection Helper's image-based verifier): a second, independent COCO
//! detector runs on an enlarged crop around a candidate box and says whether it sees the target
//! there.
//!
//! Rule: the crop is the candidate's box grown by `crop_margin` of its size on every side, made
//! square (so the detector's square input does not stretch it) and at least `min_crop_px` wide,
//! clipped to the frame. The detector (CenterNet by default: about a sixth of NanoDet's false
//! positives in `trihelper bench detector`) runs on the crop, which it scales up to its input
//! side: a small far object is seen at several times the resolution the first detector had. A
//! box of the target's category whose intersection with the candidate box covers at least
//! `match_overlap` of the smaller of the two counts; its score `s` gives the answer: `s >=
//! yes_score` yes, `s >= unsure_score` unsure, otherwise (or no such box) no.

use crate::coco::coco_to_category;
use crate::coco_assemble::{CocoModel, CocoOutput};
use crate::detector::{CocoDetector, DetectorConfig, DetectorModel};
use crate::error::PerceptionError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use th_types::Category;

/// `[perception.second_look]` config section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SecondLookConfig {
    /// The second detector (our choice: CenterNet, the one with fewer false positives).
    pub model: DetectorModel,
    /// Intra-op threads of the second detector, >= 1 (it runs in the policy stage).
    pub threads: usize,
    /// Score at or above which the answer is yes.
    pub yes_score: f32,
    /// Score at or above which (below `yes_score`) the answer is unsure.
    pub unsure_score: f32,
    /// The crop grows the candidate box by this fraction of its width/height on each side.
    pub crop_margin: f32,
    /// Smallest crop side, pixels (a tiny box still gets context).
    pub min_crop_px: u32,
    /// Intersection over the smaller box that ties a second-look box to the candidate.
    pub match_overlap: f32,
    /// Per-category `[yes_score, unsure_score]` that replace the two above for that target
    /// (category name → scores; empty = the same for all). Chosen on the bench frames by
    /// `trihelper bench verifier --choose-thresholds` (docs/detection.md).
    pub class_scores: BTreeMap<String, [f32; 2]>,
}

impl Default for SecondLookConfig {
    fn default() -> Self {
        SecondLookConfig {
            model: DetectorModel::Centernet,
            threads: 2,
            yes_score: 0.4,
            unsure_score: 0.2,
            crop_margin: 1.5,
            min_crop_px: 160,
            match_overlap: 0.5,
            class_scores: BTreeMap::new(),
        }
    }
}

impl SecondLookConfig {
    /// `(yes_score, unsure_score)` for target `c`.
    pub fn scores_for(&self, c: Category) -> (f32, f32) {
        self.class_scores
            .get(c.name())
            .map_or((self.yes_score, self.unsure_score), |&[y, u]| (y, u))
    }

    /// The lowest unsure score of any target: the second detector keeps boxes down to it.
    pub fn min_unsure_score(&self) -> f32 {
        self.class_scores
            .values()
            .map(|s| s[1])
            .fold(self.unsure_score, f32::min)
    }

    pub fn validate(&self) -> Result<(), PerceptionError> {
        let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        for (name, &[y, u]) in &self.class_scores {
            if Category::from_name(name).is_none() {
                return Err(PerceptionError::config(
                    "second_look.class_scores",
                    name,
                    "is not a category name (chair, bed, plant, toilet, tv_monitor, sofa, ...)",
                ));
            }
            if !(unit(y) && unit(u) && u <= y) {
                return Err(PerceptionError::config(
                    "second_look.class_scores",
                    format!("{name} = [{y}, {u}]"),
                    "must be [yes_score, unsure_score] in [0, 1] with unsure_score <= yes_score",
                ));
            }
        }
        if !(unit(self.yes_score) && unit(self.unsure_score) && self.unsure_score <= self.yes_score) {
            return Err(PerceptionError::config(
                "second_look.unsure_score",
                self.unsure_score,
                "unsure_score and yes_score must be in [0, 1] with unsure_score <= yes_score",
            ));
        }
        if !(self.crop_margin.is_finite() && (0.0..=4.0).contains(&self.crop_margin)) {
            return Err(PerceptionError::config(
                "second_look.crop_margin",
                self.crop_margin,
                "must be in [0, 4]",
            ));
        }
        if !(unit(self.match_overlap) && self.match_overlap > 0.0) {
            return Err(PerceptionError::config(
                "second_look.match_overlap",
                self.match_overlap,
                "must be in (0, 1]",
            ));
        }
        if self.threads == 0 || self.threads > 64 {
            return Err(PerceptionError::config(
                "second_look.threads",
                self.threads,
                "must be in 1..=64",
            ));
        }
        if self.min_crop_px < 8 {
            return Err(PerceptionError::config(
                "second_look.min_crop_px",
                self.min_crop_px,
                "must be >= 8",
            ));
        }
        Ok(())
    }
}

/// What the second look saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Look {
    Yes,
    Unsure,
    No,
}

/// The answer and the best matching score (0 when nothing matched).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SecondLookAnswer {
    pub look: Look,
    pub score: f32,
    /// The crop, x0, y0, x1, y1 in frame pixels.
    pub crop: [u32; 4],
}

/// The second detector and its crop buffer.
pub struct SecondLook {
    model: Box<dyn CocoModel>,
    cfg: SecondLookConfig,
    crop: Vec<u8>,
    out: CocoOutput,
}

impl SecondLook {
    /// Loads the configured second detector with the first one's files and engine settings.
    pub fn load(detector: &DetectorConfig, cfg: &SecondLookConfig) -> Result<SecondLook, PerceptionError> {
        cfg.validate()?;
        let dcfg = DetectorConfig {
            model: cfg.model,
            threads: cfg.threads,
            score_threshold: cfg.min_unsure_score(),
            class_score_thresholds: BTreeMap::new(),
            ..detector.clone()
        };
        let det = CocoDetector::load(&dcfg)?;
        Ok(SecondLook::with_model(Box::new(det), cfg.clone()))
    }

    /// Wraps any COCO model (tests); it should keep boxes down to `unsure_score`.
    pub fn with_model(model: Box<dyn CocoModel>, cfg: SecondLookConfig) -> SecondLook {
        SecondLook {
            model,
            cfg,
            crop: Vec::new(),
            out: CocoOutput::default(),
        }
    }

    pub fn config(&self) -> &SecondLookConfig {
        &self.cfg
    }

    /// The crop around `bbox` (x0, y0, x1, y1 pixels) in a `width x height` frame.
    pub fn crop_rect(&self, bbox: [f32; 4], width: u32, height: u32) -> Option<[u32; 4]> {
        let [x0, y0, x1, y1] = bbox;
        if !(bbox.iter().all(|v| v.is_finite()) && x1 > x0 && y1 > y0) || width == 0 || height == 0 {
            return None;
        }
        let (bw, bh) = (x1 - x0, y1 - y0);
        let m = self.cfg.crop_margin;
        let side = ((bw + 2.0 * m * bw).max(bh + 2.0 * m * bh))
            .max(self.cfg.min_crop_px as f32)
            .min(width.min(height) as f32);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        // Shift the square inside the frame rather than cut it.
        let place = |c: f32, limit: u32| -> (u32, u32) {
            let lo = (c - side / 2.0).clamp(0.0, limit as f32 - side).floor().max(0.0) as u32;
            (lo, (lo + side.ceil() as u32).min(limit))
        };
        let (cx0, cx1) = place(cx, width);
        let (cy0, cy1) = place(cy, height);
        (cx1 > cx0 && cy1 > cy0).then_some([cx0, cy0, cx1, cy1])
    }

    /// Looks again at `bbox` in the RGB frame (row-major, 3 bytes per pixel) for `target`.
    pub fn look(
        &mut self,
        rgb: &[u8],
        width: u32,
        height: u32,
        bbox: [f32; 4],
        target: Category,
    ) -> Result<SecondLookAnswer, PerceptionError> {
        let (w, h) = (width as usize, height as usize);
        if rgb.len() < w * h * 3 {
            return Err(PerceptionError::ImageBytes {
                got: rgb.len(),
                width: w,
                height: h,
            });
        }
        let Some(crop) = self.crop_rect(bbox, width, height) else {
            return Ok(SecondLookAnswer {
                look: Look::No,
                score: 0.0,
                crop: [0; 4],
            });
        };
        let [cx0, cy0, cx1, cy1] = crop.map(|v| v as usize);
        let (cw, ch) = (cx1 - cx0, cy1 - cy0);
        self.crop.clear();
        for v in cy0..cy1 {
            self.crop
                .extend_from_slice(&rgb[(v * w + cx0) * 3..(v * w + cx1) * 3]);
        }
        self.out.clear(cw, ch);
        self.model.detect(&self.crop, cw, ch, &mut self.out)?;
        let cand = [
            bbox[0] - cx0 as f32,
            bbox[1] - cy0 as f32,
            bbox[2] - cx0 as f32,
            bbox[3] - cy0 as f32,
        ];
        let score = self
            .out
            .boxes
            .iter()
            .filter(|b| coco_to_category(b.class_id) == Some(target))
            .filter(|b| overlap_of_smaller(&b.bbox, &cand) >= self.cfg.match_overlap)
            .map(|b| b.score)
            .fold(0.0f32, f32::max);
        let (yes_score, unsure_score) = self.cfg.scores_for(target);
        let look = if score >= yes_score {
            Look::Yes
        } else if score >= unsure_score && score > 0.0 {
            Look::Unsure
        } else {
            Look::No
        };
        Ok(SecondLookAnswer { look, score, crop })
    }
}

/// Intersection area over the smaller box's area (0 for empty or non-finite boxes).
pub fn overlap_of_smaller(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let area = |r: &[f32; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let small = area(a).min(area(b));
    if small > 0.0 && (iw * ih).is_finite() {
        iw * ih / small
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coco_assemble::CocoBox;

    /// A model that reports one box at a fixed place (in its input's pixels) and records the
    /// size of the image it was given.
    struct Fixed {
        class_id: u16,
        score: f32,
        frac: [f32; 4],
        seen: std::sync::Arc<std::sync::Mutex<(usize, usize)>>,
    }

    impl CocoModel for Fixed {
        fn detect(
            &mut self,
            _rgb: &[u8],
            w: usize,
            h: usize,
            out: &mut CocoOutput,
        ) -> Result<(), PerceptionError> {
            *self.seen.lock().unwrap() = (w, h);
            let f = self.frac;
            out.boxes.push(CocoBox {
                class_id: self.class_id,
                score: self.score,
                bbox: [f[0] * w as f32, f[1] * h as f32, f[2] * w as f32, f[3] * h as f32],
                mask: None,
            });
            Ok(())
        }
    }

    fn look_with(class_id: u16, score: f32) -> (Look, (usize, usize)) {
        look_with_cfg(class_id, score, SecondLookConfig::default())
    }

    fn look_with_cfg(class_id: u16, score: f32, cfg: SecondLookConfig) -> (Look, (usize, usize)) {
        let seen = std::sync::Arc::new(std::sync::Mutex::new((0, 0)));
        let model = Fixed {
            class_id,
            score,
            frac: [0.3, 0.3, 0.7, 0.7],
            seen: seen.clone(),
        };
        let mut sl = SecondLook::with_model(Box::new(model), cfg);
        let rgb = vec![100u8; 640 * 480 * 3];
        let a = sl
            .look(&rgb, 640, 480, [300.0, 200.0, 340.0, 240.0], Category::Toilet)
            .unwrap();
        let size = *seen.lock().unwrap();
        (a.look, size)
    }

    #[test]
    fn answers_follow_the_matched_score() {
        // COCO 61 is a toilet.
        assert_eq!(look_with(61, 0.8).0, Look::Yes);
        assert_eq!(look_with(61, 0.3).0, Look::Unsure);
        assert_eq!(look_with(61, 0.45).0, Look::Yes);
        assert_eq!(look_with(61, 0.1).0, Look::No);
        // Another class at a high score is a no.
        assert_eq!(look_with(57, 0.9).0, Look::No);
        // The crop is square and at least min_crop_px wide.
        let (_, (w, h)) = look_with(61, 0.8);
        assert_eq!((w, h), (160, 160));
        // Per-target scores replace the shared ones for that target only.
        let mut cfg = SecondLookConfig::default();
        cfg.class_scores.insert("toilet".into(), [0.6, 0.4]);
        assert_eq!(look_with_cfg(61, 0.45, cfg.clone()).0, Look::Unsure);
        assert_eq!(look_with_cfg(61, 0.3, cfg.clone()).0, Look::No);
        assert_eq!(cfg.scores_for(Category::Bed), (0.4, 0.2));
        assert_eq!(cfg.min_unsure_score(), 0.2);
        cfg.class_scores.insert("bed".into(), [0.3, 0.1]);
        assert_eq!(cfg.min_unsure_score(), 0.1);
        cfg.validate().unwrap();
        cfg.class_scores.insert("bed".into(), [0.1, 0.3]);
        assert!(cfg.validate().is_err(), "unsure above yes");
        cfg.class_scores.clear();
        cfg.class_scores.insert("bedd".into(), [0.3, 0.1]);
        assert!(cfg.validate().is_err(), "no such category");
    }

    #[test]
    fn crops_stay_inside_the_frame_and_bad_boxes_are_a_no() {
        let sl = SecondLook::with_model(
            Box::new(Fixed {
                class_id: 61,
                score: 0.9,
                frac: [0.0, 0.0, 1.0, 1.0],
                seen: Default::default(),
            }),
            SecondLookConfig::default(),
        );
        let c = sl.crop_rect([620.0, 460.0, 640.0, 480.0], 640, 480).unwrap();
        assert!(
            c[2] <= 640 && c[3] <= 480 && c[2] - c[0] == 160 && c[3] - c[1] == 160,
            "{c:?}"
        );
        let big = sl.crop_rect([0.0, 0.0, 640.0, 480.0], 640, 480).unwrap();
        assert_eq!(big, [80, 0, 560, 480]);
        assert!(sl.crop_rect([f32::NAN, 0.0, 1.0, 1.0], 640, 480).is_none());
        assert!(sl.crop_rect([5.0, 5.0, 5.0, 9.0], 640, 480).is_none());
        let mut sl = sl;
        let rgb = vec![0u8; 640 * 480 * 3];
        let a = sl
            .look(&rgb, 640, 480, [f32::INFINITY, 0.0, 1.0, 1.0], Category::Bed)
            .unwrap();
        assert_eq!(a.look, Look::No);
        assert!(sl
            .look(&rgb[..10], 640, 480, [0.0, 0.0, 9.0, 9.0], Category::Bed)
            .is_err());
    }

    #[test]
    fn config_is_checked() {
        let bad = SecondLookConfig {
            unsure_score: 0.8,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
        assert!(SecondLookConfig::default().validate().is_ok());
    }
}
