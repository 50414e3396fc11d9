//! FMM accuracy and edge cases.

use th_planner::{FmmOrder, FmmSolver, PlannerError};

fn open(rows: usize, cols: usize) -> Vec<u8> {
    vec![1u8; rows * cols]
}

/// Open grid, point source: first-order FMM overestimates the Euclidean distance, most along the
/// diagonals, by a term that grows like log(r) (the O(h log h) error of a point source). We test
/// 0 <= T - r <= 0.35 * ln(r) + 0.5 cells for r >= 1 (measured: worst 1.55 cells at r <= 141),
/// exactness along the axes, and that second order is closer on average.
#[test]
fn open_grid_matches_euclidean_within_first_order_error() {
    let n = 201;
    let c = 100;
    let mut s1 = FmmSolver::new(FmmOrder::First);
    let stats = s1.solve(n, n, &open(n, n), [(c, c)]).expect("solve");
    assert_eq!(stats.reachable, n * n);
    let mut s2 = FmmSolver::new(FmmOrder::Second);
    s2.solve(n, n, &open(n, n), [(c, c)]).expect("solve");
    let (mut e1, mut e2, mut count) = (0.0f64, 0.0f64, 0usize);
    let mut worst = 0.0f32;
    for r in 0..n {
        for k in 0..n {
            let d = ((r as f32 - c as f32).powi(2) + (k as f32 - c as f32).powi(2)).sqrt();
            let t = s1.at(r, k);
            if d == 0.0 {
                assert_eq!(t, 0.0);
                continue;
            }
            let err = t - d;
            assert!(err >= -1e-3, "first order underestimates at {r},{k}: {t} < {d}");
            assert!(
                err <= 0.35 * d.ln().max(0.0) + 0.5,
                "first-order error {err} at {r},{k} (r = {d})"
            );
            worst = worst.max(err);
            if r == c || k == c {
                assert!((t - d).abs() < 1e-3, "axis cell {r},{k}: {t} vs {d}");
            }
            e1 += err.abs() as f64;
            e2 += (s2.at(r, k) - d).abs() as f64;
            count += 1;
        }
    }
    eprintln!(
        "worst first-order error {worst} cells, mean first {} second {}",
        e1 / count as f64,
        e2 / count as f64
    );
    assert!(
        worst > 0.5,
        "suspiciously exact first-order field (worst error {worst})"
    );
    assert!(
        e2 < 0.5 * e1,
        "second order mean error {} not below first order {}",
        e2 / count as f64,
        e1 / count as f64
    );
}

/// L-shaped corridor: the distance around the corner is the length of the shortest path that
/// hugs the inner corner, not the straight-line distance.
#[test]
fn l_shaped_corridor_goes_around_the_corner() {
    // 120 x 120 grid; corridor = rows 0..20 (horizontal arm) plus cols 100..120 (vertical arm).
    let n = 120;
    let mut g = vec![0u8; n * n];
    for r in 0..n {
        for c in 0..n {
            if r < 20 || c >= 100 {
                g[r * n + c] = 1;
            }
        }
    }
    let mut s = FmmSolver::new(FmmOrder::First);
    let src = (10usize, 5usize);
    let stats = s.solve(n, n, &g, [src]).expect("solve");
    assert_eq!(stats.reachable, g.iter().filter(|&&v| v != 0).count());
    let dst = (115usize, 110usize);
    // Inner corner at the boundary point (20, 100) (between cells): path src -> corner -> dst.
    let corner = (19.5f32, 99.5f32);
    let leg = |a: (f32, f32), b: (f32, f32)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    let geo = leg((src.0 as f32, src.1 as f32), corner) + leg(corner, (dst.0 as f32, dst.1 as f32));
    let euclid = leg((src.0 as f32, src.1 as f32), (dst.0 as f32, dst.1 as f32));
    let t = s.at(dst.0, dst.1);
    assert!(t > euclid + 20.0, "field {t} ignores the wall (euclid {euclid})");
    assert!(
        (t - geo).abs() / geo < 0.03,
        "around the corner: {t} vs geodesic {geo}"
    );
    // Blocked cells stay unreachable.
    assert!(s.at(60, 50).is_infinite());
}

#[test]
fn unreachable_region_is_infinite() {
    let (rows, cols) = (40, 60);
    let mut g = open(rows, cols);
    for r in 0..rows {
        g[r * cols + 30] = 0; // full wall
    }
    let mut s = FmmSolver::new(FmmOrder::First);
    let stats = s.solve(rows, cols, &g, [(20, 10)]).expect("solve");
    assert_eq!(stats.reachable, rows * 30);
    for r in 0..rows {
        assert!(s.at(r, 29).is_finite());
        for c in 30..cols {
            assert!(s.at(r, c).is_infinite(), "cell {r},{c} should be unreachable");
        }
    }
    assert_eq!(s.field().dim(), (rows, cols));
    assert_eq!(s.distances().len(), rows * cols);
}

#[test]
fn blocked_source_still_spreads_and_multiple_sources_take_the_minimum() {
    let (rows, cols) = (10, 10);
    let mut g = open(rows, cols);
    g[5 * cols + 5] = 0;
    let mut s = FmmSolver::new(FmmOrder::Second);
    s.solve(rows, cols, &g, [(5, 5), (0, 0)]).expect("solve");
    assert_eq!(s.at(5, 5), 0.0);
    assert!((s.at(5, 6) - 1.0).abs() < 1e-6);
    assert!((s.at(0, 1) - 1.0).abs() < 1e-6);
}

#[test]
fn bad_inputs_are_errors() {
    let mut s = FmmSolver::new(FmmOrder::First);
    assert!(matches!(
        s.solve(3, 3, &[1u8; 8], [(0, 0)]),
        Err(PlannerError::GridShape { .. })
    ));
    assert!(matches!(
        s.solve(3, 3, &[1u8; 9], []),
        Err(PlannerError::NoSource)
    ));
    assert!(matches!(
        s.solve(3, 3, &[1u8; 9], [(3, 0)]),
        Err(PlannerError::SourceOutside { .. })
    ));
    assert!(matches!(
        s.solve(0, 3, &[], [(0, 0)]),
        Err(PlannerError::GridSize { .. })
    ));
    // Reuse after errors, and a size change between solves.
    s.solve(2, 4, &[1u8; 8], [(1, 3)]).expect("solve");
    assert_eq!(s.shape(), (2, 4));
    assert!((s.at(1, 0) - 3.0).abs() < 1e-6);
}
