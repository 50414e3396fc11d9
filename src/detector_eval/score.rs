//! Scoring a detector's boxes against the world's ground truth, frame by frame.
//!
//! A frame is positive for a category when it shows at least [`POSITIVE_PIXELS`] of it (at
//! 640x480; armchair counts as chair). A detection of category `c` matches when its box
//! overlaps an instance box of `c`, or the box of all of `c`'s pixels, with IoU ≥ [`MATCH_IOU`].
//! Recall is over positive frames; precision over detections; false positives per frame count
//! detections of `c` in frames with no pixel of `c`.

use serde::Serialize;
use std::collections::BTreeMap;
use th_perception::depth_cut::{depth_band, DepthCut};
use th_perception::detector::decode::iou;
use th_perception::{coco_to_category, CocoBox};
use th_types::{Category, ObjectClass};
use th_world::render::Frame;

/// Pixels of a category that make a frame positive for it (at 640x480, scaled by frame size).
pub const POSITIVE_PIXELS: usize = 1500;
/// Box IoU of a hit.
pub const MATCH_IOU: f32 = 0.3;
/// Instances with fewer visible pixels are not scored (too small to matter or to match).
pub const MIN_INSTANCE_PIXELS: usize = 50;

/// One visible instance of a frame.
#[derive(Debug, Clone, Serialize)]
pub struct InstanceTruth {
    pub id: u16,
    pub class: ObjectClass,
    pub pixels: usize,
    /// x0, y0, x1, y1 (x1, y1 exclusive).
    pub bbox: [f32; 4],
    /// Median depth of its pixels, metres (`None`: no valid depth).
    pub distance_m: Option<f32>,
}

/// Ground truth of one frame, per instance and per category.
#[derive(Debug, Clone, Default)]
pub struct FrameTruth {
    pub instances: Vec<InstanceTruth>,
    pub category_pixels: BTreeMap<Category, usize>,
    pub category_box: BTreeMap<Category, [f32; 4]>,
    pub positive_pixels: usize,
}

impl FrameTruth {
    pub fn from_frame(f: &Frame) -> FrameTruth {
        let w = f.width as usize;
        let mut per: BTreeMap<u16, (ObjectClass, usize, [f32; 4], Vec<f32>)> = BTreeMap::new();
        let mut t = FrameTruth {
            positive_pixels: POSITIVE_PIXELS * f.depth.len() / (640 * 480),
            ..FrameTruth::default()
        };
        let grow = |b: &mut [f32; 4], x: f32, y: f32| {
            b[0] = b[0].min(x);
            b[1] = b[1].min(y);
            b[2] = b[2].max(x + 1.0);
            b[3] = b[3].max(y + 1.0);
        };
        let empty = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
        for (i, (&id, &cls)) in f.instance.iter().zip(&f.class).enumerate() {
            let class = ObjectClass::from_id(cls);
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            if let Some(c) = class.category() {
                *t.category_pixels.entry(c).or_default() += 1;
                grow(t.category_box.entry(c).or_insert(empty), x, y);
            }
            if id == 0 || class.category().is_none() {
                continue;
            }
            let e = per.entry(id).or_insert((class, 0, empty, Vec::new()));
            e.1 += 1;
            grow(&mut e.2, x, y);
            let d = f.depth[i];
            if d.is_finite() && d > 0.0 && e.3.len() < 4096 {
                e.3.push(d);
            }
        }
        for (id, (class, pixels, bbox, mut depths)) in per {
            if pixels < MIN_INSTANCE_PIXELS {
                continue;
            }
            let distance_m = (!depths.is_empty()).then(|| {
                let k = depths.len() / 2;
                *depths.select_nth_unstable_by(k, f32::total_cmp).1
            });
            t.instances.push(InstanceTruth {
                id,
                class,
                pixels,
                bbox,
                distance_m,
            });
        }
        t
    }

    fn pixels(&self, c: Category) -> usize {
        self.category_pixels.get(&c).copied().unwrap_or(0)
    }

    /// The instance of category `c` that `b` matches best (IoU ≥ [`MATCH_IOU`]).
    fn matched_instance(&self, c: Category, b: &[f32; 4]) -> Option<(usize, f32)> {
        self.instances
            .iter()
            .enumerate()
            .filter(|(_, i)| i.class.category() == Some(c))
            .map(|(k, i)| (k, iou(&i.bbox, b)))
            .filter(|&(_, v)| v >= MATCH_IOU)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn matches(&self, c: Category, b: &[f32; 4]) -> bool {
        self.matched_instance(c, b).is_some()
            || self
                .category_box
                .get(&c)
                .is_some_and(|cb| iou(cb, b) >= MATCH_IOU)
    }
}

/// Counters of one category at one threshold.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CategoryTally {
    pub positive_frames: usize,
    pub hit_frames: usize,
    pub detections: usize,
    pub true_detections: usize,
    pub false_positive_frames_detections: usize,
}

