//! The failure breakdown per method as a PNG: one stacked bar per method, its height the share
//! of failed episodes, split by class and, within each class, by what the analysis found
//! (docs/eval.md "Failure analysis").

use super::analysis::{StopTarget, TIGHT_CLEARANCE_M};
use super::font::{draw_text, text_width};
use super::summary::Summary;
use image::{Rgb, RgbImage};
use std::path::Path;

const BAR_W: u32 = 60;
const GAP: u32 = 34;
const PLOT_H: u32 = 320;
const TOP: u32 = 50;
const BOTTOM: u32 = 40;
const LEFT: u32 = 50;
const LEGEND_W: u32 = 330;

/// One segment of a bar: label, colour and share of all episodes.
struct Segment {
    label: &'static str,
    colour: Rgb<u8>,
    share: f64,
}

fn segments(s: &Summary) -> Vec<Segment> {
    let n = s.episodes.max(1) as f64;
    let fa = &s.failure_analysis;
    let det = |t: StopTarget| fa.stopped_at(t) as f64 / n;
    let det_unknown = fa.detection.stopped_at.get("unknown").copied().unwrap_or(0) as f64 / n;
    let tight = fa.collision.tight as f64 / n;
    vec![
        Segment {
            label: "COLLISION: TIGHT SPOT",
            colour: Rgb([150, 40, 40]),
            share: tight,
        },
        Segment {
            label: "COLLISION: OTHER",
            colour: Rgb([220, 110, 100]),
            share: (s.failures.collision - tight).max(0.0),
        },
        Segment {
            label: "EXPLORATION",
            colour: Rgb([90, 140, 200]),
            share: s.failures.exploration,
        },
        Segment {
            label: "DETECTION AT GOAL CLASS",
            colour: Rgb([60, 150, 80]),
            share: det(StopTarget::GoalObject),
        },
        Segment {
            label: "DETECTION AT LOOK-ALIKE",
            colour: Rgb([230, 170, 40]),
            share: det(StopTarget::LookAlike),
        },
        Segment {
            label: "DETECTION AT OTHER OBJECT",
            colour: Rgb([240, 210, 120]),
            share: det(StopTarget::OtherObject),
        },
        Segment {
            label: "DETECTION AT NOTHING",
            colour: Rgb([170, 120, 190]),
            share: det(StopTarget::Nothing) + det_unknown,
        },
        Segment {
            label: "RUNTIME ERROR",
            colour: Rgb([90, 90, 90]),
            share: s.failures.error,
        },
    ]
}

/// Draws the chart for `rows` (one bar per method).
pub fn breakdown_chart(rows: &[&Summary]) -> RgbImage {
    let n = rows.len().max(1) as u32;
    let max_share = rows
        .iter()
        .map(|r| segments(r).iter().map(|s| s.share).sum::<f64>())
        .fold(0.0f64, f64::max);
    // The axis top: the next 10 % above the tallest bar (at least 10 %).
    let top = ((max_share * 10.0).ceil() / 10.0).clamp(0.1, 1.0);
    let title = format!(
        "FAILURES BY CAUSE, % OF ALL {} EPISODES",
        rows.first().map_or(0, |r| r.episodes)
    );
    let plot_w = n * (BAR_W + GAP) + GAP;
    let w = (LEFT + plot_w + LEGEND_W).max(LEFT + text_width(&title, 2) + GAP);
    let h = TOP + PLOT_H + BOTTOM;
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let black = Rgb([20, 20, 20]);
    let grey = Rgb([215, 215, 215]);
    for k in 0..=5 {
        let y = TOP + PLOT_H - PLOT_H * k / 5;
        for x in LEFT..LEFT + plot_w {
            img.put_pixel(x, y, if k == 0 { black } else { grey });
        }
        let label = format!("{:.0}", top * 100.0 * k as f64 / 5.0);
        draw_text(&mut img, 4, y as i64 - 3, &label, 1, black);
    }
    draw_text(&mut img, LEFT as i64, 14, &title, 2, black);
    let px = |share: f64| ((share / top).clamp(0.0, 1.0) * PLOT_H as f64).round() as u32;
    for (i, r) in rows.iter().enumerate() {
        let x0 = LEFT + GAP + i as u32 * (BAR_W + GAP);
        let mut base = 0.0;
        for seg in segments(r) {
            let (y_lo, y_hi) = (px(base), px(base + seg.share));
            for y in TOP + PLOT_H - y_hi..TOP + PLOT_H - y_lo {
                for x in x0..x0 + BAR_W {
                    img.put_pixel(x, y, seg.colour);
                }
            }
            base += seg.share;
        }
        let total = format!("{:.1}", base * 100.0);
        let ty = (TOP + PLOT_H - px(base)).saturating_sub(12) as i64;
        let tx = (x0 + BAR_W / 2) as i64 - text_width(&total, 1) as i64 / 2;
        draw_text(&mut img, tx, ty, &total, 1, black);
        let label: String = r.method.chars().take(11).collect();
        let lx = (x0 + BAR_W / 2) as i64 - text_width(&label, 1) as i64 / 2;
        draw_text(&mut img, lx, (TOP + PLOT_H + 10) as i64, &label, 1, black);
    }
    // Legend, top segment first (as stacked).
    let lx = LEFT + plot_w + 16;
    let segs = rows.first().map(|r| segments(r)).unwrap_or_default();
    for (k, seg) in segs.iter().rev().enumerate() {
        let y = TOP + 10 + k as u32 * 22;
        for yy in y..y + 12 {
            for xx in lx..lx + 16 {
                img.put_pixel(xx, yy, seg.colour);
            }
        }
        draw_text(&mut img, (lx + 24) as i64, y as i64 + 2, seg.label, 1, black);
    }
    let note = format!("TIGHT SPOT: CLEARANCE UNDER {TIGHT_CLEARANCE_M} M");
    let ny = TOP + 10 + segs.len() as u32 * 22 + 8;
    draw_text(&mut img, lx as i64, ny as i64, &note, 1, black);
    img
}

/// Writes the chart to `path`.
pub fn write_breakdown_chart(rows: &[&Summary], path: &Path) -> Result<(), image::ImageError> {
    breakdown_chart(rows).save(path)
}
