//! A picture of the semantic map in the paper's (L3MVN) style: white unknown, light grey
//! explored, dark grey obstacles, one colour per category, false targets hatched magenta, the
//! agent path in red, frontier cells in teal and frontier centres as blue dots whose size grows
//! with their S^CU score (best frontier ringed), the long-term goal as a green square.

use crate::frontier::FrontierSet;
use crate::map::SemanticMap;
use crate::MappingError;
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_line_segment_mut};
use th_types::map_view::{
    category_bit, MAP_BITS_FALSE_TARGET, MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE, MAP_BIT_PAST,
};
use th_types::{Pose, NUM_CATEGORIES};

/// Colour of each category (index = category id).
pub const CATEGORY_COLOURS: [[u8; 3]; NUM_CATEGORIES] = [
    [31, 119, 180],  // chair
    [255, 127, 14],  // bed
    [44, 160, 44],   // plant
    [214, 39, 40],   // toilet
    [148, 103, 189], // tv_monitor
    [140, 86, 75],   // sofa
    [188, 189, 34],  // table
    [23, 190, 207],  // cabinet
    [127, 127, 127], // sink
    [174, 199, 232], // bathtub
    [255, 187, 120], // chest_of_drawers
    [152, 223, 138], // shelf
];
const UNKNOWN: Rgb<u8> = Rgb([255, 255, 255]);
const EXPLORED: Rgb<u8> = Rgb([242, 242, 242]);
const OBSTACLE: Rgb<u8> = Rgb([153, 153, 153]);
const PAST: Rgb<u8> = Rgb([250, 200, 190]);
const FALSE_TARGET: Rgb<u8> = Rgb([255, 0, 255]);
const FRONTIER: Rgb<u8> = Rgb([0, 150, 136]);
const PATH: Rgb<u8> = Rgb([230, 40, 40]);
const DOT: Rgb<u8> = Rgb([20, 60, 200]);
const GOAL: Rgb<u8> = Rgb([0, 170, 0]);

/// What part of the map to draw and how large.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Global region `[row0, col0, rows, cols]`; `None` = the explored box plus `margin_cells`.
    pub crop: Option<[usize; 4]>,
    pub margin_cells: usize,
    /// Pixels per cell (>= 1).
    pub scale: u32,
    /// Flip so that +y (the agent's start-left) points up and +x right, a true top-down view
    /// (as the released visualizer's `flipud`); off = map row 0 at the top.
    pub north_up: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            crop: None,
            margin_cells: 20,
            scale: 2,
            north_up: true,
        }
    }
}

fn region(map: &SemanticMap, opts: &RenderOptions) -> [usize; 4] {
    let (rows, cols) = (map.rows(), map.cols());
    let [r0, c0, h, w] = match (opts.crop, map.explored_box()) {
        (Some(c), _) => c,
        (None, Some(b)) => {
            let m = opts.margin_cells;
            let (r0, c0) = (b[0].saturating_sub(m), b[2].saturating_sub(m));
            [r0, c0, b[1] + m + 1 - r0, b[3] + m + 1 - c0]
        }
        (None, None) => [0, 0, rows, cols],
    };
    let (r0, c0) = (r0.min(rows - 1), c0.min(cols - 1));
    [r0, c0, h.clamp(1, rows - r0), w.clamp(1, cols - c0)]
}

