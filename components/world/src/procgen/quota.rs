//! Goal-instance quotas per scene: after every room is furnished by its type, goal objects are
//! added to (or taken from) suitable rooms until each goal category's count lies in the preset's
//! range (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics "Goal instances per scene", §4 for Gibson).

use crate::procgen::place::{Placed, Rect, RoomPlacer};
use crate::procgen::presets::PresetParams;
use crate::scene::RoomKind;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use th_types::{Category, ObjectClass};

/// One furnished room: its type, free floor, door openings and what it holds.
pub struct FurnishedRoom {
    pub kind: RoomKind,
    pub inner: Rect,
    pub doors: Vec<(bool, f32, f32, f32)>,
    pub placed: Vec<Placed>,
}

/// Room types that may take one more instance of a goal category.
fn hosts(c: Category) -> &'static [RoomKind] {
    use RoomKind as R;
    match c {
        Category::Chair => &[R::Dining, R::Kitchen, R::Office, R::Bedroom, R::LivingRoom],
        // A guest bed in the study when the bedrooms are full.
        Category::Bed => &[R::Bedroom, R::Office],
        Category::Plant => &[
            R::LivingRoom,
            R::Hallway,
            R::Dining,
            R::Bedroom,
            R::Office,
            R::Kitchen,
        ],
        Category::Toilet => &[R::Bathroom],
        Category::TvMonitor => &[R::LivingRoom, R::Bedroom, R::Office],
        Category::Sofa => &[R::LivingRoom, R::Office, R::Bedroom],
        _ => &[],
    }
}

fn count(rooms: &[FurnishedRoom], c: Category) -> usize {
    rooms
        .iter()
        .flat_map(|r| &r.placed)
        .filter(|p| p.class.category() == Some(c))
        .count()
}

/// Optional distractors that give way to a goal object that does not fit otherwise (nothing
/// stands on them).
fn removable(class: ObjectClass) -> bool {
    matches!(
        class,
        ObjectClass::Shelf
            | ObjectClass::ChestOfDrawers
            | ObjectClass::Step
            | ObjectClass::Vase
            | ObjectClass::Shrub
    )
}

/// Tries to add one instance of `c` to `room`, once more after removing one optional
/// distractor; true on success.
fn add_one(room: &mut FurnishedRoom, c: Category, rng: &mut ChaCha8Rng) -> bool {
    for retry in 0..2 {
        if retry == 1 {
            match room.placed.iter().rposition(|o| removable(o.class)) {
                Some(k) => {
                    room.placed.remove(k);
                }
                None => return false,
            }
        }
        let placed = std::mem::take(&mut room.placed);
        let before = placed.len();
        let mut p = RoomPlacer::resume(room.inner, &room.doors, rng, placed);
        p.add_goal(c);
        room.placed = std::mem::take(&mut p.placed);
        if room.placed[before..]
            .iter()
            .any(|o| o.class.category() == Some(c))
        {
            return true;
        }
    }
    false
}

/// Brings every goal category's count into `params.goal_quota`: tops up to a count drawn in the
/// range when below it, removes random instances when above it. A category with no host room
/// (no bathroom for a toilet) stays below.
pub fn apply(params: &PresetParams, rooms: &mut [FurnishedRoom], rng: &mut ChaCha8Rng) {
    for c in Category::GOALS {
        let (lo, hi) = params.goal_quota[c.id() as usize];
        let (lo, hi) = (lo as usize, hi.max(lo) as usize);
        let n = count(rooms, c);
        if n < lo {
            let target = rng.gen_range(lo..=hi);
            let host: Vec<usize> = (0..rooms.len())
                .filter(|&i| hosts(c).contains(&rooms[i].kind))
                .collect();
            let mut have = n;
            for _ in 0..(target - n) * 6 {
                if have >= target || host.is_empty() {
                    break;
                }
                let i = host[rng.gen_range(0..host.len())];
                if add_one(&mut rooms[i], c, rng) {
                    have += 1;
                }
            }
        } else if n > hi {
            for _ in hi..n {
                let at: Vec<(usize, usize)> = rooms
                    .iter()
                    .enumerate()
                    .flat_map(|(i, r)| {
                        r.placed
                            .iter()
                            .enumerate()
                            .filter(|(_, p)| p.class.category() == Some(c))
                            .map(move |(k, _)| (i, k))
                    })
                    .collect();
                if at.is_empty() {
                    break;
                }
                let (i, k) = at[rng.gen_range(0..at.len())];
                rooms[i].placed.remove(k);
            }
        }
    }
}

impl RoomPlacer<'_> {
    /// Places one more object of goal category `c` the way its room type would.
    pub fn add_goal(&mut self, c: Category) {
        use ObjectClass as O;
        match c {
            Category::Chair => {
                let class = if self.p(0.2) { O::Armchair } else { O::Chair };
                let d = self.dims(class);
                self.against_wall(class, d, None);
            }
            Category::Bed => self.with_fallback(O::Bed, 0.6),
            Category::Plant => self.plants(1),
            Category::Toilet => {
                let d = self.dims(O::Toilet);
                self.against_wall(O::Toilet, d, None);
            }
            Category::TvMonitor => {
                let wall = self.p(0.5);
                self.tv(wall, 0.8);
            }
            Category::Sofa => {
                // Against a wall, else free-standing (open-plan living rooms), else a loveseat.
                let d = self.dims(O::Sofa);
                if self.against_wall(O::Sofa, d, None).is_none()
                    && self.free_standing(O::Sofa, d, 0.7, true).is_none()
                {
                    self.against_wall(O::Sofa, [d[0] * 0.6, d[1], d[2]], None);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::procgen::{generate_scene, Preset};
    use th_types::Category;

    /// habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics "Goal instances per scene": the hm3d presets hold about 10 chairs and
    /// 10 plants, 1 tv, and never more of any goal category than the quota allows.
    #[test]
    fn hm3d_scenes_hold_the_goal_quota() {
        for preset in [Preset::Hm3dV2, Preset::Hm3dV1] {
            let q = preset.params().goal_quota;
            for seed in 0..3u64 {
                let s = generate_scene(preset, seed).expect("scene");
                for c in Category::GOALS {
                    let n = s
                        .instances
                        .iter()
                        .filter(|i| i.class.category() == Some(c))
                        .count();
                    let (lo, hi) = q[c.id() as usize];
                    assert!(n <= hi as usize, "{preset:?} seed {seed}: {n} {c:?} > {hi}");
                    if matches!(c, Category::Chair | Category::Plant | Category::TvMonitor) {
                        assert!(n >= lo as usize, "{preset:?} seed {seed}: {n} {c:?} < {lo}");
                    }
                }
            }
        }
    }
}
