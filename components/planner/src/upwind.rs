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

/// The tentative value of cell `j` where it is open (+inf where it is not reached yet), +inf
/// for frozen or blocked cells.
///
/// # Safety
/// `j < cell.len()`.
#[inline(always)]
pub(super) unsafe fn tentative(cell: &[f32], j: usize) -> f32 {
    // SAFETY: the caller guarantees j is in bounds.
    let x = unsafe { *cell.get_unchecked(j) };
    if x.is_sign_negative() {
        -x
    } else {
        f32::INFINITY
    }
}

/// The smaller of two values, `b` when either is NaN (one `minss`; `f32::min` adds NaN fix-ups).
#[inline(always)]
pub(super) fn fmin(a: f32, b: f32) -> f32 {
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
    (a + 0.5 * d) + 0.5 * (2.0 - d * d).sqrt()
}

/// First-order updates ([`first`]) of the four neighbours `[i - 1, i + 1, i - s, i + s]` of
/// cell `i`, which has just frozen at `t`, in one SSE pass over the diamond around `i` (the
/// four updates share their loads; one `sqrtps`). The same operations as [`first`] in the same
/// order, so the same values bit for bit. Also returns, per neighbour, the smallest tentative
/// value of the open cells across it (the two diagonal cells next to it), +inf where neither
/// is open or reached.
///
/// # Safety
/// `2 * s <= i` and `i + 2 * s < cell.len()`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) unsafe fn first4<const SSE41: bool>(
    cell: &[f32],
    i: usize,
    s: usize,
    t: f32,
) -> ([f32; 4], [f32; 4]) {
    use core::arch::x86_64::*;
    // SAFETY: the whole body. SSE2 is part of x86_64, and SSE4.1 is used only where the caller
    // says the CPU has it (SSE41); every index is within 2 * s of i, and the two 4-wide loads
    // at i -+ s - 1 end at i -+ s + 2 <= i + 2 * s (caller).
    unsafe {
        let p = cell.as_ptr();
        let inf = _mm_set1_ps(f32::INFINITY);
        let inf_bits = _mm_set1_epi32(INF_BITS as i32);
        let bits = |v: __m128| _mm_castps_si128(v);
        // The smaller frozen value of each lane pair, +inf where neither is frozen: with SSE4.1
        // an unsigned minimum of the bits capped at +inf's (as in `first`), else the frozen()
        // mapping (open codes, sign bit set, become +inf) and a float minimum.
        let min_frozen = |x: __m128, y: __m128| {
            if SSE41 {
                _mm_castsi128_ps(_mm_min_epu32(_mm_min_epu32(bits(x), bits(y)), inf_bits))
            } else {
                let frozen4 = |v: __m128| {
                    let open = _mm_castsi128_ps(_mm_srai_epi32::<31>(bits(v)));
                    _mm_or_ps(_mm_andnot_ps(open, v), _mm_and_ps(open, inf))
                };
                _mm_min_ps(frozen4(x), frozen4(y))
            }
        };
        // The axis through i: i itself (t) and the cell beyond each neighbour.
        let far = _mm_setr_ps(*p.add(i - 2), *p.add(i + 2), *p.add(i - 2 * s), *p.add(i + 2 * s));
        let along = min_frozen(_mm_set1_ps(t), far);
        // The other axis: the two diagonal cells next to each neighbour.
        let up = _mm_loadu_ps(p.add(i - s - 1)); // [nw, n, ne, _]
        let down = _mm_loadu_ps(p.add(i + s - 1)); // [sw, s, se, _]
        let diag = _mm_shuffle_ps::<0b10_00_10_00>(up, down); // [nw, ne, sw, se]
        let one = _mm_shuffle_ps::<0b10_00_01_00>(diag, diag); // [nw, ne, nw, sw]
        let other = _mm_shuffle_ps::<0b11_01_11_10>(diag, diag); // [sw, se, ne, se]
        let across = min_frozen(one, other);
        let a = _mm_min_ps(along, across);
        let b = _mm_max_ps(across, along); // fmax(along, across): `along` on ties
        let d = _mm_min_ps(_mm_sub_ps(b, a), _mm_set1_ps(1.0));
        let half = _mm_set1_ps(0.5);
        let root = _mm_sqrt_ps(_mm_sub_ps(_mm_set1_ps(2.0), _mm_mul_ps(d, d)));
        // (a + d / 2) + root / 2: two operations after the square root, not three.
        let v = _mm_add_ps(_mm_add_ps(a, _mm_mul_ps(half, d)), _mm_mul_ps(half, root));
        // The smallest tentative value among each neighbour's open cells across (+inf: none).
        // Flipping the sign bit turns an open code into its tentative value (-inf into +inf)
        // and a frozen or blocked one into a code above +inf's bits.
        let sign = _mm_set1_ps(-0.0);
        let tent = if SSE41 {
            let (x, y) = (bits(_mm_xor_ps(one, sign)), bits(_mm_xor_ps(other, sign)));
            _mm_castsi128_ps(_mm_min_epu32(_mm_min_epu32(x, y), inf_bits))
        } else {
            let open = _mm_castsi128_ps(_mm_srai_epi32::<31>(bits(diag)));
            let tent = _mm_or_ps(_mm_and_ps(open, _mm_xor_ps(diag, sign)), _mm_andnot_ps(open, inf));
            _mm_min_ps(
                _mm_shuffle_ps::<0b10_00_01_00>(tent, tent),
                _mm_shuffle_ps::<0b11_01_11_10>(tent, tent),
            )
        };
        let mut out = [0.0f32; 4];
        _mm_storeu_ps(out.as_mut_ptr(), v);
        let mut ahead = [0.0f32; 4];
        _mm_storeu_ps(ahead.as_mut_ptr(), tent);
        (out, ahead)
    }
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
