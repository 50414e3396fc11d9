//! Floor plans: a rectangular footprint split into rooms, with door openings that connect them all.
//!
//! Everything here is in integer centimetres, so that shared edges compare exactly and the same
//! seed gives the same plan byte for byte.

use crate::procgen::presets::PresetParams;
use crate::scene::RoomKind;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Wall thickness, cm (issue: 0.1 m).
pub const WALL_CM: i32 = 10;
/// Smallest room side, cm.
pub const MIN_ROOM_CM: i32 = 180;
/// Door opening width range, cm (issue: 0.8–1.0 m).
pub const DOOR_CM: (i32, i32) = (80, 100);
/// Clearance between a door opening and a perpendicular wall, cm.
pub const DOOR_MARGIN_CM: i32 = 15;

/// Axis-aligned rectangle in centimetres, `x0 < x1`, `y0 < y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RectCm {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl RectCm {
    pub fn w(&self) -> i32 {
        self.x1 - self.x0
    }
    pub fn h(&self) -> i32 {
        self.y1 - self.y0
    }
    pub fn area_m2(&self) -> f32 {
        self.w() as f32 * self.h() as f32 / 1e4
    }
}

/// A door opening in the wall on the line `x = c` (`vertical`) or `y = c`, spanning `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Door {
    pub vertical: bool,
    pub c: i32,
    pub lo: i32,
    pub hi: i32,
    /// The two rooms it connects (indices into [`Layout::rooms`]).
    pub rooms: (usize, usize),
    /// A wide open-plan passage (1.5–2.5 m) between living room, kitchen, dining and hallway
    /// instead of a 0.8–1.0 m door.
    pub open: bool,
}

/// A floor plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub footprint: RectCm,
    pub rooms: Vec<(RoomKind, RectCm)>,
    pub doors: Vec<Door>,
}

/// A shared edge: (vertical, line, lo, hi).
type Edge = (bool, i32, i32, i32);

/// Shared edge of two rooms.
fn shared_edge(a: &RectCm, b: &RectCm) -> Option<Edge> {
    let ylo = a.y0.max(b.y0);
    let yhi = a.y1.min(b.y1);
    if (a.x1 == b.x0 || b.x1 == a.x0) && yhi > ylo {
        let c = if a.x1 == b.x0 { a.x1 } else { a.x0 };
        return Some((true, c, ylo, yhi));
    }
    let xlo = a.x0.max(b.x0);
    let xhi = a.x1.min(b.x1);
    if (a.y1 == b.y0 || b.y1 == a.y0) && xhi > xlo {
        let c = if a.y1 == b.y0 { a.y1 } else { a.y0 };
        return Some((false, c, xlo, xhi));
    }
    None
}

/// Rounds to a multiple of 5 cm.
fn r5(v: f32) -> i32 {
    ((v / 5.0).round() as i32) * 5
}

/// Cuts `r` at `at` cm from its low edge, across x (`along_x`: the cut line is `x = x0 + at`) or
/// across y; returns the low and the high part. Every split of a floor plan goes through here.
fn split(r: RectCm, along_x: bool, at: i32) -> (RectCm, RectCm) {
    if along_x {
        (RectCm { x1: r.x0 + at, ..r }, RectCm { x0: r.x0 + at, ..r })
    } else {
        (RectCm { y1: r.y0 + at, ..r }, RectCm { y0: r.y0 + at, ..r })
    }
}

/// Splits `r` into `n` rooms by recursive binary partition along the longer side.
fn bsp(r: RectCm, n: usize, rng: &mut ChaCha8Rng, out: &mut Vec<RectCm>) {
    let along_x = r.w() >= r.h();
    let len = if along_x { r.w() } else { r.h() };
    if n <= 1 || len < 2 * MIN_ROOM_CM {
        out.push(r);
        return;
    }
    let n_a = (n / 2).max(1) + usize::from(n % 2 == 1 && rng.gen_bool(0.5));
    let n_a = n_a.min(n - 1);
    let frac = n_a as f32 / n as f32 + rng.gen_range(-0.08..0.08);
    let cut = r5(len as f32 * frac).clamp(MIN_ROOM_CM, len - MIN_ROOM_CM);
    let (a, b) = split(r, along_x, cut);
    bsp(a, n_a, rng, out);
    bsp(b, n - n_a, rng, out);
}

