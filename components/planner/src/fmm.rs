//! Fast Marching Method (Sethian 1996) for the eikonal equation |grad T| = 1 on a grid of unit
//! cells: distances from a set of source cells (T = 0) to every traversible cell, in cells.
//!
//! Layout: the grid is stored flat with a 3-cell blocked border, so every index the march reads
//! from an interior cell is in range (the second-order update of a neighbour reads three cells from
//! the popped cell) and the loop needs no bounds logic. Cell state lives in one f32 per cell (fewer
//! cache lines per update): a frozen cell holds its distance (finite, `>= +0.0`), an open cell
//! minus its tentative distance (sign bit set; `-inf` = not reached yet), a blocked cell `+inf`. So
//! the frozen value of any cell, +inf where it is not frozen, is the cell itself unless its sign
//! bit is set, and blocked cells need no test in an update.
//!
//! The narrow band (`band.rs`) is a cyclic bucket queue with lazy deletion: by default
//! "untidy" (Yatziv et al. 2006: pops within 1/32 cell of the minimum; its distances match
//! those of the exact order to about 1e-6, see the unit tests), or exactly ordered like a
//! binary heap (Sethian's heap-ordered narrow band) behind [`FmmSolver::set_exact_order`].
//! It is fused with the march loop (`march.rs`, updates in `upwind.rs`), which keeps about
//! one band entry per reachable cell: none where an open cell across will relax it again.
//! [`FmmSolver::solve_near`] stops early once a window is final. All buffers are kept between
//! solves: once warm, a solve of the same size allocates nothing.

use ndarray::ArrayView2;

use self::band::{BandOrder, BandQueue};
use self::watch::Watch;
use crate::config::FmmOrder;
use crate::error::PlannerError;

#[path = "band.rs"]
mod band;
#[path = "march.rs"]
mod march;
#[path = "upwind.rs"]
mod upwind;
#[path = "watch.rs"]
mod watch;

/// Largest grid side the solver accepts (cell indices must fit in 32 bits).
pub const MAX_SIDE: usize = 8192;
/// Blocked border: the second-order stencil of a neighbour reads 3 cells from a popped cell.
const PAD: usize = 3;
/// Cell codes, see [`FmmSolver::cell`].
const BLOCKED: f32 = f32::INFINITY;
const FAR: f32 = f32::NEG_INFINITY;
const SOURCE: f32 = -0.0;

/// Open = sign bit set (tentative or not reached); frozen values are >= +0.0, blocked is +inf.
#[inline(always)]
fn is_open(x: f32) -> bool {
    x.is_sign_negative()
}

