//! Connected regions of a map window: 8-connected labelling, the largest region, its centroid.
//!
//! Used by the Collision Helper (G_max of the navigable area, paper Eq. 3-4) and by the Detection
//! Helper (largest blob of the target channel, released L3MVN `agents/sem_exp.py`).

use th_types::MapView;

/// A set of window cells `(wr, wc)` forming one 8-connected region.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Region {
    pub cells: Vec<(u32, u32)>,
}

impl Region {
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Mean (row, col) of the cells (paper Eq. 4); `None` for an empty region.
    pub fn centroid(&self) -> Option<(f64, f64)> {
        if self.cells.is_empty() {
            return None;
        }
        let n = self.cells.len() as f64;
        let (sr, sc) = self
            .cells
            .iter()
            .fold((0.0, 0.0), |(a, b), &(r, c)| (a + r as f64, b + c as f64));
        Some((sr / n, sc / n))
    }

    /// The centroid cell if it belongs to the region, else the region cell nearest to the centroid
    /// (Euclidean; ties broken by scan order). `None` for an empty region.
    pub fn centroid_or_nearest(&self) -> Option<(u32, u32)> {
        let (cr, cc) = self.centroid()?;
        let (rr, rc) = (cr.round() as u32, cc.round() as u32);
        if self.cells.contains(&(rr, rc)) {
            return Some((rr, rc));
        }
        self.cells.iter().copied().min_by(|a, b| {
            let da = (a.0 as f64 - cr).powi(2) + (a.1 as f64 - cc).powi(2);
            let db = (b.0 as f64 - cr).powi(2) + (b.1 as f64 - cc).powi(2);
            da.total_cmp(&db)
        })
    }
}

/// Labels the 8-connected regions of the window cells satisfying `pred(cell_bits)` and returns
/// the largest one (G_max = argmax |G_k|, paper Eq. 3). Ties: the region found first in
/// row-major scan order. Empty region if no cell satisfies `pred`.
pub fn largest_region(map: &MapView, pred: impl Fn(usize, u32) -> bool) -> Region {
    let s = (map.size as usize).min(th_types::WINDOW_SIZE);
    let cells = &map.cells[..s * s];
    let mut seen = vec![false; s * s];
    let mut best: Vec<(u32, u32)> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut current: Vec<(u32, u32)> = Vec::new();
    for start in 0..s * s {
        if seen[start] || !pred(start, cells[start]) {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        current.clear();
        while let Some(i) = stack.pop() {
            let (r, c) = (i / s, i % s);
            current.push((r as u32, c as u32));
            for dr in -1i64..=1 {
                for dc in -1i64..=1 {
                    let (nr, nc) = (r as i64 + dr, c as i64 + dc);
                    if (dr == 0 && dc == 0) || nr < 0 || nc < 0 || nr >= s as i64 || nc >= s as i64 {
                        continue;
                    }
                    let j = nr as usize * s + nc as usize;
                    if !seen[j] && pred(j, cells[j]) {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if current.len() > best.len() {
            std::mem::swap(&mut best, &mut current);
        }
    }
    best.sort_unstable();
    Region { cells: best }
}

/// Labels every 8-connected region of the window cells satisfying `pred(index, cell_bits)`:
/// `labels[i]` is 0 outside any region, else 1 + the index of its region in the returned list
/// (regions in row-major order of their first cell, cells as window indices).
pub fn label_regions(map: &MapView, pred: impl Fn(usize, u32) -> bool) -> (Vec<u32>, Vec<Vec<usize>>) {
    let s = (map.size as usize).min(th_types::WINDOW_SIZE);
    let cells = &map.cells[..s * s];
    let mut labels = vec![0u32; s * s];
    let mut regions: Vec<Vec<usize>> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    for start in 0..s * s {
        if labels[start] != 0 || !pred(start, cells[start]) {
            continue;
        }
        let id = regions.len() as u32 + 1;
        labels[start] = id;
        stack.push(start);
        let mut region = Vec::new();
        while let Some(i) = stack.pop() {
            region.push(i);
            let (r, c) = ((i / s) as i64, (i % s) as i64);
            for (dr, dc) in NEIGHBOURS_8 {
                let (nr, nc) = (r + dr, c + dc);
                if nr < 0 || nc < 0 || nr >= s as i64 || nc >= s as i64 {
                    continue;
                }
                let j = nr as usize * s + nc as usize;
                if labels[j] == 0 && pred(j, cells[j]) {
                    labels[j] = id;
                    stack.push(j);
                }
            }
        }
        regions.push(region);
    }
    (labels, regions)
}

/// The eight neighbour offsets (row, col).
pub const NEIGHBOURS_8: [(i64, i64); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn map_with(cells: &[(usize, usize)], size: u32) -> Box<MapView> {
        let mut m = MapView::new_boxed();
        m.size = size;
        for &(r, c) in cells {
            m.cells[r * size as usize + c] = 1;
        }
        m
    }

    #[test]
    fn diagonal_cells_are_connected_and_largest_wins() {
        // A diagonal chain of 4 (8-connected) and a separate pair.
        let m = map_with(&[(0, 0), (1, 1), (2, 2), (3, 3), (0, 8), (0, 9)], 10);
        let g = largest_region(&m, |_, b| b == 1);
        assert_eq!(g.len(), 4);
        assert_eq!(g.centroid(), Some((1.5, 1.5)));
    }

    #[test]
    fn nearest_cell_fallback_for_ring() {
        // A ring: its centroid (the hole) is not in the region.
        let mut cells = Vec::new();
        for i in 2..=6 {
            cells.extend([(2, i), (6, i), (i, 2), (i, 6)]);
        }
        let m = map_with(&cells, 10);
        let g = largest_region(&m, |_, b| b == 1);
        let (r, c) = g.centroid_or_nearest().unwrap();
        assert!(g.cells.contains(&(r, c)));
        assert_eq!(g.centroid(), Some((4.0, 4.0)));
        let d2 = (r as f64 - 4.0).powi(2) + (c as f64 - 4.0).powi(2);
        assert!(
            (d2 - 4.0).abs() < 1e-9,
            "nearest ring cell is 2 cells from the hole, got {r},{c}"
        );
    }

    #[test]
    fn every_region_is_labelled() {
        let m = map_with(&[(0, 0), (1, 1), (0, 8), (0, 9), (9, 9)], 10);
        let (labels, regions) = label_regions(&m, |_, b| b == 1);
        assert_eq!(regions.len(), 3);
        assert_eq!(labels[0], labels[11]);
        assert_ne!(labels[0], labels[8]);
        assert_eq!(labels[99], 3);
        assert_eq!(labels[5], 0);
    }

    #[test]
    fn empty_map_gives_empty_region() {
        let m = map_with(&[], 8);
        let g = largest_region(&m, |_, b| b == 1);
        assert!(g.is_empty());
        assert_eq!(g.centroid_or_nearest(), None);
    }
}
