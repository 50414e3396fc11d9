//! The FMM narrow band: one cyclic bucket queue with two pop rules.
//!
//! FMM is monotone and its band is narrow: every tentative value pushed lies in `[T, T + 2]`,
//! T = the value last popped. So the band fits in a ring of buckets of width `1 / scale`
//! cells covering 8 cells of values ([`BandOrder::mask`]; a small ring keeps the buckets'
//! storage cache-warm). Each bucket is a vector of cell indices (kept between solves): a push
//! appends, a pop takes from the end, so consecutive pops read consecutive memory and the CPU
//! can run ahead (a linked list would make each pop wait for the previous one's load). An
//! entry holds no key: the key of a cell is its tentative value in the solver's cell array.
//! A cell whose value drops is pushed again; its old entry, popped after the cell froze, is
//! stale and skipped (lazy deletion).
//!
//! * [`BandOrder::Untidy`] (the default): buckets of 1/32 cell popped in LIFO order, so a pop
//!   returns a cell within 1/32 cell of the band's minimum (the "untidy priority queue" of
//!   Yatziv, Bartesaghi & Sapiro 2006, whose extra error is bounded by the bucket width). On
//!   the 480x480 comparison grids its distances differ from scikit-fmm's by about 1e-6
//!   (mean relative), as those of the exact order do; a unit test checks it against the
//!   exact order on random obstacle grids.
//! * [`BandOrder::Exact`]: buckets of 1/1024 cell, and a pop takes the bucket's entry with the
//!   smallest value (a bucket holds one or two entries): the pop order of a binary heap, i.e.
//!   Sethian's heap-ordered narrow band, without its log-depth sift.
//!
//! Values below the current bucket (f32 rounding) go to the current bucket. Values beyond the
//! ring are never produced by the eikonal updates (they are at most 4/3 cell above the
//! popped value); [`BandQueue::push`] (the sources) keeps them in the ring's last bucket, the
//! march's pushes would wrap them around (popped early; never out of bounds). The
//! march (`march.rs`) keeps the ring's cursor in locals and pops with [`pop`];
//! [`BandQueue::push`] seeds the sources.

/// Size of the bucket table (a power of two): the largest ring, that of the exact order.
pub(super) const BUCKETS: usize = 8192;
pub(super) const MASK: i64 = BUCKETS as i64 - 1;

/// Pop rule of the narrow band.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum BandOrder {
    /// Buckets of 1/32 cell, LIFO inside a bucket (Yatziv et al. 2006).
    Untidy,
    /// Buckets of 1/1024 cell, smallest value first: the order of a binary heap.
    Exact,
}

impl BandOrder {
    /// Buckets in use minus one (a power of two minus one, at most [`MASK`]): the ring covers
    /// 8 cells of values either way, so that the buckets' storage is reused often (cache-warm).
    pub fn mask(self) -> i64 {
        match self {
            BandOrder::Untidy => 255,
            BandOrder::Exact => MASK,
        }
    }

    /// Buckets per cell of distance.
    pub fn scale(self) -> f32 {
        match self {
            BandOrder::Untidy => 32.0,
            BandOrder::Exact => 1024.0,
        }
    }
}

/// The ring of buckets and its cursor.
#[derive(Debug, Clone)]
pub(crate) struct BandQueue {
    /// Fixed-size table: masked bucket indices need no bounds checks.
    pub(super) buckets: Box<[Vec<u32>; BUCKETS]>,
    /// Absolute index of the current bucket (value * scale, floored).
    pub(super) cur: i64,
    /// Entries in the band (stale ones included).
    pub(super) len: usize,
    pub(super) order: BandOrder,
}

impl Default for BandQueue {
    fn default() -> Self {
        BandQueue {
            buckets: Box::new(std::array::from_fn(|_| Vec::new())),
            cur: 0,
            len: 0,
            order: BandOrder::Untidy,
        }
    }
}

impl BandQueue {
    /// Empties the band (keeping the buckets' storage) and sets its pop rule.
    pub fn reset(&mut self, order: BandOrder) {
        if self.len > 0 {
            self.buckets.iter_mut().for_each(Vec::clear);
        }
        self.cur = 0;
        self.len = 0;
        self.order = order;
    }

    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Pushes a cell with a non-negative key.
    #[inline(always)]
    pub fn push(&mut self, value: f32, cell: u32) {
        push(&mut self.buckets, self.cur, self.order, value, cell);
        self.len += 1;
    }
}

/// Appends `cell` to the bucket of `value` (floor(value * scale), kept inside the ring ahead
/// of the current bucket `cur`); returns that absolute bucket index.
#[inline(always)]
pub(super) fn push(buckets: &mut [Vec<u32>; BUCKETS], cur: i64, order: BandOrder, value: f32, cell: u32) {
    // The clamp keeps the bucket inside the ring.
    let mask = order.mask();
    let q = bucket_of(value, order.scale()).clamp(cur, cur + mask);
    buckets[(q & mask & MASK) as usize].push(cell);
}

