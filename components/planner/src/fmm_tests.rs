//! Unit tests of the solver's early exit ([`FmmSolver::solve_near`]) and of the untidy band's
//! accuracy against the exactly ordered one.

use super::FmmSolver;
use crate::config::FmmOrder;

/// Small xorshift generator, so the tests need no extra dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A random traversible cell of the `n x n` grid `g` (which has one).
fn free_cell(rng: &mut Rng, g: &[u8], n: usize) -> (usize, usize) {
    loop {
        let c = (rng.below(n), rng.below(n));
        if g[c.0 * n + c.1] != 0 {
            return c;
        }
    }
}

/// A `n x n` grid with random blocked boxes (some enclosing pockets), 1 = traversible.
fn random_grid(rng: &mut Rng, n: usize) -> Vec<u8> {
    let mut g = vec![1u8; n * n];
    for _ in 0..n / 6 {
        let (h, w) = (1 + rng.below(n / 6), 1 + rng.below(n / 6));
        let (r, c) = (rng.below(n - h), rng.below(n - w));
        let hollow = rng.below(3) == 0; // a ring of obstacles: its inside is a pocket
        for rr in r..r + h {
            for cc in c..c + w {
                let edge = rr == r || rr == r + h - 1 || cc == c || cc == c + w - 1;
                if !hollow || edge {
                    g[rr * n + cc] = 0;
                }
            }
        }
    }
    g
}

#[test]
fn early_exit_gives_the_full_solve_values_in_the_window() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let n = 96;
    let (mut full, mut near) = (FmmSolver::new(FmmOrder::First), FmmSolver::new(FmmOrder::First));
    let (mut stopped_early, mut cases) = (0, 0);
    for order in [FmmOrder::First, FmmOrder::Second] {
        full.set_order(order);
        near.set_order(order);
        for _ in 0..60 {
            let g = random_grid(&mut rng, n);
            let goal = (rng.below(n), rng.below(n));
            let centre = (rng.below(n), rng.below(n));
            let radius = 1 + rng.below(8);
            let sf = full.solve(n, n, &g, [goal]).expect("full solve");
            let sn = near
                .solve_near(n, n, &g, [goal], centre, radius)
                .expect("early-exit solve");
            cases += 1;
            stopped_early += (sn.reachable < sf.reachable) as usize;
            for r in centre.0.saturating_sub(radius)..(centre.0 + radius + 1).min(n) {
                for c in centre.1.saturating_sub(radius)..(centre.1 + radius + 1).min(n) {
                    let (a, b) = (full.at(r, c), near.at(r, c));
                    assert!(a == b, "cell {r},{c}: full {a} vs early exit {b} ({order:?})");
                }
            }
            // Outside the window: every finite early-exit value is the full solve's.
            for (a, b) in full.distances().iter().zip(near.distances()) {
                assert!(b.is_infinite() || a == b);
            }
            // Resumed, it is the full solve.
            assert_eq!(near.resume().reachable, sf.reachable);
            assert!(!near.is_partial());
            assert!(full.distances().iter().zip(near.distances()).all(|(a, b)| a == b));
        }
    }
    assert!(
        stopped_early * 2 > cases,
        "early exit rarely stopped early: {stopped_early}/{cases}"
    );
}

/// Mean and worst relative difference of `a` from `b` over cells finite in both (b > 0);
/// asserts that both call the same cells reachable.
fn rel_diff(a: &[f32], b: &[f32], sum: &mut f64, count: &mut usize, worst: &mut f32) {
    for (&u, &e) in a.iter().zip(b) {
        assert_eq!(u.is_finite(), e.is_finite());
        if e.is_finite() && e > 0.0 {
            let rel = (u - e).abs() / e;
            *worst = worst.max(rel);
            *sum += rel as f64;
            *count += 1;
        }
    }
}

/// The default (untidy, fast) band against the exactly ordered one (the order of a binary
/// heap) on random obstacle grids with pockets and on a seeded indoor 480x480 grid, both
/// orders: the same reachable cells and a mean relative difference below 1e-5 (measured
/// about 2e-7 first order, 3e-7 second order).
#[test]
fn untidy_band_is_close_to_the_exact_order() {
    let mut rng = Rng(12345);
    for order in [FmmOrder::First, FmmOrder::Second] {
        let (mut untidy, mut exact) = (FmmSolver::new(order), FmmSolver::new(order));
        exact.set_exact_order(true);
        let (mut sum, mut count, mut worst) = (0.0f64, 0usize, 0.0f32);
        let mut grids: Vec<(usize, Vec<u8>)> = (0..4).map(|_| (160, random_grid(&mut rng, 160))).collect();
        grids.push((480, crate::gridgen::generate(480, 7).cells));
        for (n, g) in &grids {
            let n = *n;
            // A traversible goal (the generated grid has walls).
            let goal = free_cell(&mut rng, g, n);
            let a = untidy.solve(n, n, g, [goal]).expect("solve");
            let b = exact.solve(n, n, g, [goal]).expect("solve");
            assert_eq!(a.reachable, b.reachable);
            rel_diff(
                untidy.distances(),
                exact.distances(),
                &mut sum,
                &mut count,
                &mut worst,
            );
        }
        let mean = sum / count.max(1) as f64;
        assert!(count > 100_000, "too few reachable cells compared: {count}");
        assert!(
            mean < 1e-5 && worst < 1e-2,
            "{order:?}: untidy vs exact order, mean relative difference {mean:.2e} (worst {worst:.2e})"
        );
    }
}