/// One try at a floor plan; `None` when the rooms cannot all be connected by doors or (`strict`)
/// the partition gave fewer rooms than the preset's minimum.
fn try_layout(p: &PresetParams, rng: &mut ChaCha8Rng, strict: bool) -> Option<Layout> {
    let area = rng.gen_range(p.area_m2.0..=p.area_m2.1) * 1e4;
    let aspect = rng.gen_range(p.aspect.0..=p.aspect.1);
    let long = r5((area * aspect).sqrt());
    let short = r5(area / long as f32).max(2 * MIN_ROOM_CM);
    let x_long = rng.gen_bool(0.5);
    let (w, h) = if x_long { (long, short) } else { (short, long) };
    let footprint = RectCm {
        x0: 0,
        y0: 0,
        x1: w,
        y1: h,
    };
    let n = rng.gen_range(p.rooms.0..=p.rooms.1);
    let mut rects = Vec::with_capacity(n);
    let mut hallway = None;
    if n >= 6 && short >= 2 * MIN_ROOM_CM + 120 {
        // A hallway strip along the long axis, rooms on both sides, optionally one end room.
        let hw = r5(rng.gen_range(120.0..160.0));
        let mut body = footprint;
        let mut n_rest = n - 1;
        if rng.gen_bool(0.5) && long >= 3 * MIN_ROOM_CM + 250 {
            let depth = r5(rng.gen_range(250.0..400.0f32).min(long as f32 * 0.35));
            let (rest, end) = split(footprint, x_long, long - depth);
            body = rest;
            rects.push(end);
            n_rest -= 1;
        }
        let span = short - hw;
        let pos = r5(span as f32 * rng.gen_range(0.35..0.65)).clamp(MIN_ROOM_CM, span - MIN_ROOM_CM);
        // The hallway strip runs along the long axis, so the cuts go across the short one.
        let (side_a, rest) = split(body, !x_long, pos);
        let (hall, side_b) = split(rest, !x_long, hw);
        hallway = Some(rects.len());
        rects.push(hall);
        let n_a = n_rest / 2;
        bsp(side_a, n_a.max(1), rng, &mut rects);
        bsp(side_b, (n_rest - n_a).max(1), rng, &mut rects);
    } else {
        bsp(footprint, n, rng, &mut rects);
    }
    if strict && rects.len() < p.rooms.0 {
        return None;
    }
    let kinds = assign_kinds(&rects, hallway, rng);
    let doors = place_doors(p, &rects, &kinds, rng)?;
    Some(Layout {
        footprint,
        rooms: kinds.into_iter().zip(rects).collect(),
        doors,
    })
}

/// Room types: narrow rooms are hallways, the largest is the living room, the smallest are
/// bathrooms, the rest kitchen / bedrooms / dining / office.
fn assign_kinds(rects: &[RectCm], hallway: Option<usize>, rng: &mut ChaCha8Rng) -> Vec<RoomKind> {
    let mut kinds = vec![RoomKind::Bedroom; rects.len()];
    let mut rest: Vec<usize> = Vec::new();
    for (i, r) in rects.iter().enumerate() {
        let narrow = r.w().min(r.h()) < 170 || r.w().max(r.h()) as f32 > 2.6 * r.w().min(r.h()) as f32;
        if Some(i) == hallway || (narrow && rects.len() > 4) {
            kinds[i] = RoomKind::Hallway;
        } else {
            rest.push(i);
        }
    }
    // Largest first; index as tie-break keeps the order deterministic.
    rest.sort_by(|&a, &b| {
        (rects[b].w() * rects[b].h())
            .cmp(&(rects[a].w() * rects[a].h()))
            .then(a.cmp(&b))
    });
    if rest.is_empty() {
        return kinds;
    }
    let n_bath = ((rest.len() as f32 / 5.0).round() as usize).clamp(1, rest.len().saturating_sub(1).max(1));
    let cycle = [
        RoomKind::Kitchen,
        RoomKind::Bedroom,
        RoomKind::Dining,
        RoomKind::Bedroom,
        RoomKind::Office,
        RoomKind::Bedroom,
        RoomKind::LivingRoom,
        RoomKind::Bedroom,
        RoomKind::Office,
    ];
    let offset = usize::from(rng.gen_bool(0.3));
    for (k, &i) in rest.iter().enumerate() {
        kinds[i] = if k == 0 {
            RoomKind::LivingRoom
        } else if k >= rest.len() - n_bath && rest.len() > 1 {
            RoomKind::Bathroom
        } else {
            cycle[(k - 1 + offset) % cycle.len()]
        };
    }
    kinds
}

