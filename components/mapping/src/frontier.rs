//! The frontier map of paper §III-B-2 and the cost-utility score of paper Eq. 1.
//!
//! Steps (released L3MVN `main_llm_zeroshot.py` lines 684-721, cleaning step from PONI
//! `semexp/envs/habitat/sem_exp.py` lines 283-285): close the explored map (MORPH_CLOSE), take its
//! boundary (the outer contour of the largest explored blob, or every explored cell next to an
//! unknown one), zero a thin border, subtract the dilated obstacle map, label 8-connected
//! components, drop small ones, and report each remaining component's centre (the component
//! cell nearest its centroid, so the frontier lies on the frontier) with
//! `S^CU = U - lambda_CU * C`, U = component size in cells, C = path cost in metres.
//! Contours are imageproc's; the square morphology and the 8-connected labelling are
//! [`crate::morph`] (identical output to imageproc's, measured faster on these maps).

use crate::config::{FrontierBoundary, MappingConfig};
use crate::map::{SemanticMap, CATEGORY_BITS};
use crate::morph::{close_square, dilate_square, label_components8};
use crate::path_cost::PathCost;
use image::{GrayImage, Luma};
use imageproc::contours::{find_contours, BorderType};
use std::cmp::Ordering;
use th_types::map_view::{MAP_BIT_EXPLORED, MAP_BIT_OBSTACLE, MAP_CATEGORY_SHIFT};
use th_types::{Frontier, MAX_FRONTIERS};

/// The best frontiers of a re-ranking, best first; bounded, so a global step allocates nothing.
pub type RankedFrontiers = heapless::Vec<Frontier, MAX_FRONTIERS>;

/// The frontiers of one extraction plus what a picture needs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrontierSet {
    /// Best score first, at most `frontier_max`.
    pub frontiers: Vec<Frontier>,
    /// Global cells of every kept-size frontier component (all components, not only the top k).
    pub cells: Vec<(u32, u32)>,
    /// Global region `[row0, col0, rows, cols]` the extraction looked at.
    pub region: [usize; 4],
    /// Components found before the size / reachability / distance filters.
    pub components: usize,
}

/// S^CU(F_i) = U(F_i) - lambda_CU * C(F_i) (paper Eq. 1).
pub fn cost_utility_score(utility_cells: f32, cost_m: f32, lambda_cu: f32) -> f32 {
    utility_cells - lambda_cu * cost_m
}

impl SemanticMap {
    /// Extracts and scores the frontiers (paper §III-B-2) with the map's config; `cost` gives
    /// C(F_i) from the agent's cell (see [`crate::PathCostModel`]).
    pub fn frontiers(&self, cost: &dyn PathCost) -> FrontierSet {
        self.frontier_candidates(cost, self.cfg.frontier_max as usize)
    }

    /// As [`SemanticMap::frontiers`] but keeping the best `max` (at most
    /// [`MAX_FRONTIERS`]): candidates that a later [`rerank_frontiers`] with another
    /// cost model narrows down to `frontier_max`.
    pub fn frontier_candidates(&self, cost: &dyn PathCost, max: usize) -> FrontierSet {
        let cfg = &self.cfg;
        let Some(region) = self.frontier_region() else {
            return FrontierSet::default();
        };
        let [r0, c0, h, w] = region;
        let mut ex = GrayImage::new(w as u32, h as u32);
        let mut ob = GrayImage::new(w as u32, h as u32);
        for r in 0..h {
            let row = self.bits.row(r0 + r);
            let exr = row_mut(&mut ex, r, w);
            for (c, px) in exr.iter_mut().enumerate() {
                *px = if row[c0 + c] & MAP_BIT_EXPLORED != 0 {
                    255
                } else {
                    0
                };
            }
            let obr = row_mut(&mut ob, r, w);
            for (c, px) in obr.iter_mut().enumerate() {
                *px = if row[c0 + c] & MAP_BIT_OBSTACLE != 0 {
                    255
                } else {
                    0
                };
            }
        }
        let k = cfg.frontier_close_radius_cells as usize;
        if k > 0 {
            close_square(&mut ex, k);
        }
        let mut edge = match cfg.frontier_boundary {
            FrontierBoundary::LargestContour => largest_outer_contour(&ex),
            FrontierBoundary::ExploredUnknown => explored_unknown_boundary(&ex),
        };
        zero_border(&mut edge, cfg.frontier_border_cells as usize);
        let kd = cfg.frontier_obstacle_dilation_cells as usize;
        if kd > 0 {
            dilate_square(&mut ob, kd);
        }
        for (e, o) in edge.iter_mut().zip(ob.iter()) {
            if *o != 0 {
                *e = 0;
            }
        }
        let mut set = self.score_components(&edge, region, cost, max.min(MAX_FRONTIERS));
        set.region = region;
        set
    }