/// The frozen distance of a cell, +inf for open or blocked cells.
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
    /// minus its tentative distance (-inf = not reached yet, -0.0 = a source); a blocked cell +inf.
    cell: Vec<f32>,
    band: BandQueue,
    exact: bool,
    watch: Watch,
    /// The last solve stopped early (the band still holds its front).
    partial: bool,
    /// Use the SSE4.1 build of the march (where the CPU has it; tests turn it off to check
    /// that the baseline build gives the same values).
    sse41: bool,
    /// Stats of the last solve so far.
    stats: FmmStats,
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
            band: BandQueue::default(),
            exact: false,
            watch: Watch::default(),
            partial: false,
            sse41: march::has_sse41(),
            stats: FmmStats::default(),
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
        self.solve_impl(rows, cols, traversible, sources, None)
    }

    /// Like [`FmmSolver::solve`], but stops as soon as every cell within `radius` (Chebyshev)
    /// of `centre`, clipped to the grid, holds its final value: frozen, or provably never
    /// reached. Those cells get exactly the values of a full solve; cells farther away are
    /// final where they were frozen before the stop and +inf otherwise (even if reachable).
    /// [`FmmStats::reachable`] then counts the frozen cells only.
    pub fn solve_near(
        &mut self,
        rows: usize,
        cols: usize,
        traversible: &[u8],
        sources: impl IntoIterator<Item = (usize, usize)>,
        centre: (usize, usize),
        radius: usize,
    ) -> Result<FmmStats, PlannerError> {
        let (r, c) = (
            centre.0.min(rows.saturating_sub(1)),
            centre.1.min(cols.saturating_sub(1)),
        );
        let rr = (r.saturating_sub(radius), (r + radius + 1).min(rows));
        let cc = (c.saturating_sub(radius), (c + radius + 1).min(cols));
        self.solve_impl(rows, cols, traversible, sources, Some((rr, cc)))
    }

    /// Uses the exactly ordered narrow band (buckets of 1/1024 cell, smallest value first: the
    /// pop order of a binary heap, Sethian's heap-ordered narrow band) instead of the default
    /// untidy one (pops within 1/32 cell of the minimum, see `band.rs`). For accuracy
    /// comparisons; slower. Takes effect at the next solve.
    pub fn set_exact_order(&mut self, exact: bool) {
        self.exact = exact;
    }

    fn solve_impl(
        &mut self,
        rows: usize,
        cols: usize,
        traversible: &[u8],
        sources: impl IntoIterator<Item = (usize, usize)>,
        watch: Option<((usize, usize), (usize, usize))>,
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
                self.band.push(0.0, i as u32);
            }
            any = true;
        }
        if !any {
            return Err(PlannerError::NoSource);
        }
        let watch = watch.map(|(rr, cc)| {
            let total = self.cell.len();
            self.watch.reset(
                (rr.0 + PAD, rr.1 + PAD),
                (cc.0 + PAD, cc.1 + PAD),
                self.stride,
                total,
            );
        });
        self.stats = FmmStats::default();
        self.run(watch.is_some());
        Ok(self.stats)
    }

    /// Whether the last solve stopped early ([`FmmSolver::solve_near`]) with cells left to do.
    pub fn is_partial(&self) -> bool {
        self.partial
    }

    /// Finishes a solve that stopped early, as if it had been a full [`FmmSolver::solve`]
    /// (the same values); returns the whole solve's stats. A no-op after a full solve.
    pub fn resume(&mut self) -> FmmStats {
        if self.partial {
            self.run(false);
        }
        self.stats
    }

    /// Marches (with or without the watch set up in `watch`) and writes the output.
    fn run(&mut self, watched: bool) {
        let watch = if watched { Some(&mut self.watch) } else { None };
        let (cell, s, sse41) = (&mut self.cell[..], self.stride, self.sse41);
        let (stats, partial) = match (self.order, self.exact) {
            (FmmOrder::First, false) => march::march::<false, false>(cell, s, &mut self.band, watch, sse41),
            (FmmOrder::Second, false) => march::march::<true, false>(cell, s, &mut self.band, watch, sse41),
            (FmmOrder::First, true) => march::march::<false, true>(cell, s, &mut self.band, watch, sse41),
            (FmmOrder::Second, true) => march::march::<true, true>(cell, s, &mut self.band, watch, sse41),
        };
        self.stats.reachable += stats.reachable;
        self.stats.pushes += stats.pushes;
        self.partial = partial;
        self.write_out();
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

    /// Builds the padded cell codes in one pass over the buffer (kept between solves).
    fn prepare(&mut self, rows: usize, cols: usize, traversible: &[u8]) {
        self.rows = rows;
        self.cols = cols;
        let s = cols + 2 * PAD;
        self.stride = s;
        let total = (rows + 2 * PAD) * s;
        if self.cell.len() != total {
            self.cell.clear();
            self.cell.resize(total, BLOCKED);
        }
        self.partial = false;
        self.band.reset(if self.exact {
            BandOrder::Exact
        } else {
            BandOrder::Untidy
        });
        let (top, rest) = self.cell.split_at_mut(PAD * s);
        top.fill(BLOCKED);
        let (body, bottom) = rest.split_at_mut(rows * s);
        bottom.fill(BLOCKED);
        for (row, src) in body.chunks_exact_mut(s).zip(traversible.chunks_exact(cols)) {
            let (left, inner) = row.split_at_mut(PAD);
            let (inner, right) = inner.split_at_mut(cols);
            left.fill(BLOCKED);
            right.fill(BLOCKED);
            for (dst, &t) in inner.iter_mut().zip(src) {
                *dst = if t != 0 { FAR } else { BLOCKED };
            }
        }
    }

    fn write_out(&mut self) {
        let (rows, cols, s) = (self.rows, self.cols, self.stride);
        self.out.resize(rows * cols, f32::INFINITY);
        let body = &self.cell[PAD * s..(PAD + rows) * s];
        for (dst, row) in self.out.chunks_exact_mut(cols).zip(body.chunks_exact(s)) {
            for (d, &x) in dst.iter_mut().zip(&row[PAD..PAD + cols]) {
                *d = frozen(x);
            }
        }
    }
}

#[cfg(test)]
#[path = "fmm_tests.rs"]
mod tests;
