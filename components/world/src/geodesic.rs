//! Geodesic distance fields on a [`NavGrid`]: multi-source Fast Marching (an eikonal solver, as
//! L3MVN's skfmm planner), with the usual axis stencil and a second, diagonal stencil; each cell
//! takes the smaller of the two first-order upwind solutions. This keeps the error in open space
//! to about 1 % (tested against Euclidean distance), far below the 8 % of 8-connected Dijkstra.

use crate::navgrid::NavGrid;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// First-order upwind solution of `|∇T| = 1` from two neighbour values `a`, `b` at spacing `h`.
fn solve(a: f32, b: f32, h: f32) -> f32 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    if !lo.is_finite() {
        return f32::INFINITY;
    }
    if !hi.is_finite() || hi - lo >= h {
        return lo + h;
    }
    // (T - a)² + (T - b)² = h²
    0.5 * (lo + hi + (2.0 * h * h - (hi - lo) * (hi - lo)).sqrt())
}

/// Geodesic distance (metres) from every navigable cell to the nearest of `sources` (cell
/// indices; non-navigable ones are ignored). Unreachable and non-navigable cells get infinity.
pub fn distance_field(grid: &NavGrid, sources: &[usize]) -> Vec<f32> {
    let n = grid.rows * grid.cols;
    let mut t = vec![f32::INFINITY; n];
    let mut frozen = vec![false; n];
    let mut heap = BinaryHeap::new();
    let h = grid.cfg.cell_m;
    // Exact Euclidean values in a small disk around each source remove most of the first-order
    // scheme's error at the point-source singularity. The disk (4 cells = 0.2 m) is narrower than
    // any inflated obstacle (wall + 2 radii ≥ 0.46 m), so it never reaches around one.
    const INIT_CELLS: i64 = 4;
    let (rows_i, cols_i) = (grid.rows as i64, grid.cols as i64);
    for &s in sources {
        if s >= n || !grid.navigable[s] {
            continue;
        }
        let (r, c) = ((s / grid.cols) as i64, (s % grid.cols) as i64);
        for dr in -INIT_CELLS..=INIT_CELLS {
            for dc in -INIT_CELLS..=INIT_CELLS {
                let (rr, cc) = (r + dr, c + dc);
                if dr * dr + dc * dc > INIT_CELLS * INIT_CELLS
                    || rr < 0
                    || cc < 0
                    || rr >= rows_i
                    || cc >= cols_i
                {
                    continue;
                }
                let j = (rr * cols_i + cc) as usize;
                let d = h * ((dr * dr + dc * dc) as f32).sqrt();
                if grid.navigable[j] && d < t[j] {
                    t[j] = d;
                    heap.push(Reverse((d.to_bits(), j)));
                }
            }
        }
    }
    let hd = h * std::f32::consts::SQRT_2;
    let (rows, cols) = (grid.rows as i64, grid.cols as i64);
    let val = |t: &[f32], frozen: &[bool], r: i64, c: i64| -> f32 {
        if r < 0 || c < 0 || r >= rows || c >= cols {
            return f32::INFINITY;
        }
        let j = (r * cols + c) as usize;
        if frozen[j] {
            t[j]
        } else {
            f32::INFINITY
        }
    };
    while let Some(Reverse((bits, i))) = heap.pop() {
        if frozen[i] || f32::from_bits(bits) > t[i] {
            continue;
        }
        frozen[i] = true;
        for (rr, cc, j) in crate::navgrid::neighbours8(grid.rows, grid.cols, i) {
            if frozen[j] || !grid.navigable[j] {
                continue;
            }
            let axis = solve(
                val(&t, &frozen, rr, cc - 1).min(val(&t, &frozen, rr, cc + 1)),
                val(&t, &frozen, rr - 1, cc).min(val(&t, &frozen, rr + 1, cc)),
                h,
            );
            let diag = solve(
                val(&t, &frozen, rr - 1, cc - 1).min(val(&t, &frozen, rr + 1, cc + 1)),
                val(&t, &frozen, rr - 1, cc + 1).min(val(&t, &frozen, rr + 1, cc - 1)),
                hd,
            );
            let v = axis.min(diag);
            if v < t[j] {
                t[j] = v;
                // Non-negative floats order like their bit patterns.
                heap.push(Reverse((v.to_bits(), j)));
            }
        }
    }
    t
}

