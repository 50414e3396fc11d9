//! Top-down trajectory pictures for a sample of successes and of each failure class.
//!
//! Drawn from the stored ground-truth trajectory on a plain canvas scaled to the path (start
//! green, end red, path blue); a world that can render its own top-down map can be plugged in
//! through [`TopDown`].

use super::failure::FailureClass;
use super::font::draw_text;
use super::line::EpisodeLine;
use image::{Rgb, RgbImage};
use imageproc::drawing::draw_line_segment_mut;
use std::path::{Path, PathBuf};
use trihelper_runtime::config::EvalConfig;

/// Something that can draw a top-down map of an episode's scene with a trajectory on it.
pub trait TopDown {
    fn draw(&mut self, line: &EpisodeLine) -> Option<RgbImage>;
}

/// The plain fallback: the path alone.
pub struct PlainTopDown;

const SIDE: u32 = 400;
const MARGIN: f32 = 20.0;

impl TopDown for PlainTopDown {
    fn draw(&mut self, line: &EpisodeLine) -> Option<RgbImage> {
        let t = &line.trajectory;
        if t.is_empty() {
            return None;
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for p in t.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
            x0 = x0.min(p[0]);
            y0 = y0.min(p[1]);
            x1 = x1.max(p[0]);
            y1 = y1.max(p[1]);
        }
        if x0 > x1 {
            return None;
        }
        let span = (x1 - x0).max(y1 - y0).max(1.0);
        let scale = (SIDE as f32 - 2.0 * MARGIN) / span;
        let to_px = |p: [f32; 2]| {
            let x = MARGIN + (p[0] - x0) * scale;
            let y = SIDE as f32 - MARGIN - (p[1] - y0) * scale;
            (x, y)
        };
        let mut img = RgbImage::from_pixel(SIDE, SIDE, Rgb([250, 250, 245]));
        // One-metre grid.
        let grey = Rgb([225, 225, 225]);
        let mut g = 0.0;
        while g <= span + 1.0 {
            let (gx, _) = to_px([x0 + g, y0]);
            let (_, gy) = to_px([x0, y0 + g]);
            let edge = (SIDE - 1) as f32;
            draw_line_segment_mut(&mut img, (gx, 0.0), (gx, edge), grey);
            draw_line_segment_mut(&mut img, (0.0, gy), (edge, gy), grey);
            g += 1.0;
        }
        for w in t.windows(2) {
            let (a, b) = (to_px(w[0]), to_px(w[1]));
            if [a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
                thick_segment(&mut img, a, b, Rgb([40, 80, 200]));
            }
        }
        dot(&mut img, to_px(t[0]).0, to_px(t[0]).1, 5, Rgb([30, 160, 60]));
        let e = to_px(t[t.len() - 1]);
        dot(&mut img, e.0, e.1, 5, Rgb([200, 40, 40]));
        let label = format!("{} {} {}", line.failure.name(), line.category, line.steps);
        draw_text(&mut img, 6, 6, &label, 2, Rgb([20, 20, 20]));
        Some(img)
    }
}

/// A 3-pixel-wide segment: the line and its four one-pixel shifts, i.e. a radius-1 [`dot`]
/// swept from `a` to `b`.
fn thick_segment(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), c: Rgb<u8>) {
    for (dx, dy) in [(0.0, 0.0), (-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)] {
        draw_line_segment_mut(img, (a.0 + dx, a.1 + dy), (b.0 + dx, b.1 + dy), c);
    }
}

fn dot(img: &mut RgbImage, x: f32, y: f32, r: i32, c: Rgb<u8>) {
    for dy in -r..=r {
        for dx in -r..=r {
            if dx * dx + dy * dy <= r * r {
                let (px, py) = (x as i32 + dx, y as i32 + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, c);
                }
            }
        }
    }
}

/// Draws up to `success_pictures` successes and `failure_pictures` per failure class into
/// `dir` as `<class>_<index>.png`; returns the files written.
pub fn draw_samples(
    lines: &[EpisodeLine],
    cfg: &EvalConfig,
    dir: &Path,
    top: &mut dyn TopDown,
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut sorted: Vec<&EpisodeLine> = lines.iter().collect();
    sorted.sort_by_key(|l| l.index);
    let mut out = Vec::new();
    for class in FailureClass::ALL {
        let k = if class == FailureClass::Success {
            cfg.success_pictures
        } else {
            cfg.failure_pictures
        };
        for l in sorted.iter().filter(|l| l.failure == class).take(k) {
            if let Some(img) = top.draw(l) {
                let p = dir.join(format!("{}_{:04}.png", class.name(), l.index));
                img.save(&p).map_err(std::io::Error::other)?;
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// The embedded world's own top-down map (rooms, objects, goal viewpoints) under the path.
/// The world is rebuilt lazily from its config on the first picture.
pub struct WorldTopDown {
    cfg: th_world::WorldConfig,
    world: Option<th_world::EmbeddedWorld>,
    failed: bool,
}

impl WorldTopDown {
    pub fn new(cfg: th_world::WorldConfig) -> WorldTopDown {
        WorldTopDown {
            cfg,
            world: None,
            failed: false,
        }
    }
}

impl TopDown for WorldTopDown {
    fn draw(&mut self, line: &EpisodeLine) -> Option<RgbImage> {
        if self.world.is_none() && !self.failed {
            match th_world::EmbeddedWorld::new(&self.cfg) {
                Ok(w) => self.world = Some(w),
                Err(e) => {
                    tracing::warn!(error = %e, "cannot rebuild the world for pictures; drawing plain paths");
                    self.failed = true;
                }
            }
        }
        let Some(w) = self.world.as_ref() else {
            return PlainTopDown.draw(line);
        };
        let Some(b) = w.bundle_for(line.index) else {
            return PlainTopDown.draw(line);
        };
        let mut img = th_world::topdown::render_topdown(
            &b.scene,
            &b.grid,
            w.episode_spec(line.index),
            &line.trajectory,
        );
        let label = format!("{} {} {}", line.failure.name(), line.category, line.steps);
        draw_text(&mut img, 4, 4, &label, 2, Rgb([20, 20, 20]));
        Some(img)
    }
}
