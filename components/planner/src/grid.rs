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
    /// Per cell: horizontal distance to the nearest set cell of its row, capped (kernel
    /// half-widths are at most 64 cells, so a byte holds it and a vector compare does 32 cells).
    hd: Vec<u8>,
    /// Per row: first and last set column (`None`: the row has no set cell).
    bounds: Vec<Option<(usize, usize)>>,
}

/// `dst[i] |= 1` wherever a nonzero `src` cell lies inside the symmetric kernel given by its
/// half-widths per row offset (`spans[k]` for `dy = +-k`). `src` and `dst` are `rows x cols`.
/// Runs in O(rows * cols * kernel height) at worst, independent of the kernel width; rows with
/// no set cell cost nothing in the second pass and only the columns a row's set cells can reach
/// are visited (a point goal dilated by disk(10) touches 21 short row pieces).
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
    // Half-widths past 254 cells would not fit the byte distances; the config caps them at 64.
    let cap = (spans.iter().copied().max().unwrap_or(0) + 1).min(255);
    let hd = &mut scratch.hd;
    hd.resize(n, 0);
    let bounds = &mut scratch.bounds;
    bounds.clear();
    for r in 0..rows {
        let row = &src[r * cols..(r + 1) * cols];
        let (Some(lo), Some(hi)) = (first_set(row), last_set(row)) else {
            bounds.push(None);
            continue;
        };
        bounds.push(Some((lo, hi)));
        let out = &mut hd[r * cols..(r + 1) * cols];
        // Branch-free scans (a select per cell): distance to the last set cell on the left,
        // then the nearer of that and the next one on the right, capped.
        let cap_i = cap as i64;
        let mut last = -cap_i - 1;
        for (c, (o, &v)) in out.iter_mut().zip(row).enumerate() {
            let c = c as i64;
            last = if v != 0 { c } else { last };
            *o = (c - last).min(cap_i) as u8;
        }
        let mut next = cols as i64 + cap_i + 1;
        for (c, (o, &v)) in out.iter_mut().zip(row).enumerate().rev() {
            let c = c as i64;
            next = if v != 0 { c } else { next };
            *o = (*o).min((next - c).min(cap_i) as u8);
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
            let Some((lo, hi)) = bounds[rr as usize] else {
                continue;
            };
            let w = spans[dy.unsigned_abs() as usize].min(cap - 1) as usize;
            let (a, z) = (lo.saturating_sub(w), (hi + w).min(cols - 1));
            let w = w as u8;
            let hrow = &hd[rr as usize * cols + a..=rr as usize * cols + z];
            for (o, &d) in out[a..=z].iter_mut().zip(hrow) {
                *o |= (d <= w) as u8;
            }
        }
    }
}

/// Bytes tested per block by [`first_set`] / [`last_set`]: an OR over a fixed block vectorises
/// where a byte-by-byte search with an early exit does not (the search was 70 % of `dilate`).
const SCAN_BLOCK: usize = 32;

/// Index of the first nonzero byte.
fn first_set(row: &[u8]) -> Option<usize> {
    let mut off = 0;
    for b in row.chunks(SCAN_BLOCK) {
        if b.iter().fold(0u8, |a, &v| a | v) != 0 {
            return b.iter().position(|&v| v != 0).map(|p| off + p);
        }
        off += b.len();
    }
    None
}

/// Index of the last nonzero byte.
fn last_set(row: &[u8]) -> Option<usize> {
    let mut end = row.len();
    for b in row.rchunks(SCAN_BLOCK) {
        end -= b.len();
        if b.iter().fold(0u8, |a, &v| a | v) != 0 {
            return b.iter().rposition(|&v| v != 0).map(|p| end + p);
        }
    }
    None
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

    /// Brute force: a cell is set when some source cell lies within the kernel around it.
    fn dilate_reference(src: &[u8], rows: usize, cols: usize, spans: &[u32]) -> Vec<u8> {
        let h = spans.len() as i64 - 1;
        let mut out = vec![0u8; rows * cols];
        for r in 0..rows as i64 {
            for c in 0..cols as i64 {
                let hit = (-h..=h).any(|dy| {
                    let w = spans[dy.unsigned_abs() as usize] as i64;
                    (-w..=w).any(|dx| {
                        let (rr, cc) = (r + dy, c + dx);
                        rr >= 0
                            && cc >= 0
                            && rr < rows as i64
                            && cc < cols as i64
                            && src[(rr * cols as i64 + cc) as usize] != 0
                    })
                });
                out[(r * cols as i64 + c) as usize] = hit as u8;
            }
        }
        out
    }

    #[test]
    fn dilate_matches_brute_force_on_random_grids() {
        let mut scratch = DilateScratch::default();
        let mut seed = 0x9E37_79B9u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for case in 0..60 {
            let (rows, cols) = (1 + next() as usize % 40, 1 + next() as usize % 40);
            // Densities from a lone cell to a crowded grid; the scratch is reused across sizes.
            let density = [2u32, 20, 200][case % 3];
            let src: Vec<u8> = (0..rows * cols)
                .map(|_| (next() % 1000 < density) as u8)
                .collect();
            let spans = match case % 4 {
                0 => disk_spans(3),
                1 => disk_spans(10),
                2 => square_spans(1),
                _ => disk_spans(64),
            };
            let mut dst = vec![0u8; rows * cols];
            dilate(&src, rows, cols, &spans, &mut dst, &mut scratch);
            assert_eq!(
                dst,
                dilate_reference(&src, rows, cols, &spans),
                "case {case}: {rows}x{cols}"
            );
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