    /// The region frontier extraction looks at: the explored bounding box plus a margin,
    /// inside the agent window when `frontier_window_only` is set.
    fn frontier_region(&self) -> Option<[usize; 4]> {
        let cfg = &self.cfg;
        let eb = self.explored_box?;
        let m = (cfg.frontier_close_radius_cells
            + cfg.frontier_obstacle_dilation_cells
            + cfg.frontier_border_cells) as usize
            + 2;
        let (rows, cols) = (self.rows(), self.cols());
        let (mut a, mut b, mut c, mut d) = (
            eb[0].saturating_sub(m),
            (eb[1] + m).min(rows - 1),
            eb[2].saturating_sub(m),
            (eb[3] + m).min(cols - 1),
        );
        if cfg.frontier_window_only {
            let (wr, wc, ws) = self.window();
            a = a.max(wr);
            b = b.min(wr + ws - 1);
            c = c.max(wc);
            d = d.min(wc + ws - 1);
        }
        (a <= b && c <= d).then_some([a, c, b - a + 1, d - c + 1])
    }

    /// Labels the frontier components, filters, scores (Eq. 1) and ranks them.
    fn score_components(
        &self,
        edge: &GrayImage,
        region: [usize; 4],
        cost: &dyn PathCost,
        max: usize,
    ) -> FrontierSet {
        let cfg = &self.cfg;
        let [r0, c0, h, w] = region;
        let (labels, n) = label_components8(edge);
        let n = n as usize;
        // Per label: count, sum of rows, sum of cols.
        let mut acc = vec![(0u32, 0f64, 0f64); n + 1];
        for r in 0..h {
            for c in 0..w {
                let l = labels[r * w + c] as usize;
                if l != 0 {
                    let a = &mut acc[l];
                    a.0 += 1;
                    a.1 += r as f64;
                    a.2 += c as f64;
                }
            }
        }
        // Component cell nearest to its centroid.
        let mut best = vec![(f64::INFINITY, 0usize, 0usize); n + 1];
        for r in 0..h {
            for c in 0..w {
                let l = labels[r * w + c] as usize;
                if l == 0 {
                    continue;
                }
                let a = acc[l];
                let (mr, mc) = (a.1 / a.0 as f64, a.2 / a.0 as f64);
                let d2 = (r as f64 - mr).powi(2) + (c as f64 - mc).powi(2);
                if d2 < best[l].0 {
                    best[l] = (d2, r, c);
                }
            }
        }
        let agent = self.agent_cell;
        let mut keep = vec![false; n + 1];
        let mut out = Vec::new();
        for l in 1..=n {
            if cfg.frontier_skip_first_component && l == 1 {
                continue;
            }
            let size = acc[l].0;
            if size < cfg.frontier_min_cells {
                continue;
            }
            keep[l] = true;
            let (row, col) = ((r0 + best[l].1) as i32, (c0 + best[l].2) as i32);
            out.extend(costed(cfg, agent, cost, (row, col), size, 0));
        }
        rank(&mut out, max);
        for f in &mut out {
            f.objects_mask = self.objects_near(f.row as i64, f.col as i64);
        }
        let mut cells = Vec::new();
        for r in 0..h {
            for c in 0..w {
                if keep[labels[r * w + c] as usize] {
                    cells.push(((r0 + r) as u32, (c0 + c) as u32));
                }
            }
        }
        FrontierSet {
            frontiers: out,
            cells,
            region,
            components: n,
        }
    }

    /// Categories present in the square window of `frontier_object_window_m` around a cell
    /// (released L3MVN `main_llm_zeroshot.py` lines 728-756), bit c = category c; false targets are not counted.
    pub fn objects_near(&self, row: i64, col: i64) -> u32 {
        let side = (self.cfg.frontier_object_window_m / self.geom.resolution_m).round() as i64;
        let half = side / 2;
        let (rows, cols) = (self.rows() as i64, self.cols() as i64);
        let (a, b) = ((row - half).max(0), (row + half).min(rows));
        let (c, d) = ((col - half).max(0), (col + half).min(cols));
        let mut m = 0u32;
        for r in a..b {
            let line = self.bits.row(r as usize);
            for v in line.iter().take(d as usize).skip(c as usize) {
                m |= *v;
            }
        }
        (m & CATEGORY_BITS) >> MAP_CATEGORY_SHIFT
    }
}

