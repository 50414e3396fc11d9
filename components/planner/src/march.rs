//! The FMM march (Sethian 1996) fused with the narrow band ([`super::band::BandQueue`]): pop,
//! freeze, upwind-update the open neighbours, push. The band's cursor lives in locals so that
//! the hot loop keeps it in registers.
//!
//! What was measured on the 480x480 comparison grids (the reasons for this shape):
//! * branches where they are well predicted or save work: a frozen or blocked neighbour is
//!   skipped before its update. Branch-free variants (all four updates, a store to a scratch
//!   cell or of the unchanged value, a push that always writes and advances the bucket length
//!   by 0 or 1) ran about twice slower: they chain each pop to the previous pop's square
//!   roots through memory, where predicted branches let the CPU run several pops ahead;
//! * no test whether a lowered cell is already queued in the bucket of its new value: that
//!   test mispredicts more than the extra (stale) entry costs (23 % faster without it);
//! * LIFO inside a bucket (FIFO, or sorting a bucket by index, was slower);
//! * not pushing a first-reached cell that a lower band neighbour will relax again (one push
//!   per cell instead of two) was slower too: that test mispredicts about half the time;
//! * relaxing in the frame of the cell's parent (skip it, then ahead, then across) cut the
//!   mispredictions by a third but gained under 3 % first order and lost second order;
//! * the update itself has no data-dependent branch (`upwind.rs`).

use super::band::{bucket_of, pop, BandOrder, BandQueue, BUCKETS, MASK};
use super::is_open;
use super::upwind::{first, neighbours, second};
use super::watch::Watch;
use crate::fmm::FmmStats;

/// Distance between two early-exit checks of the watched window, cells.
pub(super) const CHECK_EVERY: f32 = 1.0;

/// Runs the march on `cell` (padded layout, stride `s`, a blocked border of at least 3 cells)
/// from the band `q` (its pop rule: `EXACT`). With a watch, stops as soon as every watched
/// cell is final, leaving the band and the unfrozen cells as they are (returns `true` then),
/// so that a second call carries on exactly where it stopped.
pub(super) fn march<const SECOND: bool, const EXACT: bool>(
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
        let key = |c: u32| match cell.get(c as usize) {
            Some(&x) if is_open(x) => -x,
            _ => -1.0, // frozen (a stale entry): out first
        };
        let Some(i) = pop(buckets, &mut cur, mask, len, EXACT, key) else {
            break;
        };
        len -= 1;
        let i = i as usize;
        if !(lo..hi).contains(&i) {
            continue; // never pushed by the solver; keeps the accesses below in bounds
        }
        // SAFETY: lo <= i < hi (checked above).
        let x = unsafe { *cell.get_unchecked(i) };
        if !is_open(x) {
            continue; // already frozen: a stale entry (lazy deletion)
        }
        let t = -x;
        if t >= next_check {
            if let Some(w) = watch.as_deref_mut() {
                if w.done(cell) {
                    // Put the entry back, so that a resumed march carries on exactly here.
                    buckets[(cur & mask & MASK) as usize].push(i as u32);
                    len += 1;
                    partial = true;
                    break;
                }
            }
            next_check = t + CHECK_EVERY;
        }
        // SAFETY: as for the read of x.
        unsafe { *cell.get_unchecked_mut(i) = t }; // freeze at its tentative value
        reachable += 1;
        // Relax the four neighbours (unrolled: a loop over them mispredicts its exit).
        macro_rules! relax {
            ($n:expr) => {{
                let n: usize = $n;
                // SAFETY: n is within s of i and lo <= i < hi.
                let y = unsafe { *cell.get_unchecked(n) };
                // Frozen or blocked: no update (saves the square root), and no store: a
                // store of an unchanged value would still make the next pops' reads of this
                // cell wait for this update (measured: twice slower).
                if is_open(y) {
                    let v = if SECOND {
                        // SAFETY: n is within s of i, so n +- 2 * s is within 3 * s of i: in bounds.
                        unsafe { second(cell, n, s) }
                    } else {
                        // SAFETY: n +- s is within 2 * s of i: in bounds.
                        unsafe { first(cell, n, s) }
                    };
                    // Open cells hold minus their tentative value (-inf: not reached yet).
                    if v < -y {
                        // SAFETY: as for the read of y.
                        unsafe { *cell.get_unchecked_mut(n) = -v };
                        // Always a new entry, even when the old one is in the same bucket: the
                        // test for that mispredicts more than the duplicate costs (measured
                        // 23 % slower); the old entry is skipped as stale.
                        let qb = bucket_of(v, scale).clamp(cur, cur + mask);
                        buckets[(qb & mask & MASK) as usize].push(n as u32);
                        len += 1;
                        pushes += 1;
                    }
                }
            }};
        }
        let [w, e, n, so] = neighbours(i, s);
        relax!(w);
        relax!(e);
        relax!(n);
        relax!(so);
    }
    (q.cur, q.len) = (cur, len);
    (FmmStats { reachable, pushes }, partial)
}
