//! [`SimulatedDetector`]: a named sensor model that turns the world's ground-truth instance masks
//! into what an imperfect semantic-segmentation detector would output.

use crate::coco_assemble::grow_box;
use crate::error::PerceptionError;
use crate::seeding::{hash_words, purpose, splitmix64, unit_from_hash};
use crate::segmenter::Segmenter;
use crate::sim_config::SimulatedDetectorConfig;
use crate::sim_instances::{InstanceStats, InstanceTable};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use th_types::{
    Category, Detection, GtFrame, ObjectClass, Observation, Segmentation, MAX_DETECTIONS, NO_CATEGORY,
    NUM_CATEGORIES,
};

/// Pixel count of the reference frame that `min_pixels` is given for (640 x 480).
const REFERENCE_PIXELS: f64 = 640.0 * 480.0;
/// Width of the reference frame that the spurious patch sides are given for.
const REFERENCE_WIDTH: f64 = 640.0;
/// Distances below this are clamped when computing the size prior's expected pixels, metres.
const MIN_PRIOR_DISTANCE_M: f64 = 0.1;

/// Counters of the last segmented frame (for logs and tests; no ground truth leaks into the
/// [`Segmentation`] itself).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Ground-truth instances (nonzero ids) in the frame.
    pub instances: u32,
    /// Instances that were labelled (correctly or not).
    pub labelled: u32,
    /// Labelled instances whose label differs from their ground-truth category.
    pub confused: u32,
    /// Instances with a label candidate that the detector missed (distance, occlusion, size).
    pub missed: u32,
    /// Spurious detections emitted.
    pub spurious: u32,
    /// Instances without any usable depth pixel (distance fell back to `unknown_distance_m`).
    pub unknown_depth_instances: u32,
    /// Instance pixels whose depth was 0, NaN, inf or negative.
    pub invalid_depth_pixels: u64,
    /// Detections dropped because the frame exceeded `MAX_DETECTIONS`.
    pub dropped_over_capacity: u32,
}

/// What the detector decided for one instance in this frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Decision {
    /// Category id, [`NO_CATEGORY`] = not labelled.
    pub label: u8,
    pub confused: bool,
    /// Part of the instance's box the mask may cover (partial masks), x0, y0, x1, y1.
    pub keep: [u16; 4],
    /// The detection being accumulated from the final mask.
    pub det: Detection,
}

/// The simulated detector (a named sensor model over ground truth; see
/// [`SimulatedDetectorConfig`] for the error model and its units).
///
/// Per ground-truth instance and frame: (1) the label is its true category, or a look-alike
/// confusion: sticky (drawn once per episode and instance from the confusion table, shown in a
/// `stickiness` share of frames) or transient (a rare one-frame flicker);
/// (2) it is detected with p = p(d) · occlusion(vf), p(d) logistic in the mean depth d;
/// (3) its mask is cut at the box sides and eroded at its boundary. Then a Poisson number of
/// spurious detections is added. The output has only categories, boxes, scores and pixel
/// counts; instance ids never leave this type.
pub struct SimulatedDetector {
    pub(crate) cfg: SimulatedDetectorConfig,
    /// Confusion probability per (ObjectClass id, Category id).
    confusion: [[f64; NUM_CATEGORIES]; ObjectClass::COUNT],
    size_prior: [f64; ObjectClass::COUNT],
    pub(crate) table: InstanceTable,
    pub(crate) decisions: Vec<Decision>,
    pub(crate) stats: FrameStats,
}