/// Doors: a random spanning tree over the rooms (hallway and living room edges preferred) so that
/// all rooms connect, plus extra doors onto hallways and living rooms.
fn place_doors(
    p: &PresetParams,
    rects: &[RectCm],
    kinds: &[RoomKind],
    rng: &mut ChaCha8Rng,
) -> Option<Vec<Door>> {
    let slack = 2 * (DOOR_MARGIN_CM + WALL_CM / 2);
    let min_len = DOOR_CM.0 + slack;
    let hub = |k: RoomKind| matches!(k, RoomKind::Hallway | RoomKind::LivingRoom);
    let mut edges: Vec<(f32, usize, usize, Edge)> = Vec::new();
    for i in 0..rects.len() {
        for j in i + 1..rects.len() {
            if let Some(e) = shared_edge(&rects[i], &rects[j]) {
                if e.3 - e.2 >= min_len {
                    let mut w: f32 = rng.gen_range(0.0..1.0);
                    if hub(kinds[i]) || hub(kinds[j]) {
                        w -= 1.0;
                    }
                    if kinds[i] == RoomKind::Bathroom || kinds[j] == RoomKind::Bathroom {
                        w += 0.5;
                    }
                    edges.push((w, i, j, e));
                }
            }
        }
    }
    edges.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    // Kruskal with a union-find.
    let mut parent: Vec<usize> = (0..rects.len()).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    let mut doors = Vec::new();
    let mut joined = 1;
    for &(_, i, j, e) in &edges {
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        let extra = ri == rj;
        if extra {
            let bath = kinds[i] == RoomKind::Bathroom || kinds[j] == RoomKind::Bathroom;
            let p_extra = if bath {
                0.0
            } else if kinds[i] == RoomKind::Hallway || kinds[j] == RoomKind::Hallway {
                p.extra_door_p[0]
            } else if hub(kinds[i]) || hub(kinds[j]) {
                p.extra_door_p[1]
            } else {
                p.extra_door_p[2]
            };
            if !rng.gen_bool(p_extra.clamp(0.0, 1.0) as f64) {
                continue;
            }
        } else {
            parent[ri] = rj;
            joined += 1;
        }
        let (vertical, c, lo, hi) = e;
        let social = |k: RoomKind| {
            matches!(
                k,
                RoomKind::LivingRoom | RoomKind::Kitchen | RoomKind::Dining | RoomKind::Hallway
            )
        };
        let open = social(kinds[i])
            && social(kinds[j])
            && hi - lo - slack >= 150
            && rng.gen_bool(p.open_passage_p as f64);
        let width = if open {
            (150 + 5 * rng.gen_range(0..=20)).min(hi - lo - slack)
        } else {
            (DOOR_CM.0 + 5 * rng.gen_range(0..=(DOOR_CM.1 - DOOR_CM.0) / 5)).min(hi - lo - slack)
        };
        let lo_c = lo + DOOR_MARGIN_CM + WALL_CM / 2;
        let hi_c = hi - DOOR_MARGIN_CM - WALL_CM / 2 - width;
        let start = lo_c + 5 * rng.gen_range(0..=(hi_c - lo_c) / 5);
        doors.push(Door {
            vertical,
            c,
            lo: start,
            hi: start + width,
            rooms: (i, j),
            open,
        });
    }
    (joined == rects.len()).then_some(doors)
}

/// Generates a floor plan; retries with fresh draws until every room is reachable.
pub fn generate(p: &PresetParams, rng: &mut ChaCha8Rng) -> Option<Layout> {
    (0..60).find_map(|k| try_layout(p, rng, k < 50))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procgen::presets::Preset;
    use rand::SeedableRng;

    #[test]
    fn rooms_tile_the_footprint_and_all_connect() {
        for preset in Preset::ALL {
            for seed in 0..10u64 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let l = generate(&preset.params(), &mut rng).expect("layout");
                let area: i64 = l.rooms.iter().map(|(_, r)| r.w() as i64 * r.h() as i64).sum();
                assert_eq!(area, l.footprint.w() as i64 * l.footprint.h() as i64);
                // Connectivity through doors.
                let mut seen = vec![false; l.rooms.len()];
                let mut stack = vec![0];
                seen[0] = true;
                while let Some(r) = stack.pop() {
                    for d in &l.doors {
                        for (a, b) in [(d.rooms.0, d.rooms.1), (d.rooms.1, d.rooms.0)] {
                            if a == r && !seen[b] {
                                seen[b] = true;
                                stack.push(b);
                            }
                        }
                    }
                }
                assert!(seen.iter().all(|&s| s), "{preset:?} seed {seed}: disconnected");
                for d in &l.doors {
                    let w = d.hi - d.lo;
                    assert!((DOOR_CM.0..=DOOR_CM.1).contains(&w) || (d.open && (150..=250).contains(&w)));
                }
            }
        }
    }
}