/// Geodesic distance from world point `p` through `field`: the smallest `field[c] + |p - c|` over
/// the navigable cells `c` of the 3 x 3 block around `p`'s cell. Exact at cell centres; between
/// centres it is the straight-line completion to the best neighbouring centre. Infinity when `p`
/// is off the grid or cut off from every source.
pub fn distance_at(grid: &NavGrid, field: &[f32], p: [f32; 2]) -> f32 {
    let Some((r, c)) = grid.cell_of(p) else {
        return f32::INFINITY;
    };
    let mut best = f32::INFINITY;
    for dr in -1i64..=1 {
        for dc in -1i64..=1 {
            let (rr, cc) = (r as i64 + dr, c as i64 + dc);
            if rr < 0 || cc < 0 || rr >= grid.rows as i64 || cc >= grid.cols as i64 {
                continue;
            }
            let j = rr as usize * grid.cols + cc as usize;
            if !grid.navigable[j] || !field.get(j).is_some_and(|v| v.is_finite()) {
                continue;
            }
            let q = grid.cell_centre(j);
            let d = field[j] + ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            best = best.min(d);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navgrid::{NavGrid, NavGridConfig};

    #[test]
    fn geodesic_equals_euclidean_in_an_open_room() {
        let m = crate::navgrid::tests::room(&[]);
        let g = NavGrid::build(&m, NavGridConfig::default());
        let src = g.index_of([1.0, 1.0]).expect("cell");
        let f = distance_field(&g, &[src]);
        let s = g.cell_centre(src);
        let mut worst = 0.0f32;
        let (mut worst1, mut worst3) = (0.0f32, 0.0f32);
        for (i, &fi) in f.iter().enumerate() {
            if !g.navigable[i] {
                assert!(fi.is_infinite());
                continue;
            }
            let q = g.cell_centre(i);
            let e = ((q[0] - s[0]).powi(2) + (q[1] - s[1]).powi(2)).sqrt();
            if e > 0.5 {
                worst = worst.max((fi - e).abs() / e);
            }
            if e > 1.0 {
                worst1 = worst1.max((fi - e).abs() / e);
            }
            if e > 3.0 {
                worst3 = worst3.max((fi - e).abs() / e);
            }
        }
        assert!(
            worst < 0.02 && worst1 < 0.02 && worst3 < 0.01,
            "relative error {worst} {worst1} {worst3}"
        );
        let p = [5.0, 3.0];
        let d = distance_at(&g, &f, p);
        let e = ((p[0] - s[0]).powi(2) + (p[1] - s[1]).powi(2)).sqrt();
        assert!((d - e).abs() / e < 0.02, "{d} vs {e}");
        // Along an axis the field is exact.
        let q = [s[0] + 2.0, s[1]];
        assert!((distance_at(&g, &f, q) - 2.0).abs() < 1e-4);
    }

    #[test]
    fn walls_make_detours() {
        // A partition wall from y = 0 to y = 3 at x = 3 (gap of 1 m at the top).
        let m = crate::navgrid::tests::room(&[([2.95, 0.0, 0.0], [3.05, 3.0, 2.5])]);
        let g = NavGrid::build(&m, NavGridConfig::default());
        let src = g.index_of([1.5, 1.0]).expect("cell");
        let f = distance_field(&g, &[src]);
        let d = distance_at(&g, &f, [4.5, 1.0]);
        // Around the end of the wall (agent radius 0.18 + half wall): ≥ 2 * hypot(1.5, 2.25).
        assert!(d > 5.0 && d < 6.0, "detour {d}");
        assert!(distance_at(&g, &f, [-5.0, 1.0]).is_infinite());
    }
}
