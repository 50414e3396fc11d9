//! The FMM narrow band as an "untidy" cyclic bucket queue (Yatziv, Bartesaghi & Sapiro 2006).
//!
//! Keys are quantised to buckets of width `1 / SCALE` cells and a bucket is popped in LIFO
//! order, so a pop returns a cell whose tentative value is within `1 / SCALE` of the band's
//! minimum instead of exactly the minimum. Yatziv et al. show the extra error is bounded by
//! the bucket width; at `1 / 32` cell it is far below the first-order scheme's own error
//! (measured against scikit-fmm on the 480x480 comparison grids: mean relative difference
//! about 2e-6, against 1e-7 with an exact queue; the `fmm` unit tests check it against the
//! exactly ordered `crate::bucket::BucketQueue`). In return a push is a few stores, a pop
//! needs no search inside its bucket, and a lowered value that stays in its bucket needs no
//! second entry. Coarser buckets mispredict fewer branches (fewer bucket changes).
//!
//! The band is narrow (every pushed value lies in `[T, T + 2]`, T = the last popped value), so
//! a ring of `BUCKETS` buckets covering `BUCKETS / SCALE = 128` cells holds it, with a bitmap
//! of the non-empty buckets. Buckets are singly linked lists threaded through one entry pool
//! (reset whenever the band empties). Values below the current bucket (rounding) go to the
//! current bucket, values beyond the ring (never produced by the eikonal updates) to its last
//! bucket. Stale entries are skipped by the caller (lazy deletion). The solver's hot loop
//! (`march.rs`) works on these fields directly; [`BandQueue::push`] seeds the sources.

pub(super) const BUCKETS: usize = 4096;
pub(super) const MASK: i64 = BUCKETS as i64 - 1;
/// Buckets per cell of distance.
pub(super) const SCALE: f32 = 32.0;
pub(super) const WORDS: usize = BUCKETS / 64;
pub(super) const NIL: u32 = u32::MAX;

#[derive(Debug, Clone)]
pub(crate) struct BandQueue {
    /// Fixed-size tables: masked bucket indices need no bounds checks.
    pub(super) heads: Box<[u32; BUCKETS]>,
    /// (cell, next entry) per pushed entry.
    pub(super) pool: Vec<[u32; 2]>,
    /// Bit b set = bucket b is non-empty.
    pub(super) nonempty: [u64; WORDS],
    /// Absolute index of the current bucket (value * SCALE, floored).
    pub(super) cur: i64,
    pub(super) len: usize,
}

impl Default for BandQueue {
    fn default() -> Self {
        BandQueue {
            heads: Box::new([NIL; BUCKETS]),
            pool: Vec::new(),
            nonempty: [0; WORDS],
            cur: 0,
            len: 0,
        }
    }
}

impl BandQueue {
    pub fn clear(&mut self) {
        if self.len > 0 {
            self.heads.fill(NIL);
            self.nonempty.fill(0);
        }
        self.pool.clear();
        self.cur = 0;
        self.len = 0;
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Pushes a cell with a non-negative key (NaN goes to the current bucket).
    #[inline(always)]
    pub fn push(&mut self, value: f32, cell: u32) {
        // f32 -> i64 saturates (NaN -> 0); the clamp keeps the bucket inside the ring.
        let q = ((value * SCALE) as i64).clamp(self.cur, self.cur + MASK);
        let b = (q & MASK) as usize;
        let slot = self.pool.len() as u32;
        self.pool.push([cell, self.heads[b]]);
        self.heads[b] = slot;
        self.nonempty[b / 64] |= 1 << (b % 64);
        self.len += 1;
    }

    /// Pops a cell of the lowest non-empty bucket (the most recently pushed one there). The
    /// reference for the fused loop in `march.rs`, which does the same on the fields directly.
    #[cfg(test)]
    pub fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        let mut b = (self.cur & MASK) as usize;
        if self.heads[b] == NIL {
            b = self.next_nonempty(b);
        }
        let [cell, next] = *self.pool.get(self.heads[b] as usize)?;
        self.heads[b] = next;
        if next == NIL {
            self.nonempty[b / 64] &= !(1 << (b % 64));
        }
        self.len -= 1;
        if self.len == 0 {
            self.pool.clear();
        }
        Some(cell)
    }

    /// Advances `cur` from bucket `start` (empty) to the next non-empty one (ring order); len > 0.
    #[cfg(test)]
    fn next_nonempty(&mut self, start: usize) -> usize {
        let (mut w, bit) = (start / 64, start % 64);
        let mut word = self.nonempty[w] & (!0u64 << bit);
        let mut steps = 0;
        while word == 0 {
            w = (w + 1) % WORDS;
            word = self.nonempty[w];
            steps += 1;
            if steps > WORDS {
                break; // unreachable while len > 0
            }
        }
        let b = (w * 64 + word.trailing_zeros().min(63) as usize) % BUCKETS;
        self.cur += ((b + BUCKETS - start) % BUCKETS) as i64;
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_within_one_bucket_of_the_minimum() {
        let mut q = BandQueue::default();
        let mut pushed = vec![3.0f32, 0.0, 7.5, 1.25, 1.2501, 1.2499, 0.3, 0.3001];
        for (i, &d) in pushed.iter().enumerate() {
            q.push(d, i as u32);
        }
        assert_eq!(q.len(), pushed.len());
        let mut last = -1.0f32;
        let mut seen = vec![];
        while let Some(c) = q.pop() {
            let d = pushed[c as usize];
            assert!(d >= last - 1.0 / SCALE, "popped {d} after {last}");
            last = last.max(d);
            seen.push(c);
        }
        seen.sort_unstable();
        assert_eq!(seen, (0..pushed.len() as u32).collect::<Vec<_>>());
        // Interleaved pushes after pops, a far value and a value below the current bucket.
        q.clear();
        q.push(2.0, 0);
        q.push(100.0, 1);
        assert_eq!(q.pop(), Some(0));
        q.push(1.9, 2); // below the current bucket: comes out next
        q.push(2.5, 3);
        assert_eq!(q.pop(), Some(2));
        assert_eq!(q.pop(), Some(3));
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), None);
        pushed.clear();
    }
}