impl SimulatedDetector {
    /// Builds the detector after validating `cfg`.
    pub fn new(cfg: SimulatedDetectorConfig) -> Result<SimulatedDetector, PerceptionError> {
        cfg.validate()?;
        let mut confusion = [[0.0; NUM_CATEGORIES]; ObjectClass::COUNT];
        for (class, row) in &cfg.confusion {
            for (cat, &p) in row {
                confusion[*class as usize][cat.id() as usize] = p;
            }
        }
        let mut size_prior = [cfg.default_size_prior_m2; ObjectClass::COUNT];
        for (class, &a) in &cfg.size_prior_m2 {
            size_prior[*class as usize] = a;
        }
        Ok(SimulatedDetector {
            cfg,
            confusion,
            size_prior,
            table: InstanceTable::new(),
            decisions: Vec::with_capacity(256),
            stats: FrameStats::default(),
        })
    }

    pub fn config(&self) -> &SimulatedDetectorConfig {
        &self.cfg
    }

    /// Counters of the last frame.
    pub fn last_stats(&self) -> FrameStats {
        self.stats
    }

    /// `min_pixels` scaled to a frame of `n` pixels (at least 1).
    pub(crate) fn min_pixels_for(&self, n: usize) -> u32 {
        ((self.cfg.min_pixels as f64 * n as f64 / REFERENCE_PIXELS).ceil() as u32).max(1)
    }

    /// Spurious patch sides scaled to a frame of width `w`, pixels (min, max).
    pub(crate) fn patch_sides_for(&self, w: usize) -> (usize, usize) {
        let s = w as f64 / REFERENCE_WIDTH;
        let lo = ((self.cfg.spurious_min_side_px as f64 * s).round() as usize).max(1);
        let hi = ((self.cfg.spurious_max_side_px as f64 * s).round() as usize).max(lo);
        (lo, hi)
    }

    /// The confusion target for a draw `u` in [0, 1) (cumulative over the class's table row),
    /// `None` when `u` falls past the row's total.
    fn pick_confusion(&self, class: ObjectClass, u: f64) -> Option<Category> {
        let mut cum = 0.0;
        for (c, &p) in self.confusion[class as usize].iter().enumerate() {
            cum += p;
            if p > 0.0 && u < cum {
                return Category::from_id(c as u8);
            }
        }
        None
    }

    /// This frame's label for an instance: its sticky confusion (shown with probability
    /// `stickiness`), else a transient confusion (probability scaled by
    /// `transient_confusion_scale`), else its true category.
    fn pick_label(
        &self,
        class: ObjectClass,
        u_sticky: f64,
        u_show: f64,
        u_transient: f64,
    ) -> Option<Category> {
        let c = &self.cfg;
        match self.pick_confusion(class, u_sticky) {
            Some(target) if u_show < c.stickiness => Some(target),
            Some(_) => class.category(),
            None => {
                let t = c.transient_confusion_scale;
                // u/t < cum  ⇔  u < t·cum: the row's probabilities scaled by t.
                let transient = if t > 0.0 {
                    self.pick_confusion(class, u_transient / t)
                } else {
                    None
                };
                transient.or(class.category())
            }
        }
    }

    /// Visible fraction of an instance: visible pixels over the size prior's expected pixels.
    fn visible_fraction(&self, s: &InstanceStats, class: ObjectClass, d: f64, focal_px: f64) -> f64 {
        let d = d.max(MIN_PRIOR_DISTANCE_M);
        let expected = self.size_prior[class as usize] * (focal_px / d).powi(2);
        if expected.is_finite() && expected > 0.0 {
            s.pixels as f64 / expected
        } else {
            1.0 // Unusable camera intrinsics: no occlusion evidence.
        }
    }

