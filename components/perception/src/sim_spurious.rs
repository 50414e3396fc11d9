//! Spurious detections (false positives) of the [`SimulatedDetector`]: a Poisson number per
//! frame, each either a whole unlabelled object of another class or a patch of some surface
//! (wall, floor, ...), labelled with a random goal category.

use crate::coco_assemble::grow_box;
use crate::seeding::{hash_words, purpose};
use crate::sim_detector::{score, SimulatedDetector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use th_types::{
    Category, Detection, GtFrame, ObjectClass, Observation, Segmentation, MAX_DETECTIONS, NO_CATEGORY,
    NUM_GOAL_CATEGORIES,
};

/// Most spurious detections one frame can get (keeps a silly rate bounded).
const MAX_SPURIOUS_PER_FRAME: u32 = 16;
/// Tries to find an unlabelled rendered pixel as a patch centre.
const PATCH_CENTRE_TRIES: usize = 16;

/// A Poisson(λ) count by Knuth's product of uniforms (λ is small here).
fn poisson(rng: &mut ChaCha8Rng, lambda: f64) -> u32 {
    if lambda <= 0.0 {
        return 0;
    }
    let limit = (-lambda).exp();
    let mut k = 0;
    let mut p: f64 = rng.gen();
    while p > limit && k < MAX_SPURIOUS_PER_FRAME {
        k += 1;
        p *= rng.gen::<f64>();
    }
    k
}

/// A uniformly random goal category other than `not`.
fn random_goal(rng: &mut ChaCha8Rng, not: Option<Category>) -> Category {
    let excluded = not.filter(|c| c.is_goal());
    let n = NUM_GOAL_CATEGORIES - excluded.is_some() as usize;
    let mut k = rng.gen_range(0..n);
    for c in Category::GOALS {
        if Some(c) == excluded {
            continue;
        }
        if k == 0 {
            return c;
        }
        k -= 1;
    }
    Category::GOALS[0]
}

impl SimulatedDetector {
    /// Adds this frame's spurious detections to `out` (only on pixels still unlabelled).
    pub(crate) fn add_spurious(
        &mut self,
        gt: &GtFrame,
        obs: &Observation,
        w: usize,
        h: usize,
        out: &mut Segmentation,
    ) {
        let c = &self.cfg;
        let key = [c.seed, obs.episode, obs.step as u64, purpose::FRAME];
        let mut rng = ChaCha8Rng::seed_from_u64(hash_words(&key));
        let count = poisson(&mut rng, c.spurious_rate);
        let min_px = self.min_pixels_for(w * h);
        for _ in 0..count {
            if out.num_detections as usize >= MAX_DETECTIONS {
                self.stats.dropped_over_capacity += 1;
                continue;
            }
            let use_object = rng.gen::<f64>() < self.cfg.spurious_object_fraction;
            let (u1, u2): (f64, f64) = (rng.gen(), rng.gen());
            let sc = score(
                self.cfg.score_spurious_mean,
                self.cfg.score_std,
                self.cfg.score_min,
                u1,
                u2,
            );
            let det = if use_object {
                self.spurious_object(gt, w, min_px, &mut rng, out)
                    .or_else(|| spurious_patch(gt, w, h, min_px, self.patch_sides_for(w), &mut rng, out))
            } else {
                spurious_patch(gt, w, h, min_px, self.patch_sides_for(w), &mut rng, out)
            };
            if let Some(mut d) = det {
                d.score = sc;
                if out.push(d).is_ok() {
                    self.stats.spurious += 1;
                }
            }
        }
    }

    /// Relabels a random unlabelled instance (missed, or of a class without a category) with a
    /// goal category other than its own.
    fn spurious_object(
        &self,
        gt: &GtFrame,
        w: usize,
        min_px: u32,
        rng: &mut ChaCha8Rng,
        out: &mut Segmentation,
    ) -> Option<Detection> {
        let candidates = self
            .decisions
            .iter()
            .zip(&self.table.stats)
            .filter(|(d, s)| d.label == NO_CATEGORY && s.pixels >= min_px)
            .count();
        if candidates == 0 {
            return None;
        }
        let pick = rng.gen_range(0..candidates);
        let (_, s) = self
            .decisions
            .iter()
            .zip(&self.table.stats)
            .filter(|(d, s)| d.label == NO_CATEGORY && s.pixels >= min_px)
            .nth(pick)?;
        let label = random_goal(rng, ObjectClass::from_id(s.class).category()).id();
        let mut d = Detection {
            category: label,
            bbox: [u16::MAX, u16::MAX, 0, 0],
            ..Detection::default()
        };
        let [x0, y0, x1, y1] = s.bbox.map(|v| v as usize);
        for y in y0..y1 {
            for x in x0..x1 {
                let i = y * w + x;
                if gt.instance[i] == s.id && out.category[i] == NO_CATEGORY {
                    out.category[i] = label;
                    grow_box(&mut d, x, y);
                }
            }
        }
        (d.pixels >= min_px).then_some(d)
    }
}

/// Labels a random rectangle of rendered, still unlabelled pixels with a random goal category;
/// `None` when no patch of at least `min_px` pixels was found.
fn spurious_patch(
    gt: &GtFrame,
    w: usize,
    h: usize,
    min_px: u32,
    (lo, hi): (usize, usize),
    rng: &mut ChaCha8Rng,
    out: &mut Segmentation,
) -> Option<Detection> {
    let free = |i: usize, out: &Segmentation| gt.class[i] != 0 && out.category[i] == NO_CATEGORY;
    let (pw, ph) = (rng.gen_range(lo..=hi), rng.gen_range(lo..=hi));
    let label = random_goal(rng, None).id();
    let centre = (0..PATCH_CENTRE_TRIES)
        .map(|_| (rng.gen_range(0..w), rng.gen_range(0..h)))
        .find(|&(x, y)| free(y * w + x, out))?;
    let x0 = centre.0.saturating_sub(pw / 2);
    let y0 = centre.1.saturating_sub(ph / 2);
    let (x1, y1) = ((x0 + pw).min(w), (y0 + ph).min(h));
    let eligible: u32 = (y0..y1)
        .map(|y| (x0..x1).filter(|&x| free(y * w + x, out)).count() as u32)
        .sum();
    if eligible < min_px {
        return None;
    }
    let mut d = Detection {
        category: label,
        bbox: [u16::MAX, u16::MAX, 0, 0],
        ..Detection::default()
    };
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * w + x;
            if free(i, out) {
                out.category[i] = label;
                grow_box(&mut d, x, y);
            }
        }
    }
    Some(d)
}
