//! Procedural single-floor houses from a seed: floor plan ([`layout`]), structure (walls with door
//! openings, floor, ceiling), furniture per room type ([`place`], [`furniture`]) and colours
//! ([`materials`]), calibrated per [`presets::Preset`].

pub mod furniture;
pub mod layout;
pub mod materials;
pub mod place;
pub mod presets;
pub mod quota;
pub mod rooms;

use crate::error::WorldError;
use crate::mesh::SceneMesh;
use crate::procgen::layout::{Layout, WALL_CM};
use crate::procgen::materials::Palette;
use crate::procgen::place::RoomPlacer;
pub use crate::procgen::presets::{Preset, PresetParams};
use crate::procgen::quota::FurnishedRoom;
use crate::scene::{Instance, Room, Scene};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use th_types::ObjectClass;

/// Wall height, metres (issue: 2.5 m).
pub const WALL_HEIGHT_M: f32 = 2.5;
/// Underside of a door lintel, metres.
pub const DOOR_HEIGHT_M: f32 = 2.05;

fn m(cm: i32) -> f32 {
    cm as f32 / 100.0
}

/// Walls along every room edge, merged per line, with the door openings cut out.
fn add_walls(mesh: &mut SceneMesh, l: &Layout, wall_mat: u16, frame_mat: u16) {
    // line -> intervals, for vertical (x = c) and horizontal (y = c) lines.
    let mut lines: [BTreeMap<i32, Vec<(i32, i32)>>; 2] = [BTreeMap::new(), BTreeMap::new()];
    for (_, r) in &l.rooms {
        lines[0].entry(r.x0).or_default().push((r.y0, r.y1));
        lines[0].entry(r.x1).or_default().push((r.y0, r.y1));
        lines[1].entry(r.y0).or_default().push((r.x0, r.x1));
        lines[1].entry(r.y1).or_default().push((r.x0, r.x1));
    }
    let half = WALL_CM / 2;
    for (axis, map) in lines.iter_mut().enumerate() {
        let vertical = axis == 0;
        for (&c, ivs) in map.iter_mut() {
            ivs.sort_unstable();
            let mut merged: Vec<(i32, i32)> = Vec::new();
            for &(a, b) in ivs.iter() {
                match merged.last_mut() {
                    Some(last) if a <= last.1 => last.1 = last.1.max(b),
                    _ => merged.push((a, b)),
                }
            }
            let mut gaps: Vec<(i32, i32)> = l
                .doors
                .iter()
                .filter(|d| d.vertical == vertical && d.c == c)
                .map(|d| (d.lo, d.hi))
                .collect();
            gaps.sort_unstable();
            for (a, b) in merged {
                // Pieces of [a, b] between the door gaps; ends that are real wall ends get extended by
                // half a wall so corners close.
                let mut start = a - half;
                for &(g0, g1) in gaps.iter().filter(|g| g.0 >= a && g.1 <= b) {
                    emit_wall(mesh, vertical, c, start, g0, wall_mat);
                    let (lo, hi) = if vertical {
                        (
                            [m(c - half), m(g0), DOOR_HEIGHT_M],
                            [m(c + half), m(g1), WALL_HEIGHT_M],
                        )
                    } else {
                        (
                            [m(g0), m(c - half), DOOR_HEIGHT_M],
                            [m(g1), m(c + half), WALL_HEIGHT_M],
                        )
                    };
                    mesh.add_box(lo, hi, 0, ObjectClass::DoorFrame, frame_mat);
                    start = g1;
                }
                emit_wall(mesh, vertical, c, start, b + half, wall_mat);
            }
        }
    }
}

fn emit_wall(mesh: &mut SceneMesh, vertical: bool, c: i32, lo: i32, hi: i32, mat: u16) {
    if hi <= lo {
        return;
    }
    let half = WALL_CM / 2;
    let (a, b) = if vertical {
        ([m(c - half), m(lo), 0.0], [m(c + half), m(hi), WALL_HEIGHT_M])
    } else {
        ([m(lo), m(c - half), 0.0], [m(hi), m(c + half), WALL_HEIGHT_M])
    };
    mesh.add_box(a, b, 0, ObjectClass::Wall, mat);
}

