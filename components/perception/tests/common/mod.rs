//! Synthetic ground-truth fixtures: rectangles of instances at given depths on a background.
#![allow(dead_code)]

use th_perception::SimulatedDetectorConfig;
use th_types::{GtFrame, ObjectClass, Observation, Segmentation, NO_CATEGORY};

/// One instance drawn as an axis-aligned rectangle at a constant depth.
#[derive(Debug, Clone, Copy)]
pub struct Rect {
    pub id: u16,
    pub class: ObjectClass,
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
    pub depth: f32,
}

impl Rect {
    pub fn new(id: u16, class: ObjectClass, x0: usize, y0: usize, w: usize, h: usize, depth: f32) -> Rect {
        Rect {
            id,
            class,
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
            depth,
        }
    }

    pub fn pixels(&self) -> usize {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

/// A reusable observation + ground-truth pair.
pub struct Fixture {
    pub obs: Box<Observation>,
    pub gt: Box<GtFrame>,
    pub seg: Box<Segmentation>,
}

impl Fixture {
    pub fn new(w: usize, h: usize) -> Fixture {
        let mut obs = Observation::new_boxed();
        obs.camera = th_types::CameraIntrinsics::default();
        obs.set_size(w, h).expect("fixture size within capacity");
        let mut gt = GtFrame::new_boxed();
        gt.width = w as u32;
        gt.height = h as u32;
        Fixture {
            obs,
            gt,
            seg: Segmentation::new_boxed(),
        }
    }

    /// Redraws the frame: `background` class (instance 0) at `bg_depth`, then the rectangles.
    pub fn draw(&mut self, episode: u64, step: u32, background: ObjectClass, bg_depth: f32, rects: &[Rect]) {
        let (w, h) = (self.obs.width(), self.obs.height());
        self.obs.episode = episode;
        self.obs.step = step;
        self.gt.episode = episode;
        self.gt.step = step;
        self.gt.instance[..w * h].fill(0);
        self.gt.class[..w * h].fill(background as u8);
        self.obs.depth[..w * h].fill(bg_depth);
        for r in rects {
            for y in r.y0..r.y1.min(h) {
                for x in r.x0..r.x1.min(w) {
                    let i = y * w + x;
                    self.gt.instance[i] = r.id;
                    self.gt.class[i] = r.class as u8;
                    self.obs.depth[i] = r.depth;
                }
            }
        }
    }

    /// Labels found inside a rectangle: (most frequent label or NO_CATEGORY, labelled pixels).
    pub fn label_in(&self, r: &Rect) -> (u8, usize) {
        let w = self.obs.width();
        let mut counts = [0usize; 256];
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                counts[self.seg.category[y * w + x] as usize] += 1;
            }
        }
        counts[NO_CATEGORY as usize] = 0;
        let (best, n) = counts
            .iter()
            .enumerate()
            .max_by_key(|(_, n)| **n)
            .map(|(i, n)| (i, *n))
            .unwrap_or((0, 0));
        if n == 0 {
            (NO_CATEGORY, 0)
        } else {
            (best as u8, n)
        }
    }
}

/// A config with every error source off except what the test turns on.
pub fn quiet_config() -> SimulatedDetectorConfig {
    SimulatedDetectorConfig {
        occlusion_enabled: false,
        confusion: Default::default(),
        mask_side_cut_max: 0.0,
        mask_boundary_drop: 0.0,
        spurious_rate: 0.0,
        min_pixels: 0,
        p_max: 1.0,
        d50_m: 1000.0,
        ..SimulatedDetectorConfig::default()
    }
}

/// `k`-sigma binomial tolerance for a rate estimated from `n` trials with true rate `p`.
pub fn binomial_tol(p: f64, n: usize, k: f64) -> f64 {
    k * (p * (1.0 - p) / n as f64).sqrt() + 1e-9
}
