//! Upwind eikonal updates of one open cell `n` from its frozen neighbours.
//!
//! Cell codes are those of [`crate::fmm`]: frozen finite `>= +0.0`, open sign bit set, blocked
//! +inf. So the frozen value of a cell (+inf when it is not frozen) is the cell itself unless
//! its sign bit is set, and an upwind update may read blocked cells as they are.

/// Bit pattern of +inf: the bits of every frozen value are below it, every open code above.
const INF_BITS: u32 = 0x7f80_0000;

/// Padded-grid indices of the four neighbours of `i` (row stride `s`).
#[inline(always)]
pub(super) fn neighbours(i: usize, s: usize) -> [usize; 4] {
    [i - 1, i + 1, i - s, i + s]
}

/// Reads cell `j` as bits.
///
/// # Safety
/// `j < cell.len()`.
#[inline(always)]
unsafe fn bits(cell: &[f32], j: usize) -> u32 {
    // SAFETY: the caller guarantees j is in bounds.
    unsafe { cell.get_unchecked(j) }.to_bits()
}

/// The frozen value of cell `j`, +inf for open or blocked cells.
///
/// # Safety
/// `j < cell.len()`.
#[inline(always)]
unsafe fn frozen(cell: &[f32], j: usize) -> f32 {
    // SAFETY: the caller guarantees j is in bounds.
    f32::from_bits(unsafe { bits(cell, j) }.min(INF_BITS))
}

/// The smaller of two values, `b` when either is NaN (one `minss`; `f32::min` adds NaN fix-ups).
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// The larger of two values, `a` when either is NaN (one `maxss`).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a < b {
        b
    } else {
        a
    }
}

/// First-order update (Sethian 1996: max(D^-x T, -D^+x T, 0)^2 + max(D^-y T, -D^+y T, 0)^2 = 1,
/// h = 1) of cell `n`.
///
/// # Safety
/// `s <= n` and `n + s < cell.len()` (it reads `n +- 1` and `n +- s`; `s >= 1`).
#[inline(always)]
pub(super) unsafe fn first(cell: &[f32], n: usize, s: usize) -> f32 {
    // The bits of frozen values order like the values, every open code is above +inf's: an
    // integer minimum per axis, capped at +inf, is the axis's smallest frozen value.
    // SAFETY: the caller guarantees n +- 1 and n +- s are in bounds.
    let axis = |p: usize, q: usize| unsafe { f32::from_bits(bits(cell, p).min(bits(cell, q)).min(INF_BITS)) };
    let (a, b) = (axis(n - 1, n + 1), axis(n - s, n + s));
    let (a, b) = (fmin(a, b), fmax(a, b));
    // Two sides when b - a < 1: T = (a + b + sqrt(2 - (b - a)^2)) / 2; else one side:
    // T = a + 1, which is the same formula at b - a = 1. So the gap is clamped to 1 (also for
    // b = inf, and for a = b = inf, where the NaN gap becomes 1 and T stays inf), and T is
    // written relative to a: no branch, and f32 keeps its precision far from the source.
    let d = fmin(b - a, 1.0);
    a + 0.5 * (d + (2.0 - d * d).sqrt())
}

/// Second-order update (scikit-fmm's scheme) of cell `n`: on each axis the one-sided
/// difference (3T - 4T1 + T2) / 2 where the second upwind cell is frozen and not larger than
/// the first, else first order; then sum_k w_k (T - v_k)^2 = 1 over the upwind axes, solved
/// relative to the smaller value (T = v1 + x) so that f32 keeps its precision. (A branch-free
/// version was measured slower: the early returns skip the square root and the division.)
///
/// # Safety
/// `2 * s <= n` and `n + 2 * s < cell.len()` (it reads `n +- 1`, `n +- 2`, `n +- s`, `n +- 2s`).
#[inline(always)]
pub(super) unsafe fn second(cell: &[f32], n: usize, s: usize) -> f32 {
    // (weight, value) of one axis: weight 0 = no frozen neighbour on it.
    let axis = |step: usize| {
        // SAFETY: step <= s, so n +- 2 * step is in bounds (caller).
        let (m1, p1) = unsafe { (frozen(cell, n - step), frozen(cell, n + step)) };
        let left = m1 <= p1;
        let v1 = fmin(m1, p1);
        let far = if left { n - 2 * step } else { n + 2 * step };
        // SAFETY: as above.
        let v2 = unsafe { frozen(cell, far) };
        let finite = v1 < f32::INFINITY;
        if v2 <= v1 && finite {
            (2.25, (4.0 * v1 - v2) / 3.0)
        } else if finite {
            (1.0, v1)
        } else {
            (0.0, f32::INFINITY)
        }
    };
    let ((wa, va), (wb, vb)) = (axis(1), axis(s));
    let ((w1, v1), (w2, v2)) = if va <= vb {
        ((wa, va), (wb, vb))
    } else {
        ((wb, vb), (wa, va))
    };
    // One axis: w1 (T - v1)^2 = 1 (w1 = 0 only with no frozen neighbour: +inf).
    let t1 = v1 + if w1 == 2.25 { 1.0 / 1.5 } else { 1.0 };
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
