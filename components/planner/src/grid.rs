//! Small grid helpers: binary dilation by a disk or a square, and a per-episode bitmap in
//! global-map coordinates (collision map, visited path).

/// Half-widths of a disk of `radius` per row offset `dy = 0..=radius` (cells with
/// dx^2 + dy^2 <= r^2, as skimage's `disk(r)`).
pub fn disk_spans(radius: u32) -> Vec<u32> {
    let r2 = (radius * radius) as i64;
    (0..=radius as i64)
        .map(|dy| {
            let mut w = 0i64;
            while (w + 1) * (w + 1) + dy * dy <= r2 {
                w += 1;
            }
            w as u32
        })
        .collect()
}

/// Half-widths of a square of half-side `half` (a (2h+1)^2 kernel).
pub fn square_spans(half: u32) -> Vec<u32> {
    vec![half; half as usize + 1]
}

/// Reusable buffers of [`dilate`].
#[derive(Debug, Default, Clone)]
pub struct DilateScratch {
    /// Per cell: horizontal distance to the nearest set cell of its row, capped.
    hd: Vec<u32>,
}

/// `dst[i] |= 1` wherever a nonzero `src` cell lies inside the symmetric kernel given by its
/// half-widths per row offset (`spans[k]` for `dy = +-k`). `src` and `dst` are `rows x cols`.
/// Runs in O(rows * cols * kernel height), independent of the kernel width.
pub fn dilate(
    src: &[u8],
    rows: usize,
    cols: usize,
    spans: &[u32],
    dst: &mut [u8],
    scratch: &mut DilateScratch,
) {
    let n = rows * cols;
    if src.len() < n || dst.len() < n || spans.is_empty() {
        return;
    }
    let cap = spans.iter().copied().max().unwrap_or(0) + 1;
    let hd = &mut scratch.hd;
    hd.clear();
    hd.resize(n, cap);
    for r in 0..rows {
        let row = &src[r * cols..(r + 1) * cols];
        let out = &mut hd[r * cols..(r + 1) * cols];
        let mut last: Option<usize> = None;
        for c in 0..cols {
            if row[c] != 0 {
                last = Some(c);
            }
            if let Some(l) = last {
                out[c] = ((c - l) as u32).min(cap);
            }
        }
        let mut next: Option<usize> = None;
        for c in (0..cols).rev() {
            if row[c] != 0 {
                next = Some(c);
            }
            if let Some(nx) = next {
                out[c] = out[c].min(((nx - c) as u32).min(cap));
            }
        }
    }
    let h = spans.len() as i64 - 1;
    for r in 0..rows as i64 {
        let out = &mut dst[r as usize * cols..(r as usize + 1) * cols];
        for dy in -h..=h {
            let rr = r + dy;
            if rr < 0 || rr >= rows as i64 {
                continue;
            }
            let w = spans[dy.unsigned_abs() as usize];
            let hrow = &hd[rr as usize * cols..(rr as usize + 1) * cols];
            for (o, &d) in out.iter_mut().zip(hrow) {
                *o |= (d <= w) as u8;
            }
        }
    }
}

/// A per-episode bitmap over the whole global map (collision map, visited path).
#[derive(Debug, Default, Clone)]
pub struct GlobalGrid {
    rows: usize,
    cols: usize,
    cells: Vec<u8>,
}

impl GlobalGrid {
    /// Makes the grid `rows x cols`; clears it when the size changes.
    pub fn ensure(&mut self, rows: usize, cols: usize) {
        if rows != self.rows || cols != self.cols {
            self.rows = rows;
            self.cols = cols;
            self.cells.clear();
            self.cells.resize(rows * cols, 0);
        }
    }

    pub fn clear(&mut self) {
        self.cells.fill(0);
    }

    /// Sets a cell; ignored outside the grid. Returns whether it was inside.
    pub fn set(&mut self, row: i64, col: i64) -> bool {
        if row >= 0 && col >= 0 && (row as usize) < self.rows && (col as usize) < self.cols {
            self.cells[row as usize * self.cols + col as usize] = 1;
            true
        } else {
            false
        }
    }

    /// Whether a cell is set; false outside the grid.
    pub fn get(&self, row: i64, col: i64) -> bool {
        row >= 0
            && col >= 0
            && (row as usize) < self.rows
            && (col as usize) < self.cols
            && self.cells[row as usize * self.cols + col as usize] != 0
    }

    /// The row `row` from column `col0`, `len` cells, clipped to the grid (None if the row is outside).
    pub fn row_span(&self, row: i64, col0: i64, len: usize) -> Option<(usize, &[u8])> {
        if row < 0 || row as usize >= self.rows {
            return None;
        }
        let c0 = col0.max(0) as usize;
        let c1 = ((col0 + len as i64).max(0) as usize).min(self.cols);
        if c0 >= c1 {
            return None;
        }
        let base = row as usize * self.cols;
        Some(((c0 as i64 - col0) as usize, &self.cells[base + c0..base + c1]))
    }

    pub fn count(&self) -> usize {
        self.cells.iter().filter(|&&v| v != 0).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk3_matches_skimage() {
        // skimage.morphology.disk(3): row half-widths 3, 2, 2, 0.
        assert_eq!(disk_spans(3), vec![3, 2, 2, 0]);
        assert_eq!(disk_spans(0), vec![0]);
    }

    #[test]
    fn dilate_single_cell_by_disk() {
        let (rows, cols) = (11, 11);
        let mut src = vec![0u8; rows * cols];
        src[5 * cols + 5] = 1;
        let mut dst = vec![0u8; rows * cols];
        dilate(
            &src,
            rows,
            cols,
            &disk_spans(3),
            &mut dst,
            &mut DilateScratch::default(),
        );
        for r in 0..rows as i64 {
            for c in 0..cols as i64 {
                let inside = (r - 5).pow(2) + (c - 5).pow(2) <= 9;
                assert_eq!(dst[r as usize * cols + c as usize] == 1, inside, "cell {r},{c}");
            }
        }
    }

    #[test]
    fn global_grid_bounds() {
        let mut g = GlobalGrid::default();
        g.ensure(4, 5);
        assert!(g.set(3, 4));
        assert!(!g.set(4, 0));
        assert!(!g.set(-1, 0));
        assert!(g.get(3, 4) && !g.get(9, 9));
        let (off, span) = g.row_span(3, 2, 10).expect("row inside");
        assert_eq!((off, span.len(), span[2]), (0, 3, 1));
        let (off, span) = g.row_span(3, -2, 4).expect("row inside");
        assert_eq!((off, span.len()), (2, 2));
        assert_eq!(g.count(), 1);
    }
}
