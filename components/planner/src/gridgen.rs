//! Seeded indoor-like test grids: rooms separated by walls with doors, plus boxes (furniture).

use crate::pgm::Grid;

/// SplitMix64: a tiny seeded generator (enough for test grids).
#[derive(Debug, Clone)]
pub struct SplitMix(u64);

impl SplitMix {
    pub fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..hi` (hi > lo).
    pub fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo).max(1) as u64) as usize
    }
}

/// A `size x size` grid (1 = traversible) with an outer wall, a 3x3-ish layout of rooms whose
/// walls (3 cells thick) have 1-2 doors each, and 25 random boxes. `size` >= 32.
pub fn generate(size: usize, seed: u64) -> Grid {
    let size = size.max(32);
    let mut rng = SplitMix::new(seed);
    let mut cells = vec![1u8; size * size];
    let mut block = |r0: usize, r1: usize, c0: usize, c1: usize, v: u8| {
        for r in r0..r1.min(size) {
            for c in c0..c1.min(size) {
                cells[r * size + c] = v;
            }
        }
    };
    let t = 3;
    block(0, t, 0, size, 0);
    block(size - t, size, 0, size, 0);
    block(0, size, 0, t, 0);
    block(0, size, size - t, size, 0);
    let third = size / 3;
    // Two vertical and two horizontal interior walls at jittered positions, each with doors.
    for k in 1..3 {
        let jitter = rng.range(0, size / 12 + 1);
        let pos = k * third + jitter - size / 24;
        block(0, size, pos, pos + t, 0);
        for _ in 0..rng.range(1, 3) {
            let door = rng.range(t + 2, size - 22);
            block(door, door + 18, pos, pos + t, 1);
        }
        let jitter = rng.range(0, size / 12 + 1);
        let pos = k * third + jitter - size / 24;
        block(pos, pos + t, 0, size, 0);
        for _ in 0..rng.range(1, 3) {
            let door = rng.range(t + 2, size - 22);
            block(pos, pos + t, door, door + 18, 1);
        }
    }
    for _ in 0..25 {
        let (h, w) = (rng.range(6, size / 10 + 7), rng.range(6, size / 10 + 7));
        let (r, c) = (rng.range(t, size - h - t), rng.range(t, size - w - t));
        block(r, r + h, c, c + w, 0);
    }
    Grid {
        rows: size,
        cols: size,
        cells,
    }
}

/// The traversible cell nearest to (row, col) (by squared distance), if any.
pub fn nearest_free(grid: &Grid, row: usize, col: usize) -> Option<(usize, usize)> {
    let mut best: Option<(usize, (usize, usize))> = None;
    for (i, &v) in grid.cells.iter().enumerate() {
        if v == 0 {
            continue;
        }
        let (r, c) = (i / grid.cols, i % grid.cols);
        let d = r.abs_diff(row).pow(2) + c.abs_diff(col).pow(2);
        if best.is_none_or(|(b, _)| d < b) {
            best = Some((d, (r, c)));
        }
    }
    best.map(|(_, rc)| rc)
}
