//! Furniture placement inside one room: what each room type holds and where it goes (against a
//! wall, hung on a wall, in a corner, free in the middle), keeping door approaches clear.

use crate::procgen::furniture::{build_parts, place_box, sample_dims, Dims, Part};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use th_types::ObjectClass;

/// Free space kept in front of each door, metres.
const DOOR_KEEPOUT_M: f32 = 0.6;
/// Gap kept between floor objects, metres.
const GAP_M: f32 = 0.05;

/// Axis-aligned footprint `[x0, y0, x1, y1]`, metres.
pub type Rect = [f32; 4];

pub(super) fn overlaps(a: &Rect, b: &Rect, gap: f32) -> bool {
    a[0] < b[2] + gap && b[0] < a[2] + gap && a[1] < b[3] + gap && b[1] < a[3] + gap
}

/// One placed object: its parts in the local frame, a quarter-turn count and the world origin.
#[derive(Debug, Clone)]
pub struct Placed {
    pub class: ObjectClass,
    pub parts: Vec<Part>,
    pub turns: u8,
    pub at: [f32; 3],
    /// The floor (`false`) or wall (`true`) space it takes, `None` for what stands on another
    /// object or is walked on (rugs): what [`RoomPlacer::resume`] blocks again.
    pub space: Option<(Rect, bool)>,
}

impl Placed {
    /// World boxes of the parts.
    pub fn world_parts(&self) -> impl Iterator<Item = ([f32; 3], [f32; 3], &Part)> {
        self.parts.iter().map(move |p| {
            let (a, b) = place_box(p.min, p.max, self.turns, self.at);
            (a, b, p)
        })
    }
}

/// Placement state of one room.
pub struct RoomPlacer<'r> {
    inner: Rect,
    floor: Vec<Rect>,
    hung: Vec<Rect>,
    pub(super) keepout: Vec<Rect>,
    pub(super) rng: &'r mut ChaCha8Rng,
    pub placed: Vec<Placed>,
}

/// Where a wall-placed object goes: quarter turns and world centre of its footprint.
fn wall_pose(inner: &Rect, side: u8, w: f32, d: f32, t: f32) -> Option<(u8, f32, f32, Rect)> {
    let [x0, y0, x1, y1] = *inner;
    let along =
        |lo: f32, hi: f32| -> Option<f32> { (hi - lo >= w).then(|| lo + w / 2.0 + t * (hi - lo - w)) };
    let (k, cx, cy) = match side {
        0 => (0, along(x0, x1)?, y1 - d / 2.0),
        1 => (1, x0 + d / 2.0, along(y0, y1)?),
        2 => (2, along(x0, x1)?, y0 + d / 2.0),
        _ => (3, x1 - d / 2.0, along(y0, y1)?),
    };
    let (hx, hy) = if k % 2 == 0 {
        (w / 2.0, d / 2.0)
    } else {
        (d / 2.0, w / 2.0)
    };
    Some((k, cx, cy, [cx - hx, cy - hy, cx + hx, cy + hy]))
}

impl<'r> RoomPlacer<'r> {
    /// `inner`: the room's free floor inside its walls; `doors`: door openings touching the room
    /// as `(vertical, line, lo, hi)` in metres.
    pub fn new(inner: Rect, doors: &[(bool, f32, f32, f32)], rng: &'r mut ChaCha8Rng) -> RoomPlacer<'r> {
        let keepout = doors
            .iter()
            .map(|&(vertical, c, lo, hi)| {
                if vertical {
                    [c - DOOR_KEEPOUT_M, lo - 0.1, c + DOOR_KEEPOUT_M, hi + 0.1]
                } else {
                    [lo - 0.1, c - DOOR_KEEPOUT_M, hi + 0.1, c + DOOR_KEEPOUT_M]
                }
            })
            .collect();
        RoomPlacer {
            inner,
            floor: Vec::new(),
            hung: Vec::new(),
            keepout,
            rng,
            placed: Vec::new(),
        }
    }

    /// A placer for a room already holding `placed` (its floor and wall space stay taken), to add
    /// more objects later.
    pub fn resume(
        inner: Rect,
        doors: &[(bool, f32, f32, f32)],
        rng: &'r mut ChaCha8Rng,
        placed: Vec<Placed>,
    ) -> RoomPlacer<'r> {
        let mut p = RoomPlacer::new(inner, doors, rng);
        for o in &placed {
            match o.space {
                Some((r, true)) => p.hung.push(r),
                Some((r, false)) => p.floor.push(r),
                None => {}
            }
        }
        p.placed = placed;
        p
    }

    fn free(&self, r: &Rect, hung: bool) -> bool {
        let inside =
            r[0] >= self.inner[0] - 1e-4 && r[1] >= self.inner[1] - 1e-4 && r[2] <= self.inner[2] + 1e-4;
        let inside = inside && r[3] <= self.inner[3] + 1e-4;
        let list = if hung { &self.hung } else { &self.floor };
        inside
            && !self.keepout.iter().any(|k| overlaps(r, k, 0.0))
            && !list.iter().any(|o| overlaps(r, o, GAP_M))
    }

    /// Puts an object with its back against a random wall. `z` lifts it (a tv on a cabinet);
    /// `mount` hangs it on the wall at that height (no floor footprint). Returns its footprint.
    pub fn against_wall(&mut self, class: ObjectClass, dims: Dims, mount: Option<f32>) -> Option<Rect> {
        for _ in 0..80 {
            let side = self.rng.gen_range(0..4u8);
            let t = self.rng.gen_range(0.0..1.0);
            let Some((k, cx, cy, r)) = wall_pose(&self.inner, side, dims[0], dims[1], t) else {
                continue;
            };
            if self.free(&r, mount.is_some()) {
                self.commit(class, dims, mount, k, [cx, cy, 0.0], r, mount.is_some());
                return Some(r);
            }
        }
        None
    }

