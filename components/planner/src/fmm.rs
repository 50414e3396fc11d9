//! Fast Marching Method (Sethian 1996) for the eikonal equation |grad T| = 1 on a grid of unit
//! cells: distances from a set of source cells (T = 0) to every traversible cell, in cells.
//!
//! Layout: the grid is stored flat with a 2-cell blocked border, so every neighbour index of an
//! interior cell is in range (the second-order stencil reads two cells away) and the loop needs
//! no bounds logic. Cell state lives in one f32 per cell (fewer cache lines per update): a
//! frozen cell holds its distance, an open cell minus its tentative distance (sign bit set), a
//! blocked cell NaN; the upwind update reads only frozen values (`x >= 0`). The
//! narrow band is an exactly ordered cyclic bucket queue with lazy deletion
//! ([`crate::bucket::BucketQueue`]). All buffers are kept between solves: once warm a solve of the same size allocates nothing.

use ndarray::ArrayView2;

use crate::bucket::BucketQueue;
use crate::config::FmmOrder;
use crate::error::PlannerError;

/// Largest grid side the solver accepts (cell indices must fit in 32 bits).
pub const MAX_SIDE: usize = 8192;
const PAD: usize = 2;
/// Cell codes, see [`FmmSolver::cell`].
const BLOCKED: f32 = f32::NAN;
const FAR: f32 = f32::NEG_INFINITY;
const SOURCE: f32 = -0.0;

/// Open = sign bit set (tentative or not reached); frozen values are >= +0.0, blocked is a positive NaN.
#[inline(always)]
fn is_open(x: f32) -> bool {
    x.is_sign_negative()
}