/// floor(value * scale) for a value >= 0 (negative values -> 0; NaN, +inf and values past
/// 2^62 / scale -> 2^62): one truncating conversion (`as` would add saturation and NaN
/// fix-ups).
#[inline(always)]
pub(super) fn bucket_of(value: f32, scale: f32) -> i64 {
    const TOP: f32 = (1u64 << 62) as f32;
    let x = value * scale;
    // `x < TOP` is false for NaN and +inf; `x > 0` false for NaN (already replaced) and -0.0.
    let x = if x < TOP { x } else { TOP };
    let x = if x > 0.0 { x } else { 0.0 };
    // SAFETY: x is finite and in [0, 2^62], so it fits an i64.
    unsafe { x.to_int_unchecked::<i64>() }
}

/// Pops a cell from the first non-empty bucket at or after the current one, advancing `cur`
/// to it; `None` only when the band is empty. Untidy: the bucket's last entry. Exact: its
/// entry with the smallest key (`key` maps a cell to its value, a stale entry's to a negative
/// number so that it leaves first).
#[inline(always)]
pub(super) fn pop<K: Fn(u32) -> f32>(
    buckets: &mut [Vec<u32>; BUCKETS],
    cur: &mut i64,
    mask: i64,
    len: usize,
    exact: bool,
    key: K,
) -> Option<u32> {
    if len == 0 {
        return None;
    }
    let mut b = (*cur & mask & MASK) as usize;
    if !exact {
        if let Some(c) = buckets[b].pop() {
            return Some(c);
        }
    }
    let mut steps = 0;
    while buckets[b].is_empty() {
        // len > 0: a non-empty bucket lies within one turn of the ring.
        steps += 1;
        if steps > BUCKETS {
            return None;
        }
        *cur += 1;
        b = (*cur & mask & MASK) as usize;
    }
    let bucket = &mut buckets[b];
    if exact && bucket.len() > 1 {
        let mut best = 0;
        let mut best_k = key(bucket[0]);
        for (k, &c) in bucket.iter().enumerate().skip(1) {
            let kc = key(c);
            if kc < best_k {
                (best, best_k) = (k, kc);
            }
        }
        Some(bucket.swap_remove(best))
    } else {
        bucket.pop()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pops everything with the given keys (cell index = key index).
    fn drain(q: &mut BandQueue, keys: &[f32]) -> Vec<u32> {
        let mut out = vec![];
        let exact = q.order == BandOrder::Exact;
        while let Some(c) = pop(&mut q.buckets, &mut q.cur, q.order.mask(), q.len, exact, |c| {
            keys[c as usize]
        }) {
            q.len -= 1;
            out.push(c);
        }
        out
    }

    #[test]
    fn untidy_pops_within_one_bucket_of_the_minimum() {
        let mut q = BandQueue::default();
        q.reset(BandOrder::Untidy);
        let keys = [3.0f32, 0.0, 7.5, 1.25, 1.2501, 1.2499, 0.3, 0.3001, 100.0];
        for (i, &d) in keys.iter().enumerate() {
            q.push(d, i as u32);
        }
        assert_eq!(q.len(), keys.len());
        let order = drain(&mut q, &keys);
        let mut last = -1.0f32;
        for &c in &order {
            let d = keys[c as usize];
            assert!(
                d >= last - 1.0 / BandOrder::Untidy.scale(),
                "popped {d} after {last}"
            );
            last = last.max(d);
        }
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..keys.len() as u32).collect::<Vec<_>>());
    }

    #[test]
    fn bucket_of_is_a_floor_and_never_out_of_range() {
        assert_eq!(bucket_of(0.0, 32.0), 0);
        assert_eq!(bucket_of(-0.0, 32.0), 0);
        assert_eq!(bucket_of(1.0 / 32.0, 32.0), 1);
        assert_eq!(bucket_of(2.999, 32.0), 95);
        assert_eq!(bucket_of(f32::INFINITY, 32.0), 1 << 62);
        assert_eq!(bucket_of(f32::NAN, 32.0), 1 << 62);
        assert_eq!(bucket_of(1e30, 1024.0), 1 << 62);
        assert_eq!(bucket_of(-5.0, 32.0), 0);
    }

    #[test]
    fn exact_pops_in_value_order() {
        let mut q = BandQueue::default();
        q.reset(BandOrder::Exact);
        let keys = [0.30f32, 0.3003, 0.3001, 0.3002, 3.0, 0.0, 7.5, 1.2499];
        for (i, &d) in keys.iter().enumerate() {
            q.push(d, i as u32);
        }
        assert_eq!(drain(&mut q, &keys), vec![5, 0, 2, 3, 1, 7, 4, 6]);
        // A value below the current bucket comes out next.
        q.reset(BandOrder::Exact);
        let keys = [2.0f32, 1.9, 2.5];
        q.push(2.0, 0);
        q.cur = 2048;
        q.push(2.5, 2);
        q.push(1.9, 1);
        assert_eq!(drain(&mut q, &keys), vec![1, 0, 2]);
        assert!(pop(&mut q.buckets, &mut q.cur, MASK, 0, true, |_| 0.0).is_none());
    }
}
