//! Early exit of an FMM solve: decides whether every cell of a watched rectangle already holds
//! its final value (frozen), or is provably never reached, so that the march can stop there.
//!
//! Cell codes are those of [`crate::fmm`]: frozen finite `>= 0`, blocked +inf, not reached `-inf`,
//! in the band (tentative) any other negative value. A cell not reached yet is provably
//! unreachable when its connected component of not-reached cells touches no band cell: every
//! path from a source to it leaves the frozen region through a cell next to a frozen cell, and
//! such a cell is in the band (a freeze gives all its open neighbours a finite value). That
//! component is found by a flood fill with a budget; past the budget the fill gives up for the
//! rest of the solve and the march simply goes on (the result is then that of a full solve).

/// Cells a flood fill may visit before the watch stops trying to prove cells unreachable.
const FILL_BUDGET: usize = 4096;

/// A watched rectangle in padded-grid coordinates, with the flood fill's scratch.
#[derive(Debug, Clone, Default)]
pub(crate) struct Watch {
    /// Padded rows `r0..r1` and columns `c0..c1`, grid stride.
    r0: usize,
    r1: usize,
    c0: usize,
    c1: usize,
    stride: usize,
    fill_enabled: bool,
    /// Watched cells before this one (row-major) are known final.
    cursor: usize,
    /// A watched cell was seen frozen.
    any_frozen: bool,
    stack: Vec<u32>,
    touched: Vec<u32>,
    /// One bit per padded cell: visited by the current fill.
    seen: Vec<u64>,
}

impl Watch {
    /// Watches padded rows `r0..r1`, columns `c0..c1` of a grid with `stride` and `cells` cells.
    pub fn reset(&mut self, rows: (usize, usize), cols: (usize, usize), stride: usize, cells: usize) {
        (self.r0, self.r1, self.c0, self.c1, self.stride) = (rows.0, rows.1, cols.0, cols.1, stride);
        self.fill_enabled = true;
        self.any_frozen = false;
        self.cursor = 0;
        let words = cells.div_ceil(64);
        if self.seen.len() != words {
            self.seen.clear();
            self.seen.resize(words, 0);
        }
    }

    /// Padded index of the `k`-th watched cell (row-major over the rectangle).
    fn index(&self, k: usize) -> usize {
        let w = self.c1 - self.c0;
        (self.r0 + k / w) * self.stride + self.c0 + k % w
    }

    /// Whether every watched cell is final: frozen, blocked, or provably unreachable.
    ///
    /// Final cells stay final, so a cursor skips the leading ones once: over a solve the scan
    /// costs about one pass over the rectangle plus the not-final tail at each check.
    pub fn done(&mut self, cell: &[f32]) -> bool {
        let count = (self.r1 - self.r0) * (self.c1 - self.c0);
        while self.cursor < count {
            let x = cell[self.index(self.cursor)];
            if x >= 0.0 {
                self.any_frozen |= x < f32::INFINITY; // +inf: blocked
            } else {
                break;
            }
            self.cursor += 1;
        }
        self.stack.clear();
        for k in self.cursor..count {
            let i = self.index(k);
            let x = cell[i];
            if x >= 0.0 {
                self.any_frozen |= x < f32::INFINITY; // +inf: blocked
            } else if x == f32::NEG_INFINITY {
                self.stack.push(i as u32);
            } else {
                return false; // in the band: not final yet
            }
        }
        if self.stack.is_empty() {
            return true;
        }
        // Not-reached cells but no frozen one: the front has not arrived (or never will, which
        // only the full march can tell cheaply).
        if !self.any_frozen || !self.fill_enabled {
            return false;
        }
        let unreachable = self.fill(cell);
        if !unreachable {
            self.fill_enabled = false;
        }
        unreachable
    }

    /// Flood fill over not-reached cells from the stack: true when it ends without touching
    /// the band and within the budget.
    fn fill(&mut self, cell: &[f32]) -> bool {
        self.touched.clear();
        for k in 0..self.stack.len() {
            let i = self.stack[k];
            self.mark(i);
        }
        let s = self.stride;
        let mut ok = true;
        'fill: while let Some(i) = self.stack.pop() {
            let i = i as usize;
            // Not-reached cells are interior (the padding is blocked), so i +- 1, i +- s exist.
            for n in [i - 1, i + 1, i - s, i + s] {
                let y = cell[n];
                if y == f32::NEG_INFINITY {
                    if !self.is_seen(n) {
                        if self.touched.len() >= FILL_BUDGET {
                            ok = false;
                            break 'fill;
                        }
                        self.mark(n as u32);
                        self.stack.push(n as u32);
                    }
                } else if y.is_sign_negative() {
                    ok = false; // a band cell: the front can still get here
                    break 'fill;
                }
            }
        }
        for &i in &self.touched {
            self.seen[i as usize / 64] = 0;
        }
        self.stack.clear();
        ok
    }

    fn mark(&mut self, i: u32) {
        self.seen[i as usize / 64] |= 1 << (i % 64);
        self.touched.push(i);
    }

    fn is_seen(&self, i: usize) -> bool {
        self.seen[i / 64] & (1 << (i % 64)) != 0
    }
}
