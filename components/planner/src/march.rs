//! The FMM march (Sethian 1996) fused with the narrow band ([`super::band::BandQueue`]): pop,
//! freeze, upwind-update the open neighbours, push. The band's cursor lives in locals so that
//! the hot loop keeps it in registers, and the loop has no call in it (the early-exit check
//! of a watched window runs outside it).
//!
//! Per popped cell:
//! * first order on x86_64 (the default): the four neighbours' updates in one SSE pass
//!   (`upwind::first4`), in a build of the loop with SSE4.1 where the CPU has it;
//! * one branch per neighbour, on whether it is open. It resolves as soon as the load does.
//!   An open neighbour is then lowered to its update where that is smaller, without a second
//!   branch that would wait for the square root (the update nearly always is smaller);
//! * its entry is kept only where no open cell across it has a smaller tentative value
//!   (`relax!`). That cell freezes first and relaxes the neighbour again, which pushes it
//!   then. So a cell gets about one entry instead of two, and a pop is rarely stale. The push
//!   is branch-free (written always, counted where kept), since that test is a coin toss.
//!
//! On the comparison grids (first order) a solve takes 0.70 to 0.79 of the time of the
//! previous version (scalar updates, two branches and two entries per cell): four runs of
//! `benches/fmm_ab.py`, which alternates the two builds.
//!
//! The variants measured and not kept are listed in `docs/fmm.md`.

#[cfg(not(target_arch = "x86_64"))]
use super::band::bucket_of;
use super::band::{pop, BandOrder, BandQueue, BUCKETS, MASK};
use super::is_open;
#[cfg(target_arch = "x86_64")]
use super::upwind::first4;
use super::upwind::fmin;
use super::upwind::{first, neighbours, second, tentative};
use super::watch::Watch;
use crate::fmm::FmmStats;

/// Distance between two early-exit checks of the watched window, cells.
pub(super) const CHECK_EVERY: f32 = 1.0;

/// Runs the march on `cell` (padded layout, stride `s`, a blocked border of at least 3 cells)
/// from the band `q` (its pop rule: `EXACT`). With a watch, stops as soon as every watched
/// cell is final, leaving the band and the unfrozen cells as they are (returns `true` then),
/// so that a second call carries on exactly where it stopped. With `sse41` (from
/// [`has_sse41`]: nearly all x86_64 CPUs) it runs a build of the loop that uses SSE4.1
/// ([`march_sse41`]); the values are the same either way.
pub(super) fn march<const SECOND: bool, const EXACT: bool>(
    cell: &mut [f32],
    s: usize,
    q: &mut BandQueue,
    watch: Option<&mut Watch>,
    sse41: bool,
) -> (FmmStats, bool) {
    #[cfg(target_arch = "x86_64")]
    if sse41 && has_sse41() {
        // SAFETY: the CPU has SSE4.1 (checked just above; std caches the detection).
        return unsafe { march_sse41::<SECOND, EXACT>(cell, s, q, watch) };
    }
    let _ = sse41;
    march_loop::<SECOND, EXACT, false>(cell, s, q, watch)
}

/// Whether the CPU has SSE4.1 (false off x86_64).
pub(super) fn has_sse41() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("sse4.1")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`march_loop`] with SSE4.1: the frozen minima of the updates as unsigned integer minima of
/// the cells' bits (`upwind::first4`). The same values as without it.
///
/// # Safety
/// The CPU must have SSE4.1.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse4.1")]
unsafe fn march_sse41<const SECOND: bool, const EXACT: bool>(
    cell: &mut [f32],
    s: usize,
    q: &mut BandQueue,
    watch: Option<&mut Watch>,
) -> (FmmStats, bool) {
    march_loop::<SECOND, EXACT, true>(cell, s, q, watch)
}

