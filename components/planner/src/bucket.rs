//! The FMM narrow band as a cyclic bucket queue with exact ordering.
//!
//! FMM is monotone and its band is narrow: every tentative value pushed lies in `[T, T + 2]`,
//! T = the value last popped (first order: t <= min(a, b) + 1 <= T + 1; second order a little
//! more). So the band fits in a ring of `BUCKETS` buckets of width `1 / SCALE` cells covering
//! `BUCKETS / SCALE = 8` cells, with a bitmap of the non-empty buckets. Each bucket is a singly
//! linked list threaded through one append-only entry pool: a push writes the next pool slot
//! (sequential memory) and a bucket head; a pop walks to the first non-empty bucket and unlinks
//! its smallest entry (a bucket holds one or two entries), so the order is exactly that of a
//! binary heap, without its log-depth sift and with the entries it reads written moments
//! before (cache-warm). Values below T (f32 rounding) go to the current bucket, values beyond
//! the ring (never seen for the eikonal updates) to its last bucket. Stale entries (a cell
//! pushed again with a lower value) are skipped by the caller (lazy deletion). The pool and
//! tables are kept between solves.

const BUCKETS: usize = 8192;
const MASK: u64 = BUCKETS as u64 - 1;
const SCALE: f32 = 1024.0;
const WORDS: usize = BUCKETS / 64;
const NIL: u32 = u32::MAX;

#[derive(Debug, Clone, Copy)]
struct Entry {
    value: f32,
    cell: u32,
    next: u32,
}

#[derive(Debug, Clone)]
pub(crate) struct BucketQueue {
    heads: Vec<u32>,
    pool: Vec<Entry>,
    /// Bit b set = bucket b is non-empty.
    nonempty: Vec<u64>,
    /// Absolute index of the current bucket (value * SCALE, floored).
    cur: u64,
    len: usize,
}

impl Default for BucketQueue {
    fn default() -> Self {
        BucketQueue {
            heads: vec![NIL; BUCKETS],
            pool: Vec::new(),
            nonempty: vec![0; WORDS],
            cur: 0,
            len: 0,
        }
    }
}

impl BucketQueue {
    pub fn clear(&mut self) {
        self.heads.fill(NIL);
        self.pool.clear();
        self.nonempty.fill(0);
        self.cur = 0;
        self.len = 0;
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Pushes a non-negative value.
    #[inline(always)]
    pub fn push(&mut self, dist: f32, idx: usize) {
        let q = ((dist * SCALE) as u64).clamp(self.cur, self.cur + MASK);
        let b = (q & MASK) as usize;
        let slot = self.pool.len() as u32;
        self.pool.push(Entry {
            value: dist,
            cell: idx as u32,
            next: self.heads[b],
        });
        self.heads[b] = slot;
        self.nonempty[b / 64] |= 1 << (b % 64);
        self.len += 1;
    }

    /// Pops an entry with the smallest value.
    #[inline(always)]
    pub fn pop(&mut self) -> Option<(f32, usize)> {
        if self.len == 0 {
            return None;
        }
        let b = self.next_nonempty();
        // Walk the bucket's list for its smallest entry, remembering its predecessor.
        let head = self.heads[b];
        let (mut best, mut best_prev) = (head, NIL);
        let mut best_v = self.pool.get(head as usize)?.value;
        let (mut prev, mut at) = (head, self.pool[head as usize].next);
        while at != NIL {
            let e = self.pool[at as usize];
            if e.value < best_v {
                best_v = e.value;
                best = at;
                best_prev = prev;
            }
            prev = at;
            at = e.next;
        }
        let e = self.pool[best as usize];
        if best_prev == NIL {
            self.heads[b] = e.next;
        } else {
            self.pool[best_prev as usize].next = e.next;
        }
        if self.heads[b] == NIL {
            self.nonempty[b / 64] &= !(1 << (b % 64));
        }
        self.len -= 1;
        Some((e.value, e.cell as usize))
    }

    /// Advances `cur` to the first non-empty bucket at or after it (ring order); len > 0.
    #[inline(always)]
    fn next_nonempty(&mut self) -> usize {
        let start = (self.cur & MASK) as usize;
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
        let b = w * 64 + word.trailing_zeros().min(63) as usize;
        // Ring distance from start to b, added to the absolute index.
        self.cur += ((b + BUCKETS - start) % BUCKETS) as u64;
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_exact_order() {
        let mut q = BucketQueue::default();
        let mut out = vec![];
        for (i, d) in [3.0f32, 0.0, 7.5, 1.25, 1.2501, 1.2499].into_iter().enumerate() {
            q.push(d, i);
        }
        out.push(q.pop().expect("non-empty").0);
        q.push(2.0, 9);
        q.push(0.0, 10);
        while let Some((d, _)) = q.pop() {
            out.push(d);
        }
        assert_eq!(out, vec![0.0, 0.0, 1.2499, 1.25, 1.2501, 2.0, 3.0, 7.5]);
        assert_eq!(q.len(), 0);
        q.clear();
        assert!(q.pop().is_none());
        // Far values still come out (from the ring's last bucket), in order after the rest.
        q.push(100.0, 1);
        q.push(0.5, 2);
        assert_eq!(q.pop().map(|p| p.1), Some(2));
        assert_eq!(q.pop().map(|p| p.1), Some(1));
        // Many entries in one bucket: smallest first, whatever the push order.
        q.clear();
        for (i, d) in [0.30f32, 0.3003, 0.3001, 0.3002].into_iter().enumerate() {
            q.push(d, i);
        }
        let order: Vec<usize> = std::iter::from_fn(|| q.pop().map(|p| p.1)).collect();
        assert_eq!(order, vec![0, 2, 3, 1]);
    }
}