/// The frozen distance of a cell, +inf for open or blocked cells (`x >= 0` is false for NaN).
#[inline(always)]
fn frozen(x: f32) -> f32 {
    if x >= 0.0 {
        x
    } else {
        f32::INFINITY
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FmmStats {
    /// Cells with a finite distance (sources included).
    pub reachable: usize,
    /// Narrow-band insertions (a measure of work).
    pub pushes: usize,
}

/// A reusable FMM solver.
#[derive(Debug, Clone)]
pub struct FmmSolver {
    order: FmmOrder,
    rows: usize,
    cols: usize,
    stride: usize,
    /// Per cell (padded layout): a frozen cell holds its distance d >= 0; an open cell holds
    /// minus its tentative distance (-inf = not reached yet, -0.0 = a source); a blocked cell NaN.
    cell: Vec<f32>,
    heap: BucketQueue,
    /// Result, row-major `rows x cols`, +inf where unreachable.
    out: Vec<f32>,
}

impl FmmSolver {
    pub fn new(order: FmmOrder) -> FmmSolver {
        FmmSolver {
            order,
            rows: 0,
            cols: 0,
            stride: 0,
            cell: Vec::new(),
            heap: BucketQueue::default(),
            out: Vec::new(),
        }
    }

    pub fn order(&self) -> FmmOrder {
        self.order
    }

    pub fn set_order(&mut self, order: FmmOrder) {
        self.order = order;
    }

    /// Solves from `sources` over `traversible` (row-major `rows x cols`, nonzero = traversible).
    ///
    /// Source cells get distance 0 even when they are not traversible (an object goal lies on
    /// obstacle cells); the front then spreads through traversible cells only. Cells the front
    /// never reaches keep +inf. Read the result with [`FmmSolver::distances`] or [`FmmSolver::field`].
    pub fn solve(
        &mut self,
        rows: usize,
        cols: usize,
        traversible: &[u8],
        sources: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<FmmStats, PlannerError> {
        if rows == 0 || cols == 0 || rows > MAX_SIDE || cols > MAX_SIDE {
            return Err(PlannerError::GridSize {
                rows,
                cols,
                max: MAX_SIDE,
            });
        }
        if traversible.len() != rows * cols {
            return Err(PlannerError::GridShape {
                rows,
                cols,
                len: traversible.len(),
            });
        }
        self.prepare(rows, cols, traversible);
        let mut any = false;
        for (r, c) in sources {
            if r >= rows || c >= cols {
                return Err(PlannerError::SourceOutside {
                    row: r,
                    col: c,
                    rows,
                    cols,
                });
            }
            let i = (r + PAD) * self.stride + c + PAD;
            if self.cell[i] != SOURCE || !self.cell[i].is_sign_negative() {
                self.cell[i] = SOURCE; // open at 0, blocked or not: a blocked source is still a source
                self.heap.push(0.0, i);
            }
            any = true;
        }
        if !any {
            return Err(PlannerError::NoSource);
        }
        let stats = match self.order {
            FmmOrder::First => self.march::<false>(),
            FmmOrder::Second => self.march::<true>(),
        };
        self.write_out();
        Ok(stats)
    }

    /// Distances of the last solve, row-major `rows x cols`, in cells; +inf = unreachable.
    pub fn distances(&self) -> &[f32] {
        &self.out
    }

    /// The last solve's distances as a `rows x cols` array view.
    pub fn field(&self) -> ArrayView2<'_, f32> {
        // The buffer always holds exactly rows*cols values after a solve (empty before one).
        ArrayView2::from_shape((self.rows, self.cols), &self.out)
            .unwrap_or_else(|_| ArrayView2::from_shape((0, 0), &[]).expect("empty view"))
    }

    /// Distance at a cell of the last solve; +inf outside the grid.
    pub fn at(&self, row: usize, col: usize) -> f32 {
        if row < self.rows && col < self.cols {
            self.out[row * self.cols + col]
        } else {
            f32::INFINITY
        }
    }

    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    fn prepare(&mut self, rows: usize, cols: usize, traversible: &[u8]) {
        self.rows = rows;
        self.cols = cols;
        self.stride = cols + 2 * PAD;
        let total = (rows + 2 * PAD) * self.stride;
        self.cell.clear();
        self.cell.resize(total, BLOCKED);
        self.heap.clear();
        for (r, src) in traversible.chunks_exact(cols).enumerate() {
            let start = (r + PAD) * self.stride + PAD;
            for (dst, &t) in self.cell[start..start + cols].iter_mut().zip(src) {
                *dst = if t != 0 { FAR } else { BLOCKED };
            }
        }
    }

    fn march<const SECOND: bool>(&mut self) -> FmmStats {
        let s = self.stride;
        let mut stats = FmmStats::default();
        let cell = &mut self.cell[..];
        while let Some((_, i)) = self.heap.pop() {
            let x = cell[i];
            if !is_open(x) {
                continue; // already frozen: a stale entry (lazy deletion)
            }
            cell[i] = -x; // freeze at its tentative value
            stats.reachable += 1;
            for n in [i - 1, i + 1, i - s, i + s] {
                let y = cell[n];
                if !is_open(y) {
                    continue; // frozen or blocked: no update (saves the square root)
                }
                let v = if SECOND {
                    update2(cell, n, s)
                } else {
                    update1(cell, n, s)
                };
                // Open cells hold minus their tentative value.
                if v < -y {
                    cell[n] = -v;
                    self.heap.push(v, n);
                    stats.pushes += 1;
                }
            }
        }
        stats
    }

    fn write_out(&mut self) {
        let (rows, cols, s) = (self.rows, self.cols, self.stride);
        self.out.clear();
        self.out.reserve(rows * cols);
        for r in 0..rows {
            let start = (r + PAD) * s + PAD;
            let row = &self.cell[start..start + cols];
            self.out.extend(row.iter().map(|&d| frozen(d)));
        }
    }
}

#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// First-order upwind update of cell `i` from its frozen neighbours (Sethian 1996, Eq. for
/// max(D^-x T, -D^+x T, 0)^2 + max(D^-y T, -D^+y T, 0)^2 = 1 with h = 1).
#[inline(always)]
fn update1(known: &[f32], i: usize, s: usize) -> f32 {
    // Plain compares (values are never NaN after `frozen`): one minss/maxss each.
    let a = fmin(frozen(known[i - 1]), frozen(known[i + 1]));
    let b = fmin(frozen(known[i - s]), frozen(known[i + s]));
    let (a, b) = (fmin(a, b), if a < b { b } else { a });
    let d = b - a;
    // Both branches computed, then selected: no data-dependent jump (d = inf gives NaN in t2).
    let t2 = 0.5 * (a + b + (2.0 - d * d).max(0.0).sqrt());
    if d >= 1.0 {
        a + 1.0
    } else {
        t2
    }
}

/// Upwind term of one axis for the second-order scheme: (weight, value) with the one-sided
/// difference (3T - 4T1 + T2) / 2 = (3/2)(T - (4T1 - T2)/3) where the second cell is frozen and
/// not larger, else the first-order (1, T1). Weight 0 = no frozen neighbour on this axis.
#[inline(always)]
fn axis2(known: &[f32], i: usize, step: usize) -> (f32, f32) {
    let rd = |j: usize| frozen(known[j]);
    let (m1, p1) = (rd(i - step), rd(i + step));
    let (v1, v2) = if m1 <= p1 {
        (m1, rd(i - 2 * step))
    } else {
        (p1, rd(i + 2 * step))
    };
    if !v1.is_finite() {
        (0.0, 0.0)
    } else if v2 <= v1 {
        (2.25, (4.0 * v1 - v2) / 3.0)
    } else {
        (1.0, v1)
    }
}

/// Second-order upwind update: solves sum_k w_k (T - v_k)^2 = 1 over the upwind axes, written
/// relative to the smaller value (T = v1 + x) so that f32 keeps its precision far from the source.
#[inline(always)]
fn update2(known: &[f32], i: usize, s: usize) -> f32 {
    let (wa, va) = axis2(known, i, 1);
    let (wb, vb) = axis2(known, i, s);
    let ((w1, v1), (w2, v2)) = if wb == 0.0 || (wa != 0.0 && va <= vb) {
        ((wa, va), (wb, vb))
    } else {
        ((wb, vb), (wa, va))
    };
    let t1 = v1 + 1.0 / w1.sqrt();
    if w2 == 0.0 || t1 <= v2 {
        return t1;
    }
    let delta = v2 - v1;
    let sum = w1 + w2;
    let disc = sum - w1 * w2 * delta * delta;
    if disc < 0.0 {
        return t1;
    }
    v1 + (w2 * delta + disc.sqrt()) / sum
}