/// Textbook first-order FMM in f64 with a binary heap (Sethian's narrow band, no buckets, no
/// skipped entries): the reference for the solver's untidy band and its pushes.
fn heap_reference(n: usize, grid: &[u8], goal: (usize, usize)) -> Vec<f64> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let mut d = vec![f64::INFINITY; n * n];
    let mut frozen = vec![false; n * n];
    let mut heap = BinaryHeap::new();
    let g = goal.0 * n + goal.1;
    d[g] = 0.0;
    heap.push(Reverse((0u64, g))); // the bits of a non-negative f64 order like its value
    let value = |frozen: &[bool], d: &[f64], j: Option<usize>| match j {
        Some(j) if frozen[j] => d[j],
        _ => f64::INFINITY,
    };
    while let Some(Reverse((_, i))) = heap.pop() {
        if frozen[i] {
            continue;
        }
        frozen[i] = true;
        let (r, c) = (i / n, i % n);
        let near = |r: usize, c: usize| {
            [
                (c > 0).then(|| r * n + c - 1),
                (c + 1 < n).then(|| r * n + c + 1),
                (r > 0).then(|| (r - 1) * n + c),
                (r + 1 < n).then(|| (r + 1) * n + c),
            ]
        };
        for j in near(r, c).into_iter().flatten() {
            if frozen[j] || grid[j] == 0 {
                continue;
            }
            let [w, e, up, down] = near(j / n, j % n);
            let a = value(&frozen, &d, w).min(value(&frozen, &d, e));
            let b = value(&frozen, &d, up).min(value(&frozen, &d, down));
            let (a, b) = (a.min(b), a.max(b));
            let t = if b - a < 1.0 {
                (a + b + (2.0 - (b - a) * (b - a)).sqrt()) / 2.0
            } else {
                a + 1.0
            };
            if t < d[j] {
                d[j] = t;
                heap.push(Reverse((t.to_bits(), j)));
            }
        }
    }
    d
}

/// The solver (untidy band, one SSE pass per cell on x86_64, entries skipped where an open
/// cell across will relax the neighbour again) against the textbook heap FMM: the same
/// reachable cells, distances within f32 rounding and the band's 1/32 cell, and about one band
/// entry per reachable cell.
#[test]
fn first_order_matches_a_textbook_heap_fmm() {
    let mut rng = Rng(777);
    let mut solver = FmmSolver::new(FmmOrder::First);
    let (mut sum, mut count, mut worst) = (0.0f64, 0usize, 0.0f64);
    for k in 0..6 {
        let n = 120 + 40 * k;
        let g = random_grid(&mut rng, n);
        let goal = free_cell(&mut rng, &g, n);
        let stats = solver.solve(n, n, &g, [goal]).expect("solve");
        let reference = heap_reference(n, &g, goal);
        for (&ours, &want) in solver.distances().iter().zip(&reference) {
            assert_eq!(ours.is_finite(), want.is_finite(), "reachable sets differ");
            if want > 0.0 && want.is_finite() {
                let rel = (f64::from(ours) - want).abs() / want;
                sum += rel;
                count += 1;
                worst = worst.max(rel);
            }
        }
        if cfg!(target_arch = "x86_64") {
            assert!(
                stats.pushes as f64 <= 1.2 * stats.reachable as f64,
                "{} band entries for {} reachable cells",
                stats.pushes,
                stats.reachable
            );
        }
    }
    let mean = sum / count.max(1) as f64;
    assert!(count > 50_000, "too few reachable cells compared: {count}");
    assert!(
        mean < 1e-5 && worst < 1e-2,
        "mean relative difference {mean:.2e}, worst {worst:.2e}"
    );
}

/// The SSE4.1 build of the march and the baseline one give the same values, bit for bit, and
/// the same work, at both orders and both pop rules.
#[test]
fn sse41_and_baseline_builds_agree() {
    let mut rng = Rng(4242);
    let n = 200;
    let g = random_grid(&mut rng, n);
    let goal = free_cell(&mut rng, &g, n);
    for order in [FmmOrder::First, FmmOrder::Second] {
        for exact in [false, true] {
            let (mut fast, mut base) = (FmmSolver::new(order), FmmSolver::new(order));
            base.sse41 = false;
            fast.set_exact_order(exact);
            base.set_exact_order(exact);
            let a = fast.solve(n, n, &g, [goal]).expect("solve");
            let b = base.solve(n, n, &g, [goal]).expect("solve");
            assert_eq!(a, b, "{order:?} exact={exact}");
            let same = fast
                .distances()
                .iter()
                .zip(base.distances())
                .all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "{order:?} exact={exact}: the two builds' distances differ");
        }
    }
}