/// Generates the house of `seed` under `preset`. Same inputs → identical scene, byte for byte.
pub fn generate_scene(preset: Preset, seed: u64) -> Result<Scene, WorldError> {
    let params = preset.params();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_b0b5);
    let layout = layout::generate(&params, &mut rng).ok_or(WorldError::Layout { seed, tries: 50 })?;
    let mut mesh = SceneMesh::default();
    let wall_mat = mesh.add_material(materials::wall(&mut rng));
    let frame_mat = mesh.add_material(materials::door_frame(&mut rng));
    let ceil_mat = mesh.add_material(materials::ceiling());
    let fp = layout.footprint;
    let mut rooms = Vec::with_capacity(layout.rooms.len());
    for (kind, r) in &layout.rooms {
        let fm = mesh.add_material(materials::floor(*kind, &mut rng));
        mesh.add_box(
            [m(r.x0), m(r.y0), -0.05],
            [m(r.x1), m(r.y1), 0.0],
            0,
            ObjectClass::Floor,
            fm,
        );
        rooms.push(Room {
            kind: *kind,
            min: [m(r.x0), m(r.y0)],
            max: [m(r.x1), m(r.y1)],
        });
    }
    let h = WALL_CM / 2;
    mesh.add_box(
        [m(fp.x0 - h), m(fp.y0 - h), WALL_HEIGHT_M],
        [m(fp.x1 + h), m(fp.y1 + h), WALL_HEIGHT_M + 0.05],
        0,
        ObjectClass::Ceiling,
        ceil_mat,
    );
    add_walls(&mut mesh, &layout, wall_mat, frame_mat);

    let mut furnished = Vec::with_capacity(layout.rooms.len());
    for (ri, (kind, r)) in layout.rooms.iter().enumerate() {
        let inner = [
            m(r.x0 + h) + 0.01,
            m(r.y0 + h) + 0.01,
            m(r.x1 - h) - 0.01,
            m(r.y1 - h) - 0.01,
        ];
        let doors: Vec<(bool, f32, f32, f32)> = layout
            .doors
            .iter()
            .filter(|d| d.rooms.0 == ri || d.rooms.1 == ri)
            .map(|d| (d.vertical, m(d.c), m(d.lo), m(d.hi)))
            .collect();
        let mut placer = RoomPlacer::new(inner, &doors, &mut rng);
        placer.furnish(*kind, params.furniture_density);
        let placed = std::mem::take(&mut placer.placed);
        furnished.push(FurnishedRoom {
            kind: *kind,
            inner,
            doors,
            placed,
        });
    }
    quota::apply(&params, &mut furnished, &mut rng);

    let mut instances = Vec::new();
    for (ri, room) in furnished.into_iter().enumerate() {
        for obj in room.placed {
            let id = instances.len() as u16 + 1;
            let pal = Palette::for_class(obj.class, &mut rng);
            let mut tone_mat: [Option<u16>; 5] = [None; 5];
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for (a, b, part) in obj.world_parts() {
                let slot = part.tone as usize;
                let mat = match tone_mat[slot] {
                    Some(mi) => mi,
                    None => {
                        let mi = mesh.add_material(pal.tone(part.tone));
                        tone_mat[slot] = Some(mi);
                        mi
                    }
                };
                mesh.add_box(a, b, id, obj.class, mat);
                for k in 0..3 {
                    lo[k] = lo[k].min(a[k]);
                    hi[k] = hi[k].max(b[k]);
                }
            }
            instances.push(Instance {
                id,
                class: obj.class,
                min: lo,
                max: hi,
                room: Some(ri as u16),
            });
        }
    }
    Ok(Scene {
        name: format!("{}-{seed}", preset.name()),
        seed,
        mesh,
        instances,
        rooms,
        bounds_min: [m(fp.x0 - h), m(fp.y0 - h)],
        bounds_max: [m(fp.x1 + h), m(fp.y1 + h)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_bytes_and_goal_objects_exist() {
        let a = generate_scene(Preset::Hm3dV2, 7).expect("scene");
        let b = generate_scene(Preset::Hm3dV2, 7).expect("scene");
        assert_eq!(a, b);
        let bits = |s: &Scene| {
            s.mesh
                .vertices
                .iter()
                .flat_map(|v| v.map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
        let c = generate_scene(Preset::Hm3dV2, 8).expect("scene");
        assert_ne!(bits(&a), bits(&c));
        assert!(a.instances.iter().any(|i| i.class == ObjectClass::Bed));
        assert!(a.instances.iter().any(|i| i.class == ObjectClass::Toilet));
        for i in &a.instances {
            assert!(
                i.min[0] >= a.bounds_min[0] && i.max[0] <= a.bounds_max[0],
                "{i:?} outside"
            );
        }
    }
}
