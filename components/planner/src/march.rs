//! The FMM march fused with the untidy band ([`super::band::BandQueue`]): the same steps as
//! the generic `march` in `fmm.rs` (pop, freeze, upwind-update the open neighbours, push), with
//! the band's ring state held in locals so that the hot loop keeps it in registers. This is
//! the solver's default path; [`march_exact`] is the same march on the exactly ordered queue.

use super::band::{BandQueue, BUCKETS, MASK, NIL, SCALE, WORDS};
use super::watch::Watch;
use super::{is_open, update1, update2};
use crate::bucket::BucketQueue;
use crate::fmm::FmmStats;

/// Runs the march on `cell` (padded layout, stride `s`) from the band `q`; with a watch, stops
/// as soon as every watched cell is final, leaving the band and the unfrozen cells as they
/// are (returns `true` then), so that a second call carries on exactly where it stopped.
pub(super) fn march_untidy<const SECOND: bool>(
    cell: &mut [f32],
    s: usize,
    q: &mut BandQueue,
    mut watch: Option<&mut Watch>,
) -> (FmmStats, bool) {
    let (mut reachable, mut pushes) = (0usize, 0usize);
    let mut next_check = if watch.is_some() { 0.0 } else { f32::INFINITY };
    let heads: &mut [u32; BUCKETS] = &mut q.heads;
    let nonempty: &mut [u64; WORDS] = &mut q.nonempty;
    // The pool is used as storage up to `top` (its length is its capacity), so that a push is
    // a store: one check per pop keeps room for the (at most 4) pushes that follow.
    let pool = &mut q.pool;
    let mut top = pool.len();
    pool.resize(pool.capacity().max(top + 1024), [0, NIL]);
    let (mut cur, mut len) = (q.cur, q.len);
    // Interior cells (the only ones ever pushed) lie in lo..hi; every index read from one is
    // within 2 * s of it and so inside `cell`. The range test on each popped index makes that
    // hold for any entry, which is what the unchecked reads rely on.
    let (lo, hi) = (2 * s, cell.len().saturating_sub(2 * s));
    let mut partial = false;
    while len > 0 {
        // Pop: the current bucket, else the next non-empty one in ring order.
        let mut b = (cur & MASK) as usize;
        if heads[b] == NIL {
            let (mut w, bit) = (b / 64, b % 64);
            let mut word = nonempty[w] & (!0u64 << bit);
            let mut steps = 0;
            while word == 0 && steps <= WORDS {
                w = (w + 1) % WORDS;
                word = nonempty[w];
                steps += 1;
            }
            let nb = (w * 64 + word.trailing_zeros().min(63) as usize) % BUCKETS;
            cur += ((nb + BUCKETS - b) % BUCKETS) as i64;
            b = nb;
        }
        let Some(&[i, next]) = pool.get(heads[b] as usize) else {
            break; // unreachable while len > 0 (every bucket head is a pool entry)
        };
        heads[b] = next;
        if next == NIL {
            nonempty[b / 64] &= !(1 << (b % 64));
        }
        len -= 1;
        let i = i as usize;
        if !(lo..hi).contains(&i) {
            continue; // never pushed by the solver; keeps the reads below in bounds
        }
        // SAFETY: lo <= i < hi (checked above), so i, i +- 1, i +- s index `cell`.
        let x = unsafe { *cell.get_unchecked(i) };
        if !is_open(x) {
            continue; // already frozen: a stale entry (lazy deletion)
        }
        let t = -x;
        if top + 5 > pool.len() {
            grow(pool);
        }
        if t >= next_check {
            if let Some(w) = watch.as_deref_mut() {
                if w.done(cell) {
                    // Put the entry back, so that a resumed march carries on exactly here.
                    pool[top] = [i as u32, heads[b]];
                    heads[b] = top as u32;
                    top += 1;
                    nonempty[b / 64] |= 1 << (b % 64);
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
        // Relax the four neighbours (unrolled).
        macro_rules! relax {
            ($n:expr) => {{
                let n: usize = $n;
                // SAFETY: n is within s of i and lo <= i < hi.
                let y = unsafe { *cell.get_unchecked(n) };
                // Frozen or blocked: no update (saves the square root).
                if is_open(y) {
                    let v = if SECOND {
                        update2(cell, n, s)
                    } else {
                        // SAFETY: n +- 1 and n +- s are within 2 * s of i, lo <= i < hi.
                        unsafe { update1(cell, n, s) }
                    };
                    // Open cells hold minus their tentative value.
                    if v < -y {
                        // SAFETY: as for the read of y.
                        unsafe { *cell.get_unchecked_mut(n) = -v };
                        // Push: bucket floor(v * SCALE), kept inside the ring ahead of `cur`.
                        let qb = ((v * SCALE) as i64).max(cur).min(cur + MASK);
                        // Already queued in that very bucket (pushed unclamped with the old
                        // value, floor(old * SCALE) = qb >= cur): the entry stays valid.
                        if ((-y) * SCALE) as i64 != qb {
                            let nb = (qb & MASK) as usize;
                            pool[top] = [n as u32, heads[nb]];
                            heads[nb] = top as u32;
                            top += 1;
                            nonempty[nb / 64] |= 1 << (nb % 64);
                            len += 1;
                            pushes += 1;
                        }
                    }
                }
            }};
        }
        relax!(i - 1);
        relax!(i + 1);
        relax!(i - s);
        relax!(i + s);
    }
    pool.truncate(top);
    let stats = FmmStats { reachable, pushes };
    if len == 0 {
        pool.clear();
    }
    (q.cur, q.len) = (cur, len);
    (stats, partial)
}

/// Doubles the pool's storage (kept between solves, so this happens only while warming up).
#[cold]
#[inline(never)]
fn grow(pool: &mut Vec<[u32; 2]>) {
    let n = pool.len().max(1024);
    pool.resize(2 * n, [0, NIL]);
}

/// Distance between two early-exit checks of the watched window, cells.
pub(super) const CHECK_EVERY: f32 = 1.0;

/// The march: pops the band, freezes, updates the open neighbours (Sethian 1996). With a
/// watch, stops once every watched cell is final (checked each time the front has advanced
/// by [`CHECK_EVERY`]), leaving the band as it was, and returns `true` for such a stop.
pub(super) fn march_exact<const SECOND: bool>(
    cell: &mut [f32],
    s: usize,
    band: &mut BucketQueue,
    mut watch: Option<&mut Watch>,
) -> (FmmStats, bool) {
    let mut stats = FmmStats::default();
    let mut next_check = if watch.is_some() { 0.0 } else { f32::INFINITY };
    // Interior cells (the only ones ever pushed) lie in lo..hi; every index read from one is
    // within 2 * s of it and so inside `cell`. The range test below makes that hold for any
    // popped index, which is what the unchecked reads rely on.
    let (lo, hi) = (2 * s, cell.len().saturating_sub(2 * s));
    while let Some((_, i)) = band.pop() {
        if !(lo..hi).contains(&i) {
            continue; // never pushed by this solver; keeps the reads below in bounds
        }
        // SAFETY: lo <= i < hi (checked above), so i, i +- 1 and i +- s index `cell`.
        let x = unsafe { *cell.get_unchecked(i) };
        if !is_open(x) {
            continue; // already frozen: a stale entry (lazy deletion)
        }
        let t = -x;
        if t >= next_check {
            if let Some(w) = watch.as_deref_mut() {
                if w.done(cell) {
                    // Put the cell back, so that a resumed march carries on exactly here.
                    band.push(t, i);
                    return (stats, true);
                }
            }
            next_check = t + CHECK_EVERY;
        }
        // SAFETY: as for the read of x.
        unsafe { *cell.get_unchecked_mut(i) = t }; // freeze at its tentative value
        stats.reachable += 1;
        for n in [i - 1, i + 1, i - s, i + s] {
            // SAFETY: n is within s of i, lo <= i < hi, see above.
            let y = unsafe { *cell.get_unchecked(n) };
            if !is_open(y) {
                continue; // frozen or blocked: no update (saves the square root)
            }
            let v = if SECOND {
                update2(cell, n, s)
            } else {
                // SAFETY: n +- 1 and n +- s are within 2 * s of i, lo <= i < hi.
                unsafe { update1(cell, n, s) }
            };
            // Open cells hold minus their tentative value.
            if v < -y {
                // SAFETY: as for the read of y.
                unsafe { *cell.get_unchecked_mut(n) = -v };
                band.push(v, n);
                stats.pushes += 1;
            }
        }
    }
    (stats, false)
}