/// Draws the map with frontiers (optional), the agent path (episode-frame poses; the
/// past-locations channel is drawn as well) and the long-term goal cell (global row, col).
pub fn render_map(
    map: &SemanticMap,
    frontiers: Option<&FrontierSet>,
    path: &[Pose],
    goal: Option<(i32, i32)>,
    opts: &RenderOptions,
) -> RgbImage {
    let [r0, c0, h, w] = region(map, opts);
    let s = opts.scale.max(1);
    let mut img = RgbImage::from_pixel(w as u32 * s, h as u32 * s, UNKNOWN);
    let bits = map.bits();
    for r in 0..h {
        for c in 0..w {
            let v = bits[(r0 + r, c0 + c)];
            let col = cell_colour(v, r0 + r, c0 + c);
            if col == UNKNOWN {
                continue;
            }
            for dy in 0..s {
                for dx in 0..s {
                    img.put_pixel(c as u32 * s + dx, r as u32 * s + dy, col);
                }
            }
        }
    }
    // Global cell -> picture pixel (centre of the cell's block); rows grow downwards.
    let px = |row: f32, col: f32| {
        (
            (col - c0 as f32 + 0.5) * s as f32,
            (row - r0 as f32 + 0.5) * s as f32,
        )
    };
    if let Some(set) = frontiers {
        for &(r, c) in &set.cells {
            let (r, c) = (r as usize, c as usize);
            if r >= r0 && c >= c0 && r < r0 + h && c < c0 + w {
                for dy in 0..s {
                    for dx in 0..s {
                        img.put_pixel((c - c0) as u32 * s + dx, (r - r0) as u32 * s + dy, FRONTIER);
                    }
                }
            }
        }
    }
    let g = map.geometry();
    for pair in path.windows(2) {
        let (a, b) = (
            g.to_cell_f(pair[0].x, pair[0].y),
            g.to_cell_f(pair[1].x, pair[1].y),
        );
        draw_line_segment_mut(&mut img, px(a.0, a.1), px(b.0, b.1), PATH);
    }
    if let Some(set) = frontiers {
        let max = set
            .frontiers
            .iter()
            .map(|f| f.score)
            .fold(f32::NEG_INFINITY, f32::max);
        let min = set
            .frontiers
            .iter()
            .map(|f| f.score)
            .fold(f32::INFINITY, f32::min);
        for (i, f) in set.frontiers.iter().enumerate() {
            let t = if max > min {
                (f.score - min) / (max - min)
            } else {
                1.0
            };
            let rad = ((2.0 + 4.0 * t) * s as f32 / 2.0).max(2.0) as i32;
            let (x, y) = px(f.row as f32, f.col as f32);
            draw_filled_circle_mut(&mut img, (x as i32, y as i32), rad, DOT);
            if i == 0 {
                draw_hollow_circle_mut(&mut img, (x as i32, y as i32), rad + 2, DOT);
            }
        }
    }
    if let Some((gr, gc)) = goal {
        let (x, y) = px(gr as f32, gc as f32);
        let half = (2 * s) as i32;
        for dy in -half..=half {
            for dx in -half..=half {
                let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                if xx >= 0 && yy >= 0 && (xx as u32) < img.width() && (yy as u32) < img.height() {
                    img.put_pixel(xx as u32, yy as u32, GOAL);
                }
            }
        }
    }
    // Agent: red dot with a heading tick.
    let a = map.agent();
    let (ar, ac) = g.to_cell_f(a.x, a.y);
    let (x, y) = px(ar - 0.5, ac - 0.5);
    draw_filled_circle_mut(&mut img, (x as i32, y as i32), (2 * s) as i32, PATH);
    let len = 5.0 * s as f32;
    draw_line_segment_mut(
        &mut img,
        (x, y),
        (x + len * a.yaw.cos(), y + len * a.yaw.sin()),
        PATH,
    );
    img
}

fn cell_colour(v: u32, r: usize, c: usize) -> Rgb<u8> {
    if v & MAP_BITS_FALSE_TARGET != 0 && (r + c) % 4 < 2 {
        return FALSE_TARGET;
    }
    for (cat, colour) in CATEGORY_COLOURS.iter().enumerate() {
        if v & category_bit(cat as u8) != 0 {
            return Rgb(*colour);
        }
    }
    if v & MAP_BITS_FALSE_TARGET != 0 {
        return Rgb([255, 170, 255]);
    }
    if v & MAP_BIT_OBSTACLE != 0 {
        return OBSTACLE;
    }
    if v & MAP_BIT_PAST != 0 {
        return PAST;
    }
    if v & MAP_BIT_EXPLORED != 0 {
        return EXPLORED;
    }
    UNKNOWN
}

/// Renders and writes a PNG (see [`render_map`]).
pub fn save_map_png(
    path: &std::path::Path,
    map: &SemanticMap,
    frontiers: Option<&FrontierSet>,
    trajectory: &[Pose],
    goal: Option<(i32, i32)>,
    opts: &RenderOptions,
) -> Result<(), MappingError> {
    let img = render_map(map, frontiers, trajectory, goal, opts);
    img.save(path).map_err(|source| MappingError::Image {
        path: path.display().to_string(),
        source,
    })
}
