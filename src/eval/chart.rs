//! The per-category success-rate bar chart (paper Fig. 5) as a PNG.

use super::font::{draw_text, text_width};
use super::summary::Summary;
use image::{Rgb, RgbImage};
use std::path::Path;

const BAR_W: u32 = 70;
const GAP: u32 = 30;
const PLOT_H: u32 = 300;
const TOP: u32 = 50;
const BOTTOM: u32 = 60;
const LEFT: u32 = 50;

/// Draws one bar per goal category (height = SR, label = name and SR %).
pub fn sr_bar_chart(summary: &Summary) -> RgbImage {
    let cats: Vec<(&String, f64)> = summary.per_category.iter().map(|(k, v)| (k, v.sr)).collect();
    let n = cats.len().max(1) as u32;
    let title = format!("SR PER CATEGORY  {}  N={}", summary.method, summary.episodes);
    let w = (LEFT + n * (BAR_W + GAP) + GAP).max(LEFT + text_width(&title, 2) + GAP);
    let h = TOP + PLOT_H + BOTTOM;
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let black = Rgb([20, 20, 20]);
    let grey = Rgb([210, 210, 210]);
    // Grid lines every 20 %.
    for k in 0..=5 {
        let y = TOP + PLOT_H - PLOT_H * k / 5;
        for x in LEFT..w - GAP / 2 {
            img.put_pixel(x, y, if k == 0 { black } else { grey });
        }
        draw_text(&mut img, 4, y as i64 - 3, &format!("{}", k * 20), 1, black);
    }
    draw_text(&mut img, LEFT as i64, 12, &title, 2, black);
    for (i, (name, sr)) in cats.iter().enumerate() {
        let x0 = LEFT + GAP + i as u32 * (BAR_W + GAP);
        let bh = (sr.clamp(0.0, 1.0) * PLOT_H as f64).round() as u32;
        let colour = Rgb([70, 110 + (i as u8 % 3) * 40, 190]);
        for y in TOP + PLOT_H - bh..TOP + PLOT_H {
            for x in x0..x0 + BAR_W {
                img.put_pixel(x, y, colour);
            }
        }
        let pct = format!("{:.0}%", sr * 100.0);
        let py = (TOP + PLOT_H - bh).saturating_sub(12) as i64;
        draw_text(
            &mut img,
            (x0 + BAR_W / 2) as i64 - text_width(&pct, 1) as i64 / 2,
            py,
            &pct,
            1,
            black,
        );
        let label: String = name.chars().take(11).collect();
        let lx = (x0 + BAR_W / 2) as i64 - text_width(&label, 1) as i64 / 2;
        draw_text(&mut img, lx, (TOP + PLOT_H + 10) as i64, &label, 1, black);
    }
    img
}

/// Writes the chart to `path`.
pub fn write_sr_bar_chart(summary: &Summary, path: &Path) -> Result<(), image::ImageError> {
    sr_bar_chart(summary).save(path)
}
