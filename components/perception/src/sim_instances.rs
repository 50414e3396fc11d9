//! One pass over a ground-truth frame: per-instance pixel count, box, class and mean depth.

/// What one ground-truth instance shows in this frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct InstanceStats {
    pub id: u16,
    /// [`th_types::ObjectClass`] id of the instance's first pixel in scan order.
    pub class: u8,
    pub pixels: u32,
    /// Box x0, y0, x1, y1 (max exclusive), pixels.
    pub bbox: [u16; 4],
    pub depth_sum: f64,
    /// Pixels with a usable depth (finite and > 0).
    pub depth_valid: u32,
}

impl InstanceStats {
    /// Mean depth over valid pixels, metres; `None` when no pixel had a usable depth.
    pub fn mean_depth(&self) -> Option<f64> {
        (self.depth_valid > 0).then(|| self.depth_sum / self.depth_valid as f64)
    }
}

const NO_SLOT: u32 = u32::MAX;

/// Instances of the current frame, indexed densely in first-seen order.
pub(crate) struct InstanceTable {
    /// Instance id → index in `stats` (NO_SLOT when absent); reset after each frame.
    slot: Vec<u32>,
    pub stats: Vec<InstanceStats>,
    /// Instance pixels whose depth was 0, NaN, inf or negative.
    pub invalid_depth_pixels: u64,
}

impl InstanceTable {
    pub fn new() -> InstanceTable {
        InstanceTable {
            slot: vec![NO_SLOT; u16::MAX as usize + 1],
            stats: Vec::with_capacity(256),
            invalid_depth_pixels: 0,
        }
    }

    /// Index of instance `id` in `stats`, if it is in this frame.
    #[inline]
    pub fn index_of(&self, id: u16) -> Option<usize> {
        let s = self.slot[id as usize];
        (s != NO_SLOT).then_some(s as usize)
    }

    /// Gathers the stats of every nonzero instance of a `w x h` frame. Slices must hold at least
    /// `w * h` values (checked by the caller).
    pub fn gather(&mut self, instance: &[u16], class: &[u8], depth: &[f32], w: usize, h: usize) {
        for s in &self.stats {
            self.slot[s.id as usize] = NO_SLOT;
        }
        self.stats.clear();
        self.invalid_depth_pixels = 0;
        for y in 0..h {
            let row = y * w;
            let ids = &instance[row..row + w];
            let mut x = 0;
            while x < w {
                let id = ids[x];
                let mut end = x + 1;
                while end < w && ids[end] == id {
                    end += 1;
                }
                if id != 0 {
                    self.add_run(id, class[row + x], &depth[row + x..row + end], x, end, y);
                }
                x = end;
            }
        }
    }

    fn add_run(&mut self, id: u16, class: u8, depth: &[f32], x0: usize, x1: usize, y: usize) {
        let mut sum = 0.0f64;
        let mut valid = 0u32;
        for &d in depth {
            if d.is_finite() && d > 0.0 {
                sum += d as f64;
                valid += 1;
            }
        }
        self.invalid_depth_pixels += (depth.len() as u32 - valid) as u64;
        let k = match self.index_of(id) {
            Some(k) => k,
            None => {
                self.slot[id as usize] = self.stats.len() as u32;
                self.stats.push(InstanceStats {
                    id,
                    class,
                    pixels: 0,
                    bbox: [u16::MAX, u16::MAX, 0, 0],
                    depth_sum: 0.0,
                    depth_valid: 0,
                });
                self.stats.len() - 1
            }
        };
        let s = &mut self.stats[k];
        s.pixels += (x1 - x0) as u32;
        s.bbox[0] = s.bbox[0].min(x0 as u16);
        s.bbox[1] = s.bbox[1].min(y as u16);
        s.bbox[2] = s.bbox[2].max(x1 as u16);
        s.bbox[3] = s.bbox[3].max(y as u16 + 1);
        s.depth_sum += sum;
        s.depth_valid += valid;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathers_boxes_counts_and_depth() {
        let (w, h) = (8, 4);
        let mut inst = vec![0u16; w * h];
        let mut class = vec![0u8; w * h];
        let mut depth = vec![1.0f32; w * h];
        for y in 1..3 {
            for x in 2..5 {
                inst[y * w + x] = 7;
                class[y * w + x] = 5;
                depth[y * w + x] = 2.0;
            }
        }
        depth[w + 2] = f32::NAN;
        let mut t = InstanceTable::new();
        t.gather(&inst, &class, &depth, w, h);
        assert_eq!(t.stats.len(), 1);
        let s = t.stats[0];
        assert_eq!((s.id, s.class, s.pixels, s.bbox), (7, 5, 6, [2, 1, 5, 3]));
        assert_eq!(s.depth_valid, 5);
        assert!((s.mean_depth().unwrap_or(0.0) - 2.0).abs() < 1e-9);
        assert_eq!(t.invalid_depth_pixels, 1);
        // A second frame without the instance resets the table.
        inst.fill(0);
        t.gather(&inst, &class, &depth, w, h);
        assert!(t.stats.is_empty() && t.index_of(7).is_none());
    }
}