/// Everything counted over the frames at one score threshold.
#[derive(Debug, Clone, Default)]
pub struct Tally {
    pub threshold: f32,
    pub frames: usize,
    pub per: BTreeMap<Category, CategoryTally>,
}

impl Tally {
    pub fn new(threshold: f32) -> Tally {
        Tally {
            threshold,
            ..Tally::default()
        }
    }

    /// Counts one frame's detections (all scores; those below the threshold are ignored).
    pub fn add(&mut self, truth: &FrameTruth, dets: &[CocoBox]) {
        self.frames += 1;
        for &c in &Category::GOALS {
            let e = self.per.entry(c).or_default();
            let mine = || {
                dets.iter()
                    .filter(|d| d.score >= self.threshold && coco_to_category(d.class_id) == Some(c))
            };
            if truth.pixels(c) >= truth.positive_pixels {
                e.positive_frames += 1;
                if mine().any(|d| truth.matches(c, &d.bbox)) {
                    e.hit_frames += 1;
                }
            }
            for d in mine() {
                e.detections += 1;
                if truth.matches(c, &d.bbox) {
                    e.true_detections += 1;
                }
                if truth.pixels(c) == 0 {
                    e.false_positive_frames_detections += 1;
                }
            }
        }
    }

    pub fn recall(&self, c: Category) -> Option<f64> {
        let e = self.per.get(&c)?;
        (e.positive_frames > 0).then(|| e.hit_frames as f64 / e.positive_frames as f64)
    }

    pub fn precision(&self, c: Category) -> Option<f64> {
        let e = self.per.get(&c)?;
        (e.detections > 0).then(|| e.true_detections as f64 / e.detections as f64)
    }

    pub fn fp_per_frame(&self, c: Category) -> f64 {
        self.per
            .get(&c)
            .map_or(0.0, |e| e.false_positive_frames_detections as f64)
            / self.frames.max(1) as f64
    }
}

/// Mask IoU of the depth cut and of the plain box fill against the matched instance's pixels.
#[derive(Debug, Clone, Default, Serialize)]
pub struct MaskTally {
    pub masks: usize,
    pub depth_cut_iou_sum: f64,
    pub box_fill_iou_sum: f64,
}

impl MaskTally {
    /// Adds every true detection (score ≥ `threshold`) of `dets`.
    pub fn add(
        &mut self,
        truth: &FrameTruth,
        frame: &Frame,
        dets: &[CocoBox],
        cut: &DepthCut,
        threshold: f32,
    ) {
        let w = frame.width as usize;
        let h = frame.height as usize;
        let mut scratch = Vec::new();
        for d in dets.iter().filter(|d| d.score >= threshold) {
            let Some(c) = coco_to_category(d.class_id) else {
                continue;
            };
            let Some((k, _)) = truth.matched_instance(c, &d.bbox) else {
                continue;
            };
            let id = truth.instances[k].id;
            let cl = |v: f32, hi: usize| (v.round().max(0.0) as usize).min(hi);
            let b = [
                cl(d.bbox[0], w),
                cl(d.bbox[1], h),
                cl(d.bbox[2], w),
                cl(d.bbox[3], h),
            ];
            if b[2] <= b[0] || b[3] <= b[1] {
                continue;
            }
            let band = depth_band(cut, &frame.depth, w, b, &mut scratch);
            let (mut inter_cut, mut cut_px, mut inter_box, mut box_px) = (0usize, 0usize, 0usize, 0usize);
            for y in b[1]..b[3] {
                for x in b[0]..b[2] {
                    let i = y * w + x;
                    let obj = frame.instance[i] == id;
                    box_px += 1;
                    inter_box += obj as usize;
                    let keep = band.is_none_or(|(lo, hi)| frame.depth[i] >= lo && frame.depth[i] <= hi);
                    if keep {
                        cut_px += 1;
                        inter_cut += obj as usize;
                    }
                }
            }
            let gt = truth.instances[k].pixels;
            let iou_of = |inter: usize, px: usize| inter as f64 / (px + gt - inter).max(1) as f64;
            self.masks += 1;
            self.depth_cut_iou_sum += iou_of(inter_cut, cut_px);
            self.box_fill_iou_sum += iou_of(inter_box, box_px);
        }
    }

    pub fn mean(&self) -> (f64, f64) {
        let n = self.masks.max(1) as f64;
        (self.depth_cut_iou_sum / n, self.box_fill_iou_sum / n)
    }
}
