//! Turning a COCO-style detector's raw output (boxes, scores, optional full-image masks) into a
//! [`Segmentation`], and the [`CocoSegmenter`] that wraps any such model.

use crate::coco::coco_to_category;
use crate::error::PerceptionError;
use crate::segmenter::Segmenter;
use th_types::{Detection, GtFrame, Observation, Segmentation, MAX_DETECTIONS, NO_CATEGORY};

/// One raw detection in COCO-80 label space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CocoBox {
    /// detectron2 contiguous COCO id (0..80), e.g. 56 = chair.
    pub class_id: u16,
    /// Confidence in [0, 1].
    pub score: f32,
    /// Box in pixels, x0, y0, x1, y1 (x1/y1 exclusive); clamped to the image, NaN = empty.
    pub bbox: [f32; 4],
    /// Index of this detection's mask in [`CocoOutput::masks`], `None` = fill the box.
    pub mask: Option<usize>,
}

/// A detector's output for one frame. Buffers are reused across frames (no per-frame allocation
/// once warm).
#[derive(Debug, Clone, Default)]
pub struct CocoOutput {
    pub boxes: Vec<CocoBox>,
    /// Full-image binary masks, one byte per pixel (nonzero = inside), `width * height` bytes each,
    /// concatenated (mask `k` at `k * width * height ..`).
    pub masks: Vec<u8>,
    pub width: usize,
    pub height: usize,
}

impl CocoOutput {
    /// Empties the output for a new `width x height` frame.
    pub fn clear(&mut self, width: usize, height: usize) {
        self.boxes.clear();
        self.masks.clear();
        self.width = width;
        self.height = height;
    }

    /// Appends a full-image mask and returns its index.
    pub fn push_mask(&mut self, mask: &[u8]) -> Result<usize, PerceptionError> {
        let n = self.width * self.height;
        let index = self.num_masks();
        if mask.len() != n {
            return Err(PerceptionError::MaskSize {
                index,
                got: mask.len(),
                expected: n,
                width: self.width,
                height: self.height,
            });
        }
        self.masks.extend_from_slice(mask);
        Ok(index)
    }

    pub fn num_masks(&self) -> usize {
        self.masks
            .len()
            .checked_div(self.width * self.height)
            .unwrap_or(0)
    }
}

/// How box detections become a category map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CocoAssembly {
    /// Detections below this score are dropped (released L3MVN `constants.py`, `arguments.py`: `sem_pred_prob_thr` 0.9).
    pub score_threshold: f32,
    /// Use masks where given; false = always fill the box.
    pub use_masks: bool,
    /// Boxes without a mask keep only their pixels in the object's depth band (`None` = fill).
    pub depth_cut: Option<crate::depth_cut::DepthCut>,
}

/// Writes `coco`'s detections into `out` (cleared first): unmapped classes and scores below the
/// threshold are ignored; higher scores win overlapping pixels; each detection's `pixels` and
/// `bbox` describe the pixels it finally owns (a detection left with none is dropped). Mask
/// pixels outside the detection's box are ignored. Returns the number of detections written.
pub fn coco_to_segmentation(
    coco: &CocoOutput,
    opts: &CocoAssembly,
    out: &mut Segmentation,
) -> Result<usize, PerceptionError> {
    coco_to_segmentation_with_depth(coco, opts, None, out)
}