    /// Puts an object in a random corner, back to a wall.
    pub fn in_corner(&mut self, class: ObjectClass, dims: Dims) -> Option<Rect> {
        for _ in 0..12 {
            let side = self.rng.gen_range(0..4u8);
            let t = if self.rng.gen_bool(0.5) { 0.0 } else { 1.0 };
            let Some((k, cx, cy, r)) = wall_pose(&self.inner, side, dims[0] + 0.02, dims[1] + 0.02, t) else {
                continue;
            };
            if self.free(&r, false) {
                self.commit(class, dims, None, k, [cx, cy, 0.0], r, false);
                return Some(r);
            }
        }
        None
    }

    /// Puts an object free on the floor, `margin` away from the walls, long side along the
    /// room's long side. `occupy = false` for rugs (the agent walks on them).
    pub fn free_standing(
        &mut self,
        class: ObjectClass,
        dims: Dims,
        margin: f32,
        occupy: bool,
    ) -> Option<Rect> {
        let [x0, y0, x1, y1] = self.inner;
        let k = if x1 - x0 >= y1 - y0 { 0 } else { 1 };
        let (hx, hy) = if k == 0 {
            (dims[0] / 2.0, dims[1] / 2.0)
        } else {
            (dims[1] / 2.0, dims[0] / 2.0)
        };
        let (lx, hx_) = (x0 + margin + hx, x1 - margin - hx);
        let (ly, hy_) = (y0 + margin + hy, y1 - margin - hy);
        if lx > hx_ || ly > hy_ {
            return None;
        }
        for _ in 0..20 {
            let cx = self.rng.gen_range(lx..=hx_);
            let cy = self.rng.gen_range(ly..=hy_);
            let r = [cx - hx, cy - hy, cx + hx, cy + hy];
            if !occupy || self.free(&r, false) {
                self.commit(class, dims, None, k, [cx, cy, 0.0], r, false);
                if !occupy {
                    self.floor.pop();
                    if let Some(p) = self.placed.last_mut() {
                        p.space = None;
                    }
                }
                return Some(r);
            }
        }
        None
    }

    /// Stands an object on top of a placed footprint (a tv on its cabinet, a monitor on a desk).
    pub fn on_top(&mut self, class: ObjectClass, dims: Dims, base: &Placed) {
        let top = base.world_parts().map(|(_, b, _)| b[2]).fold(0.0f32, f32::max);
        let mut at = base.at;
        at[2] = top;
        // Keep it on the back half so it stays on the top.
        let parts = build_parts(class, dims, None);
        self.placed.push(Placed {
            class,
            parts,
            turns: base.turns,
            at,
            space: None,
        });
    }

    /// Chairs around a table footprint `t` (world), facing it.
    pub fn chairs_around(&mut self, t: Rect, n: usize) -> usize {
        let mut placed = 0;
        let long_x = t[2] - t[0] >= t[3] - t[1];
        for i in 0..n {
            let dims = sample_dims(ObjectClass::Chair, self.rng);
            let side = i % 2 == 0;
            let per_side = n.div_ceil(2);
            let slot = (i / 2) as f32 + 0.5;
            let (k, cx, cy) = if long_x {
                let cx = t[0] + (t[2] - t[0]) * slot / per_side as f32;
                if side {
                    (2, cx, t[1] - dims[1] / 2.0 + 0.12)
                } else {
                    (0, cx, t[3] + dims[1] / 2.0 - 0.12)
                }
            } else {
                let cy = t[1] + (t[3] - t[1]) * slot / per_side as f32;
                if side {
                    (1, t[0] - dims[1] / 2.0 + 0.12, cy)
                } else {
                    (3, t[2] + dims[1] / 2.0 - 0.12, cy)
                }
            };
            let (hx, hy) = if k % 2 == 0 {
                (dims[0] / 2.0, dims[1] / 2.0)
            } else {
                (dims[1] / 2.0, dims[0] / 2.0)
            };
            // Chairs face the table: turn so that their front (-y local) points at it.
            let k = (k + 2) % 4;
            let r = [cx - hx, cy - hy, cx + hx, cy + hy];
            let others: Vec<Rect> = self
                .floor
                .iter()
                .copied()
                .filter(|o| !overlaps(o, &t, -1e-3))
                .collect();
            let inside = r[0] >= self.inner[0]
                && r[1] >= self.inner[1]
                && r[2] <= self.inner[2]
                && r[3] <= self.inner[3];
            if inside
                && !self.keepout.iter().any(|kk| overlaps(&r, kk, 0.0))
                && !others.iter().any(|o| overlaps(&r, o, GAP_M))
            {
                self.commit(ObjectClass::Chair, dims, None, k, [cx, cy, 0.0], r, false);
                placed += 1;
            }
        }
        placed
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn commit(
        &mut self,
        class: ObjectClass,
        dims: Dims,
        mount: Option<f32>,
        k: u8,
        at: [f32; 3],
        r: Rect,
        hung: bool,
    ) {
        if hung {
            self.hung.push(r);
        } else {
            self.floor.push(r);
        }
        self.placed.push(Placed {
            class,
            parts: build_parts(class, dims, mount),
            turns: k,
            at,
            space: Some((r, hung)),
        });
    }
}