    /// Decides label, detection and mask cut for every instance of the frame.
    fn decide(&mut self, obs: &Observation, n: usize) {
        self.decisions.clear();
        let min_px = self.min_pixels_for(n);
        let focal = obs.camera.focal_px() as f64;
        let c = &self.cfg;
        for s in &self.table.stats {
            let class = ObjectClass::from_id(s.class);
            let mut dec = Decision {
                label: NO_CATEGORY,
                confused: false,
                keep: s.bbox,
                det: Detection {
                    bbox: [u16::MAX, u16::MAX, 0, 0],
                    ..Detection::default()
                },
            };
            let depth = s.mean_depth();
            if depth.is_none() {
                self.stats.unknown_depth_instances += 1;
            }
            if !c.error_model {
                if let Some(cat) = class.category() {
                    dec.label = cat.id();
                    dec.det.score = 1.0;
                }
                self.decisions.push(dec);
                continue;
            }
            let key = [
                c.seed,
                obs.episode,
                obs.step as u64,
                s.id as u64,
                purpose::INSTANCE_FRAME,
            ];
            let mut rng = ChaCha8Rng::seed_from_u64(hash_words(&key));
            // Fixed draw order, whatever the branch: the outcome depends only on the key.
            let (u_show, u_transient, u_detect): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
            let cuts: [f64; 4] = [rng.gen(), rng.gen(), rng.gen(), rng.gen()];
            let (z1, z2): (f64, f64) = (rng.gen(), rng.gen());
            let sticky = [
                c.seed,
                obs.episode,
                s.id as u64,
                s.class as u64,
                purpose::STICKY_CONFUSION,
            ];
            let u_sticky = unit_from_hash(hash_words(&sticky));
            let Some(label) = self.pick_label(class, u_sticky, u_show, u_transient) else {
                self.decisions.push(dec);
                continue;
            };
            let d = depth.unwrap_or(c.unknown_distance_m);
            let vf = self.visible_fraction(s, class, d, focal);
            // Detection probability: p = p(d) · occlusion(vf), p(d) = p_max / (1 + exp((d - d50)/width)).
            let p = c.p_distance_of(Some(class), Some(d)) * c.occlusion_factor(vf);
            if s.pixels < min_px || u_detect >= p {
                self.stats.missed += 1;
                self.decisions.push(dec);
                continue;
            }
            let confused = class.category() != Some(label);
            let [x0, y0, x1, y1] = s.bbox.map(|v| v as f64);
            let (bw, bh) = (x1 - x0, y1 - y0);
            let cut = |u: f64, extent: f64| (u * c.mask_side_cut_max * extent).floor();
            dec.keep = [
                (x0 + cut(cuts[0], bw)) as u16,
                (y0 + cut(cuts[1], bh)) as u16,
                (x1 - cut(cuts[2], bw)) as u16,
                (y1 - cut(cuts[3], bh)) as u16,
            ];
            let mean = if confused {
                c.score_confused_mean
            } else {
                c.score_true_mean
            };
            dec.det.score = score(mean, c.score_std, c.score_min, z1, z2);
            dec.label = label.id();
            dec.confused = confused;
            self.decisions.push(dec);
        }
        self.limit_to_capacity();
    }

    /// Keeps at most `MAX_DETECTIONS` labelled instances (the largest ones).
    fn limit_to_capacity(&mut self) {
        let labelled = self.decisions.iter().filter(|d| d.label != NO_CATEGORY).count();
        if labelled <= MAX_DETECTIONS {
            return;
        }
        let mut idx: Vec<usize> = (0..self.decisions.len())
            .filter(|&i| self.decisions[i].label != NO_CATEGORY)
            .collect();
        idx.sort_by_key(|&i| std::cmp::Reverse(self.table.stats[i].pixels));
        for &i in &idx[MAX_DETECTIONS..] {
            self.decisions[i].label = NO_CATEGORY;
            self.stats.dropped_over_capacity += 1;
        }
    }

