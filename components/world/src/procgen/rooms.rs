//! What each room type holds: the furniture catalogue per [`RoomKind`], placed through
//! [`RoomPlacer`]'s primitives (against a wall, in a corner, free-standing, on top).

use crate::procgen::furniture::{rot90, sample_dims, Dims};
use crate::procgen::place::{overlaps, RoomPlacer};
use crate::scene::RoomKind;
use rand::Rng;
use th_types::ObjectClass;

impl RoomPlacer<'_> {
    pub(super) fn p(&mut self, prob: f32) -> bool {
        self.rng.gen_bool(prob.clamp(0.0, 1.0) as f64)
    }

    pub(super) fn dims(&mut self, class: ObjectClass) -> Dims {
        sample_dims(class, self.rng)
    }

    pub(super) fn hang(&mut self, class: ObjectClass, dims: Dims) {
        let z0 = match class {
            ObjectClass::Tv => self.rng.gen_range(1.0..1.3),
            _ => self.rng.gen_range(1.2..1.6),
        };
        self.against_wall(class, dims, Some(z0));
    }

    /// Places `class` against a wall; if it does not fit, once more at `shrink` of its width
    /// (a loveseat for a sofa, a single bed for a double).
    pub(super) fn with_fallback(&mut self, class: ObjectClass, shrink: f32) {
        let d = self.dims(class);
        if self.against_wall(class, d, None).is_none() {
            self.against_wall(class, [d[0] * shrink, d[1], d[2]], None);
        }
    }

    /// A tv standing on a low cabinet against a wall, or hung on the wall.
    pub(super) fn tv(&mut self, on_wall: bool, scale: f32) {
        let mut dims = self.dims(ObjectClass::Tv);
        dims[0] *= scale;
        dims[2] *= scale;
        if on_wall {
            self.hang(ObjectClass::Tv, dims);
            return;
        }
        let bench = [dims[0] + 0.2, 0.42, self.rng.gen_range(0.4..0.55)];
        if self.against_wall(ObjectClass::Cabinet, bench, None).is_some() {
            if let Some(base) = self.placed.last().cloned() {
                dims[1] = 0.25;
                self.on_top(ObjectClass::Tv, dims, &base);
            }
        }
    }

    pub(super) fn plants(&mut self, n: usize) {
        for _ in 0..n {
            let d = self.dims(ObjectClass::PottedPlant);
            if self.in_corner(ObjectClass::PottedPlant, d).is_none() {
                self.against_wall(ObjectClass::PottedPlant, d, None);
            }
        }
    }

    /// Fills the room with the furniture of its type; `density` scales the optional items.
    pub fn furnish(&mut self, kind: RoomKind, density: f32) {
        use ObjectClass as O;
        let q = |v: f32| v * density;
        match kind {
            RoomKind::LivingRoom => {
                self.with_fallback(O::Sofa, 0.65);
                if self.p(q(0.5)) {
                    let d = self.dims(O::Sofa);
                    self.against_wall(O::Sofa, d, None);
                }
                if self.p(0.85) {
                    let wall = self.p(0.4);
                    self.tv(wall, 1.0);
                }
                for _ in 0..2 {
                    if self.p(q(0.45)) {
                        let d = self.dims(O::Armchair);
                        self.against_wall(O::Armchair, d, None);
                    }
                }
                if self.p(q(0.6)) {
                    let d = self.dims(O::Rug);
                    self.free_standing(O::Rug, d, 0.4, false);
                }
                if self.p(q(0.7)) {
                    let d = self.dims(O::LowTable);
                    self.free_standing(O::LowTable, d, 0.9, true);
                }
                let n = self.rng.gen_range(1..=3);
                self.plants(n);
                if self.p(q(0.4)) {
                    let d = self.dims(O::Shelf);
                    self.against_wall(O::Shelf, d, None);
                }
                if self.p(q(0.6)) {
                    let d = self.dims(O::Picture);
                    self.hang(O::Picture, d);
                }
                if self.p(q(0.3)) {
                    let d = self.dims(O::Vase);
                    self.in_corner(O::Vase, d);
                }
                if self.p(q(0.2)) {
                    let d = self.dims(O::Shrub);
                    self.in_corner(O::Shrub, d);
                }
            }
            RoomKind::Kitchen => {
                let n = self.rng.gen_range(2..=4);
                for _ in 0..n {
                    let d = [self.rng.gen_range(0.6..1.2), 0.6, 0.9];
                    self.against_wall(O::Cabinet, d, None);
                }
                let mut d = self.dims(O::Sink);
                d[0] = 0.8;
                d[1] = 0.6;
                self.against_wall(O::Sink, d, None);
                if self.p(q(0.5)) {
                    let d = [1.0, 0.7, 0.75];
                    if let Some(t) = self.free_standing(O::Table, d, 0.7, true) {
                        self.chairs_around(t, 2);
                    }
                }
                let n = usize::from(self.p(q(0.5)));
                self.plants(n);
                if self.p(q(0.2)) {
                    let d = self.dims(O::Vase);
                    self.in_corner(O::Vase, d);
                }
            }
            RoomKind::Dining => {
                let d = [self.rng.gen_range(1.2..1.8), self.rng.gen_range(0.8..1.0), 0.75];
                let n = self.rng.gen_range(4..=6);
                let seated = match self.free_standing(O::Table, d, 0.45, true) {
                    Some(t) => self.chairs_around(t, n),
                    None => 0,
                };
                // Chairs that did not fit at the table stand along the walls.
                for _ in seated..n.min(seated + 2) {
                    let d = self.dims(O::Chair);
                    self.against_wall(O::Chair, d, None);
                }
                if self.p(q(0.5)) {
                    let d = self.dims(O::Cabinet);
                    self.against_wall(O::Cabinet, d, None);
                }
                let n = self.rng.gen_range(0..=2);
                self.plants(n);
                if self.p(q(0.5)) {
                    let d = self.dims(O::Picture);
                    self.hang(O::Picture, d);
                }
                if self.p(q(0.2)) {
                    let d = self.dims(O::Shelf);
                    self.against_wall(O::Shelf, d, None);
                }
            }
            RoomKind::Bedroom => {
                self.with_fallback(O::Bed, 0.7);
                if self.p(q(0.6)) {
                    let d = self.dims(O::ChestOfDrawers);
                    self.against_wall(O::ChestOfDrawers, d, None);
                }
                if self.p(q(0.4)) {
                    let d = self.dims(O::Chair);
                    self.against_wall(O::Chair, d, None);
                }
                if self.p(q(0.12)) {
                    let wall = self.p(0.5);
                    self.tv(wall, 0.8);
                }
                let n = usize::from(self.p(q(0.7)));
                self.plants(n);
                if self.p(q(0.3)) {
                    let d = [self.rng.gen_range(0.9..1.6), 0.6, self.rng.gen_range(1.8..2.1)];
                    self.against_wall(O::Cabinet, d, None);
                }
                if self.p(q(0.3)) {
                    let d = self.dims(O::Shelf);
                    self.against_wall(O::Shelf, d, None);
                }
                if self.p(q(0.3)) {
                    let d = self.dims(O::Rug);
                    self.free_standing(O::Rug, d, 0.3, false);
                }
                if self.p(q(0.5)) {
                    let d = self.dims(O::Picture);
                    self.hang(O::Picture, d);
                }
                if self.p(q(0.15)) {
                    let d = self.dims(O::Armchair);
                    self.against_wall(O::Armchair, d, None);
                }
            }
            RoomKind::Bathroom => {
                let d = self.dims(O::Toilet);
                self.against_wall(O::Toilet, d, None);
                let d = self.dims(O::Sink);
                self.against_wall(O::Sink, d, None);
                if self.p(q(0.5)) {
                    let d = self.dims(O::Bathtub);
                    self.against_wall(O::Bathtub, d, None);
                }
                let n = usize::from(self.p(q(0.25)));
                self.plants(n);
                if self.p(q(0.3)) {
                    let d = [0.6, 0.35, 0.8];
                    self.against_wall(O::Cabinet, d, None);
                }
                if self.p(q(0.2)) {
                    let d = self.dims(O::Step);
                    self.against_wall(O::Step, d, None);
                }
            }
            RoomKind::Office => {
                let desk = [self.rng.gen_range(1.0..1.5), self.rng.gen_range(0.6..0.75), 0.75];
                if self.against_wall(O::Table, desk, None).is_some() {
                    if let Some(base) = self.placed.last().cloned() {
                        if self.p(0.25) {
                            let mut d = self.dims(O::Tv);
                            d = [d[0] * 0.5, 0.2, d[2] * 0.55];
                            self.on_top(O::Tv, d, &base);
                        }
                        // The desk chair in front of the desk, facing it.
                        let d = self.dims(O::Chair);
                        let (ox, oy) = rot90(0.0, -desk[1] / 2.0 - d[1] / 2.0 + 0.15, base.turns);
                        let a = [base.at[0] + ox, base.at[1] + oy];
                        let k = (base.turns + 2) % 4;
                        let (hx, hy) = if k % 2 == 0 {
                            (d[0] / 2.0, d[1] / 2.0)
                        } else {
                            (d[1] / 2.0, d[0] / 2.0)
                        };
                        let r = [a[0] - hx, a[1] - hy, a[0] + hx, a[1] + hy];
                        if !self.keepout.iter().any(|kk| overlaps(&r, kk, 0.0)) {
                            self.commit(O::Chair, d, None, k, [a[0], a[1], 0.0], r, false);
                        }
                    }
                }
                let d = self.dims(O::Shelf);
                self.against_wall(O::Shelf, d, None);
                let n = usize::from(self.p(q(0.6)));
                self.plants(n);
                if self.p(q(0.4)) {
                    let d = self.dims(O::Cabinet);
                    self.against_wall(O::Cabinet, d, None);
                }
                if self.p(q(0.15)) {
                    let d = self.dims(O::Sofa);
                    self.against_wall(O::Sofa, d, None);
                }
                if self.p(q(0.2)) {
                    let d = self.dims(O::Armchair);
                    self.against_wall(O::Armchair, d, None);
                }
            }
            RoomKind::Hallway => {
                let n = usize::from(self.p(q(0.5)));
                self.plants(n);
                if self.p(q(0.2)) {
                    let d = self.dims(O::Shrub);
                    self.in_corner(O::Shrub, d);
                }
                if self.p(q(0.3)) {
                    let d = [0.8, 0.3, 0.9];
                    self.against_wall(O::Cabinet, d, None);
                }
                if self.p(q(0.5)) {
                    let d = self.dims(O::Picture);
                    self.hang(O::Picture, d);
                }
                if self.p(q(0.3)) {
                    let d = self.dims(O::Step);
                    self.against_wall(O::Step, d, None);
                }
                if self.p(q(0.3)) {
                    let d = [self.rng.gen_range(1.2..2.0), 0.8, 0.01];
                    self.free_standing(O::Rug, d, 0.1, false);
                }
                if self.p(q(0.2)) {
                    let d = self.dims(O::Vase);
                    self.in_corner(O::Vase, d);
                }
            }
        }
    }
}