/// The march (see [`march`]); `SSE41`: the CPU has SSE4.1. Inlined into each build.
#[inline(always)]
fn march_loop<const SECOND: bool, const EXACT: bool, const SSE41: bool>(
    cell: &mut [f32],
    s: usize,
    q: &mut BandQueue,
    mut watch: Option<&mut Watch>,
) -> (FmmStats, bool) {
    let order = if EXACT {
        BandOrder::Exact
    } else {
        BandOrder::Untidy
    };
    let (scale, mask) = (order.scale(), order.mask());
    let buckets: &mut [Vec<u32>; BUCKETS] = &mut q.buckets;
    let (mut cur, mut len) = (q.cur, q.len);
    let (mut reachable, mut pushes) = (0usize, 0usize);
    let mut next_check = if watch.is_some() { 0.0 } else { f32::INFINITY };
    let mut partial = false;
    // Interior cells (the only ones ever pushed) lie in lo..hi; every index an update reads
    // is within 3 * s of the popped cell and so inside `cell`. The range test on each popped
    // index makes that hold for any entry, which is what the unchecked accesses rely on.
    let (lo, hi) = (3 * s, cell.len().saturating_sub(3 * s));
    loop {
        // The inner loop has no call in it (the watch check is out here), so that the
        // compiler keeps its state in registers.
        let limit = next_check;
        let stopped = loop {
            let key = |c: u32| match cell.get(c as usize) {
                Some(&x) if is_open(x) => -x,
                _ => -1.0, // frozen (a stale entry): out first
            };
            let Some(i) = pop(buckets, &mut cur, mask, len, EXACT, key) else {
                break None;
            };
            len -= 1;
            let i = i as usize;
            // lo <= i < hi, in one comparison.
            if i.wrapping_sub(lo) >= hi.saturating_sub(lo) {
                continue; // never pushed by the solver; keeps the accesses below in bounds
            }
            // SAFETY: lo <= i < hi (checked above).
            let x = unsafe { *cell.get_unchecked(i) };
            if !is_open(x) {
                continue; // already frozen: a stale entry (lazy deletion)
            }
            let t = -x;
            if t >= limit {
                break Some((i, t));
            }
            // SAFETY: as for the read of x.
            unsafe { *cell.get_unchecked_mut(i) = t }; // freeze at its tentative value
            reachable += 1;
            // Relaxes a neighbour (unrolled: a loop over the four mispredicts its exit). `$v`
            // is its upwind update and `$ahead` the smallest tentative value of the open cells
            // across it (+inf: none), both evaluated only where the neighbour is open.
            //
            // Frozen or blocked: no update (saves the square root) and no store: a store of an
            // unchanged value would still make the next pops' reads of this cell wait for this
            // update (measured: twice slower). That open test is the only branch, and it
            // resolves as soon as the load does. An open neighbour (minus its value: y, -inf
            // when not reached yet) is lowered to the update where that is smaller (nearly
            // always) without a branch that would wait for the square root.
            //
            // Its entry is kept only where no open cell across has a smaller tentative value:
            // that cell freezes first (its bucket comes no later) and relaxes the neighbour
            // again, which pushes it then (or skips it again for a cell smaller still, so the
            // chain ends at a cell in the band). About one entry per cell instead of two, so
            // few stale pops. The test is a coin toss, so the push is branch-free: the entry is
            // always written, and counted only where kept.
            //
            // Values past the ring are never produced (an update is at most 4/3 cell above the
            // popped value); one would wrap around (popped early; never out of bounds, the
            // index is masked).
            macro_rules! relax {
                ($n:expr, $v:expr, $ahead:expr) => {{
                    let n: usize = $n;
                    // SAFETY: n is within s of i and lo <= i < hi.
                    let y = unsafe { *cell.get_unchecked(n) };
                    if is_open(y) {
                        let v = fmin($v, -y);
                        // SAFETY: as for the read of y.
                        unsafe { *cell.get_unchecked_mut(n) = -v };
                        let keep = v <= $ahead; // (neither is NaN)
                        let qb = bucket_fast(v, scale).max(cur);
                        let bucket = &mut buckets[(qb & mask & MASK) as usize];
                        if bucket.len() == bucket.capacity() {
                            bucket.reserve(256);
                        }
                        // SAFETY: the bucket has room for one more entry (reserved above);
                        // the entry counts only where it is kept.
                        unsafe {
                            bucket.as_mut_ptr().add(bucket.len()).write(n as u32);
                            bucket.set_len(bucket.len() + usize::from(keep));
                        }
                        len += usize::from(keep);
                        pushes += usize::from(keep);
                    }
                }};
            }
            let [w, e, n, so] = neighbours(i, s);
            #[cfg(target_arch = "x86_64")]
            if !SECOND {
                // The four first-order updates at once (SSE; the same values as `first`).
                // SAFETY: lo <= i < hi, so i +- 2 * s is in bounds.
                let (v4, ahead) = unsafe { first4::<SSE41>(cell, i, s, t) };
                relax!(w, v4[0], ahead[0]);
                relax!(e, v4[1], ahead[1]);
                relax!(n, v4[2], ahead[2]);
                relax!(so, v4[3], ahead[3]);
                continue;
            }
            macro_rules! update {
                ($n:expr) => {
                    if SECOND {
                        // SAFETY: $n is within s of i, so $n +- 2 * s is within 3 * s of i.
                        unsafe { second(cell, $n, s) }
                    } else {
                        // SAFETY: $n +- s is within 2 * s of i: in bounds.
                        unsafe { first(cell, $n, s) }
                    }
                };
            }
            macro_rules! ahead {
                ($n:expr, $step:expr) => {
                    // SAFETY: $n +- $step (step 1 or s) is within 2 * s of i: in bounds.
                    unsafe { fmin(tentative(cell, $n - $step), tentative(cell, $n + $step)) }
                };
            }
            relax!(w, update!(w), ahead!(w, s));
            relax!(e, update!(e), ahead!(e, s));
            relax!(n, update!(n), ahead!(n, 1));
            relax!(so, update!(so), ahead!(so, 1));
        };
        let Some((i, t)) = stopped else {
            break;
        };
        // Put the entry back where it was popped from, so that it is popped again next: by
        // the march carried on below, or by a resumed one if the watched window is done.
        buckets[(cur & mask & MASK) as usize].push(i as u32);
        len += 1;
        if let Some(w) = watch.as_deref_mut() {
            if w.done(cell) {
                partial = true;
                break;
            }
        }
        next_check = t + CHECK_EVERY;
    }
    (q.cur, q.len) = (cur, len);
    (FmmStats { reachable, pushes }, partial)
}

/// floor(value * scale) elsewhere: [`bucket_of`] (negative values and NaN go to bucket 0, which
/// the caller's `max(cur)` lifts to the current one).
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn bucket_fast(value: f32, scale: f32) -> i64 {
    bucket_of(value, scale)
}

/// floor(value * scale) on x86_64: one `cvttss2si`, which gives `i64::MIN` for
/// NaN and for values past the i64 range (well defined, unlike an unchecked conversion), so
/// that the caller's `max(cur)` puts them in the current bucket.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn bucket_fast(value: f32, scale: f32) -> i64 {
    use core::arch::x86_64::{_mm_cvttss_si64, _mm_set_ss};
    // SAFETY: SSE is part of x86_64; the conversion is defined for every input.
    unsafe { _mm_cvttss_si64(_mm_set_ss(value * scale)) }
}