/// Re-costs `candidates` (from [`SemanticMap::frontier_candidates`]) with another cost model
/// from the agent's cell, applies the distance window, re-scores (paper Eq. 1) and keeps the
/// best `frontier_max` (at most [`MAX_FRONTIERS`]): how the global policy turns Euclidean
/// candidates into geodesic frontiers on its own deadline instead of the mapping stage's.
/// Any number of candidates is taken; the order and ties are those of the extraction's ranking.
pub fn rerank_frontiers(
    candidates: &[Frontier],
    agent: (i32, i32),
    cost: &dyn PathCost,
    cfg: &MappingConfig,
) -> RankedFrontiers {
    let max = (cfg.frontier_max as usize).min(MAX_FRONTIERS);
    let mut out = RankedFrontiers::new();
    for f in candidates {
        if let Some(c) = costed(cfg, agent, cost, (f.row, f.col), f.size_cells, f.objects_mask) {
            insert_ranked(&mut out, c, max);
        }
    }
    out
}

/// A frontier at `cell` with its cost and Eq. 1 score, or `None` when unreachable or outside
/// the distance window.
fn costed(
    cfg: &MappingConfig,
    agent: (i32, i32),
    cost: &dyn PathCost,
    cell: (i32, i32),
    size_cells: u32,
    objects_mask: u32,
) -> Option<Frontier> {
    let cost_m = cost.cost_m(agent, cell)?;
    if cfg.frontier_use_distance_window
        && !(cost_m > cfg.frontier_min_distance_m && cost_m < cfg.frontier_max_distance_m)
    {
        return None;
    }
    Some(Frontier {
        row: cell.0,
        col: cell.1,
        size_cells,
        cost_m,
        score: cost_utility_score(size_cells as f32, cost_m, cfg.frontier_lambda_cu),
        objects_mask,
    })
}

/// The frontier ranking: best score first (ties: larger, nearer, then by cell).
fn rank_order(a: &Frontier, b: &Frontier) -> Ordering {
    b.score
        .total_cmp(&a.score)
        .then(b.size_cells.cmp(&a.size_cells))
        .then(a.cost_m.total_cmp(&b.cost_m))
        .then((a.row, a.col).cmp(&(b.row, b.col)))
}

/// Ranks `out` ([`rank_order`], stable), at most `max`.
fn rank(out: &mut Vec<Frontier>, max: usize) {
    out.sort_by(rank_order);
    out.truncate(max);
}

/// Inserts `f` into the ranked `out` after its equals (as [`rank`]'s stable sort places it),
/// keeping at most `max` (`max <= MAX_FRONTIERS`): feeding candidates one by one gives what
/// [`rank`] gives for all of them.
fn insert_ranked(out: &mut RankedFrontiers, f: Frontier, max: usize) {
    let at = out.partition_point(|x| rank_order(x, &f) != Ordering::Greater);
    if at >= max {
        return;
    }
    out.truncate(max - 1);
    // Cannot fail: at most max - 1 <= MAX_FRONTIERS - 1 elements are left.
    let _ = out.insert(at, f);
}

fn row_mut(img: &mut GrayImage, r: usize, w: usize) -> &mut [u8] {
    let raw: &mut [u8] = img;
    &mut raw[r * w..(r + 1) * w]
}

/// Outer contour pixels of the explored blob with the largest contour area (released code:
/// `findContours` + largest `contourArea`, drawn with thickness 1).
fn largest_outer_contour(ex: &GrayImage) -> GrayImage {
    let mut out = GrayImage::new(ex.width(), ex.height());
    let contours = find_contours::<i32>(ex);
    let best = contours
        .iter()
        .filter(|c| c.border_type == BorderType::Outer)
        .map(|c| (imageproc::geometry::contour_area(&c.points), c.points.len(), c))
        .max_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    if let Some((_, _, c)) = best {
        for p in &c.points {
            if p.x >= 0 && p.y >= 0 && (p.x as u32) < out.width() && (p.y as u32) < out.height() {
                out.put_pixel(p.x as u32, p.y as u32, Luma([255]));
            }
        }
    }
    out
}

/// Explored cells with at least one unexplored 4-neighbour inside the image.
fn explored_unknown_boundary(ex: &GrayImage) -> GrayImage {
    let (w, h) = (ex.width() as usize, ex.height() as usize);
    let mut out = GrayImage::new(w as u32, h as u32);
    let src = ex.as_raw();
    let dst: &mut [u8] = &mut out;
    for r in 0..h {
        for c in 0..w {
            let i = r * w + c;
            if src[i] == 0 {
                continue;
            }
            let unknown = (r > 0 && src[i - w] == 0)
                || (r + 1 < h && src[i + w] == 0)
                || (c > 0 && src[i - 1] == 0)
                || (c + 1 < w && src[i + 1] == 0);
            if unknown {
                dst[i] = 255;
            }
        }
    }
    out
}

/// Zeroes `b` pixels along every image edge (released L3MVN `main_llm_zeroshot.py` lines 702-705).
fn zero_border(img: &mut GrayImage, b: usize) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let raw: &mut [u8] = img;
    for r in 0..h {
        for c in 0..w {
            if r < b || c < b || r + b >= h || c + b >= w {
                raw[r * w + c] = 0;
            }
        }
    }
}