/// As [`coco_to_segmentation`]; with `opts.depth_cut` and the frame's `depth` (`width * height`
/// metres, 0 = invalid), a box without a mask keeps only the pixels in its object's depth band
/// ([`crate::depth_cut::depth_band`]).
pub fn coco_to_segmentation_with_depth(
    coco: &CocoOutput,
    opts: &CocoAssembly,
    depth: Option<&[f32]>,
    out: &mut Segmentation,
) -> Result<usize, PerceptionError> {
    let (w, h) = (coco.width, coco.height);
    let depth = depth.filter(|d| d.len() >= w * h);
    let mut scratch = Vec::new();
    th_types::observation::check_image_size(w, h)?;
    out.clear(w, h);
    let mut order: Vec<usize> = (0..coco.boxes.len())
        .filter(|&i| {
            let b = &coco.boxes[i];
            b.score.is_finite() && b.score >= opts.score_threshold && coco_to_category(b.class_id).is_some()
        })
        .collect();
    // Highest score paints first and keeps its pixels.
    order.sort_by(|&a, &b| {
        coco.boxes[b]
            .score
            .total_cmp(&coco.boxes[a].score)
            .then(a.cmp(&b))
    });
    let n_masks = coco.num_masks();
    let mut written = 0;
    for i in order {
        if written >= MAX_DETECTIONS {
            tracing::debug!("coco detections over capacity {MAX_DETECTIONS}; lowest scores dropped");
            break;
        }
        let b = &coco.boxes[i];
        let Some(cat) = coco_to_category(b.class_id) else {
            continue;
        };
        let Some([x0, y0, x1, y1]) = clamp_box(&b.bbox, w, h) else {
            continue;
        };
        let mask = match (opts.use_masks, b.mask) {
            (true, Some(k)) if k < n_masks => Some(&coco.masks[k * w * h..(k + 1) * w * h]),
            (true, Some(k)) => {
                return Err(PerceptionError::MissingMask {
                    index: k,
                    masks: n_masks,
                })
            }
            _ => None,
        };
        let band = match (mask, opts.depth_cut, depth) {
            (None, Some(cut), Some(d)) if cut.enabled => {
                crate::depth_cut::depth_band(&cut, d, w, [x0, y0, x1, y1], &mut scratch)
            }
            _ => None,
        };
        let label = cat.id();
        let mut d = Detection {
            category: label,
            score: b.score.clamp(0.0, 1.0),
            bbox: [u16::MAX, u16::MAX, 0, 0],
            ..Detection::default()
        };
        for y in y0..y1 {
            let row = y * w;
            for x in x0..x1 {
                let i = row + x;
                if out.category[i] != NO_CATEGORY || mask.is_some_and(|m| m[i] == 0) {
                    continue;
                }
                if let (Some((lo, hi)), Some(d)) = (band, depth) {
                    if !(lo..=hi).contains(&d[i]) {
                        continue;
                    }
                }
                out.category[i] = label;
                grow_box(&mut d, x, y);
            }
        }
        if d.pixels > 0 {
            out.push(d)?;
            written += 1;
        }
    }
    Ok(written)
}

/// Extends a detection's box and count by one pixel.
pub(crate) fn grow_box(d: &mut Detection, x: usize, y: usize) {
    let (x, y) = (x as u16, y as u16);
    d.bbox[0] = d.bbox[0].min(x);
    d.bbox[1] = d.bbox[1].min(y);
    d.bbox[2] = d.bbox[2].max(x + 1);
    d.bbox[3] = d.bbox[3].max(y + 1);
    d.pixels += 1;
}

/// Rounds a float box to whole pixels inside the image; `None` if empty or not finite.
fn clamp_box(b: &[f32; 4], w: usize, h: usize) -> Option<[usize; 4]> {
    if b.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let cx = |v: f32| v.round().clamp(0.0, w as f32) as usize;
    let cy = |v: f32| v.round().clamp(0.0, h as f32) as usize;
    let (x0, x1, y0, y1) = (cx(b[0]), cx(b[2]), cy(b[1]), cy(b[3]));
    (x1 > x0 && y1 > y0).then_some([x0, y0, x1, y1])
}

/// A neural detector in COCO-80 label space: the shipped [`crate::CocoDetector`], or any other
/// (a Mask R-CNN that gives masks) plugged in with [`crate::build_segmenter_with_model`].
pub trait CocoModel: Send {
    /// Runs on one RGB frame (row-major, 3 bytes per pixel) and writes its raw detections into
    /// `out`, which the caller has cleared to the frame size.
    fn detect(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        out: &mut CocoOutput,
    ) -> Result<(), PerceptionError>;
}

/// [`Segmenter`] over any [`CocoModel`]; needs no ground truth.
pub struct CocoSegmenter {
    model: Box<dyn CocoModel>,
    opts: CocoAssembly,
    scratch: CocoOutput,
}

impl CocoSegmenter {
    pub fn new(model: Box<dyn CocoModel>, opts: CocoAssembly) -> CocoSegmenter {
        CocoSegmenter {
            model,
            opts,
            scratch: CocoOutput::default(),
        }
    }
}

impl Segmenter for CocoSegmenter {
    fn name(&self) -> &'static str {
        "coco"
    }

    fn needs_ground_truth(&self) -> bool {
        false
    }

    fn segment(
        &mut self,
        obs: &Observation,
        _gt: Option<&GtFrame>,
        out: &mut Segmentation,
    ) -> Result<(), PerceptionError> {
        let (w, h) = (obs.width(), obs.height());
        th_types::observation::check_image_size(w, h)?;
        self.scratch.clear(w, h);
        self.model.detect(obs.rgb_slice(), w, h, &mut self.scratch)?;
        coco_to_segmentation_with_depth(&self.scratch, &self.opts, Some(obs.depth_slice()), out)?;
        out.episode = obs.episode;
        out.step = obs.step;
        Ok(())
    }
}