    /// Writes the labelled instances' (partial) masks into `out` and accumulates their detections.
    fn paint(&mut self, gt: &GtFrame, obs: &Observation, w: usize, h: usize, out: &mut Segmentation) {
        let drop = if self.cfg.error_model {
            self.cfg.mask_boundary_drop
        } else {
            0.0
        };
        // Boundary pixels are dropped when hash < threshold (u64 scale).
        let threshold = (drop * u64::MAX as f64) as u64;
        let frame_key = hash_words(&[self.cfg.seed, obs.episode, obs.step as u64, purpose::BOUNDARY]);
        let inst = &gt.instance[..w * h];
        for y in 0..h {
            let row = y * w;
            let mut x = 0;
            while x < w {
                let id = inst[row + x];
                let mut end = x + 1;
                while end < w && inst[row + end] == id {
                    end += 1;
                }
                let (start, run_end) = (x, end);
                x = end;
                if id == 0 {
                    continue;
                }
                let Some(k) = self.table.index_of(id) else {
                    continue;
                };
                let dec = &mut self.decisions[k];
                if dec.label == NO_CATEGORY || (y as u16) < dec.keep[1] || (y as u16) >= dec.keep[3] {
                    continue;
                }
                let lo = start.max(dec.keep[0] as usize);
                let hi = run_end.min(dec.keep[2] as usize);
                for px in lo..hi {
                    let i = row + px;
                    if threshold > 0 {
                        let boundary = px == start
                            || px + 1 == run_end
                            || y == 0
                            || y + 1 == h
                            || inst[i - w] != id
                            || inst[i + w] != id;
                        if boundary && splitmix64(frame_key ^ i as u64) < threshold {
                            continue;
                        }
                    }
                    out.category[i] = dec.label;
                    grow_box(&mut dec.det, px, y);
                }
            }
        }
        for dec in &mut self.decisions {
            if dec.label == NO_CATEGORY || dec.det.pixels == 0 {
                continue;
            }
            dec.det.category = dec.label;
            self.stats.labelled += 1;
            self.stats.confused += dec.confused as u32;
            // Capacity was enforced in `decide`, so this cannot fail; count it if it ever does.
            if out.push(dec.det).is_err() {
                self.stats.dropped_over_capacity += 1;
            }
        }
    }

    fn check_inputs(&self, obs: &Observation, gt: &GtFrame) -> Result<(usize, usize), PerceptionError> {
        let (w, h) = (obs.width(), obs.height());
        th_types::observation::check_image_size(w, h)?;
        let (gw, gh) = (gt.width as usize, gt.height as usize);
        if gw != w || gh != h {
            return Err(PerceptionError::SizeMismatch {
                obs_width: w,
                obs_height: h,
                gt_width: gw,
                gt_height: gh,
            });
        }
        if self.cfg.check_frame_ids && (gt.episode != obs.episode || gt.step != obs.step) {
            return Err(PerceptionError::FrameMismatch {
                obs_episode: obs.episode,
                obs_step: obs.step,
                gt_episode: gt.episode,
                gt_step: gt.step,
            });
        }
        Ok((w, h))
    }
}

/// A detection score: clamp(mean + std · z, min, 1), z standard normal by Box–Muller from two
/// uniforms in [0, 1).
pub(crate) fn score(mean: f64, std: f64, min: f64, u1: f64, u2: f64) -> f32 {
    let z = (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
    (mean + std * z).clamp(min, 1.0) as f32
}

impl Segmenter for SimulatedDetector {
    fn name(&self) -> &'static str {
        "simulated"
    }

    fn needs_ground_truth(&self) -> bool {
        true
    }

    fn segment(
        &mut self,
        obs: &Observation,
        gt: Option<&GtFrame>,
        out: &mut Segmentation,
    ) -> Result<(), PerceptionError> {
        let gt = gt.ok_or(PerceptionError::MissingGroundTruth)?;
        let (w, h) = self.check_inputs(obs, gt)?;
        let n = w * h;
        self.stats = FrameStats::default();
        out.clear(w, h);
        out.episode = obs.episode;
        out.step = obs.step;
        self.table
            .gather(&gt.instance[..n], &gt.class[..n], &obs.depth[..n], w, h);
        self.stats.instances = self.table.stats.len() as u32;
        self.stats.invalid_depth_pixels = self.table.invalid_depth_pixels;
        self.decide(obs, n);
        self.paint(gt, obs, w, h, out);
        if self.cfg.error_model {
            self.add_spurious(gt, obs, w, h, out);
        }
        Ok(())
    }
}
