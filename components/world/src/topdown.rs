//! Top-down picture of a scene and an episode: navigable area, walls and obstacles, objects
//! coloured by category, the start, the goal viewpoints and a trajectory.

use crate::episodes::EpisodeSpec;
use crate::navgrid::NavGrid;
use crate::scene::Scene;
use image::{Rgb, RgbImage};
use th_types::{Category, ObjectClass};

/// Pixels per grid cell.
const SCALE: u32 = 2;

/// Display colour of a category (goal categories saturated, context objects muted).
pub fn category_colour(c: Option<Category>) -> [u8; 3] {
    match c {
        Some(Category::Chair) => [230, 80, 60],
        Some(Category::Bed) => [70, 110, 230],
        Some(Category::Plant) => [40, 170, 60],
        Some(Category::Toilet) => [200, 60, 200],
        Some(Category::TvMonitor) => [240, 200, 30],
        Some(Category::Sofa) => [250, 130, 30],
        Some(Category::Table) => [150, 110, 80],
        Some(Category::Cabinet) => [120, 95, 75],
        Some(Category::Sink) => [90, 170, 200],
        Some(Category::Bathtub) => [60, 140, 170],
        Some(Category::ChestOfDrawers) => [140, 100, 120],
        Some(Category::Shelf) => [110, 120, 90],
        None => [150, 150, 150],
    }
}

/// Semantic colour of an [`ObjectClass`] id (for semantic frame pictures).
pub fn class_colour(class_id: u8) -> [u8; 3] {
    match ObjectClass::from_id(class_id) {
        ObjectClass::None => [0, 0, 0],
        ObjectClass::Wall => [200, 200, 190],
        ObjectClass::Floor => [110, 90, 70],
        ObjectClass::Ceiling => [235, 235, 235],
        ObjectClass::DoorFrame => [170, 160, 140],
        c => match c.category() {
            Some(cat) => category_colour(Some(cat)),
            None => {
                let k = c as u32;
                [(100 + (k * 37) % 120) as u8, (80 + (k * 53) % 100) as u8, 140]
            }
        },
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

/// Draws the picture. Image row 0 is the world's largest y (north up), column 0 the smallest x.
pub fn render_topdown(
    scene: &Scene,
    grid: &NavGrid,
    episode: Option<&EpisodeSpec>,
    trajectory: &[[f32; 2]],
) -> RgbImage {
    let (w, h) = (grid.cols as u32 * SCALE, grid.rows as u32 * SCALE);
    let mut img = RgbImage::from_pixel(w.max(1), h.max(1), Rgb([25, 25, 30]));
    let to_px = |p: [f32; 2]| -> (i64, i64) {
        let x = (p[0] - grid.origin[0]) / grid.cfg.cell_m * SCALE as f32;
        let y = (p[1] - grid.origin[1]) / grid.cfg.cell_m * SCALE as f32;
        (x as i64, h as i64 - 1 - y as i64)
    };
    for r in 0..grid.rows {
        for c in 0..grid.cols {
            let i = r * grid.cols + c;
            let col = if grid.obstacle[i] {
                [70, 70, 78]
            } else if grid.navigable[i] {
                if grid.island[i] == grid.largest_island {
                    [225, 225, 215]
                } else {
                    [190, 170, 170]
                }
            } else if grid.floor[i] {
                [150, 150, 145]
            } else {
                [25, 25, 30]
            };
            for dy in 0..SCALE {
                for dx in 0..SCALE {
                    put(
                        &mut img,
                        (c as u32 * SCALE + dx) as i64,
                        h as i64 - 1 - (r as u32 * SCALE + dy) as i64,
                        col,
                    );
                }
            }
        }
    }
    // Objects: filled footprints (low ones lighter), goal instances outlined in black.
    for inst in &scene.instances {
        let mut col = category_colour(inst.class.category());
        if inst.max[2] < 0.25 {
            col = col.map(|v| ((v as u16 + 255) / 2) as u8);
        }
        let (x0, y1) = to_px([inst.min[0], inst.min[1]]);
        let (x1, y0) = to_px([inst.max[0], inst.max[1]]);
        let goal = episode.is_some_and(|e| e.goal_instances.contains(&inst.id));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let edge = x == x0 || x == x1 || y == y0 || y == y1;
                put(&mut img, x, y, if goal && edge { [0, 0, 0] } else { col });
            }
        }
    }
    if let Some(e) = episode {
        for v in &e.viewpoints {
            let (x, y) = to_px(*v);
            put(&mut img, x, y, [20, 200, 200]);
        }
    }
    // Trajectory.
    for seg in trajectory.windows(2) {
        let (a, b) = (to_px(seg[0]), to_px(seg[1]));
        let n = (a.0 - b.0).abs().max((a.1 - b.1).abs()).max(1);
        for k in 0..=n {
            let x = a.0 + (b.0 - a.0) * k / n;
            let y = a.1 + (b.1 - a.1) * k / n;
            put(&mut img, x, y, [30, 60, 230]);
        }
    }
    if let Some(e) = episode {
        let (x, y) = to_px(e.start);
        for dy in -4i64..=4 {
            for dx in -4i64..=4 {
                if dx * dx + dy * dy <= 16 {
                    put(&mut img, x + dx, y + dy, [230, 30, 30]);
                }
            }
        }
        let (hx, hy) = (e.start_yaw.cos(), e.start_yaw.sin());
        for k in 0..12 {
            put(
                &mut img,
                x + (hx * k as f32) as i64,
                y - (hy * k as f32) as i64,
                [120, 0, 0],
            );
        }
    }
    img
}
