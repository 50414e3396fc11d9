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
            let goal = loop {
                let c = (rng.below(n), rng.below(n));
                if g[c.0 * n + c.1] != 0 {
                    break c;
                }
            };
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
