//! Render benchmark: frame times over random agent-like poses inside a scene, plus a synthetic
//! box-assembled house for benchmarking and tests when no generated scene is at hand.

use super::{CameraPose, Frame, RenderError, Renderer};
use crate::mesh::{Material, SceneMesh};
use crate::scene::{Instance, Room, RoomKind, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;
use th_types::clock::{ms_since, thread_cpu_ms};
use th_types::stats::quantile;
use th_types::{CameraIntrinsics, ObjectClass};

/// Frames rendered before timing starts.
const WARMUP_FRAMES: usize = 5;

/// Result of [`run_bench`]; serialised as the last stdout line of `trihelper bench render`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    pub scene: String,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Wall-clock time per frame.
    pub median_ms: f64,
    pub p99_ms: f64,
    pub mean_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
    /// CPU time of the rendering thread per frame (robust against a loaded machine).
    pub cpu_median_ms: f64,
    pub cpu_p99_ms: f64,
    /// Mean number of triangles scan-converted per frame (after culling).
    pub mean_triangles_rasterized: f64,
    /// The same poses rendered without colour ([`super::RenderOptions::rgb`] off: depth and
    /// labels, what the default pipeline reads), interleaved frame by frame with the full render.
    pub depth_labels_median_ms: f64,
    pub depth_labels_p99_ms: f64,
    pub depth_labels_cpu_median_ms: f64,
}

/// Renders `frames` frames (after a short warm-up) from random poses: a random point inside a
/// random room (clear of furniture boxes) at the camera height, random yaw, tilt 0° or -30°.
/// Progress goes to stderr every 100 frames.
pub fn run_bench(
    scene: &Scene,
    frames: usize,
    intr: &CameraIntrinsics,
    seed: u64,
) -> Result<BenchReport, RenderError> {
    let mut renderer = Renderer::new(&scene.mesh);
    let mut no_rgb = Renderer::new(&scene.mesh);
    no_rgb.set_rgb(false);
    let mut frame = Frame::new(intr);
    let (mut times2, mut cpu2) = (Vec::with_capacity(frames), Vec::with_capacity(frames));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut times = Vec::with_capacity(frames);
    let mut cpu = Vec::with_capacity(frames);
    let mut rasterized = 0u64;
    for i in 0..frames + WARMUP_FRAMES {
        let pose = random_pose(scene, intr.camera_height_m, &mut rng);
        let (t0, c0) = (Instant::now(), thread_cpu_ms());
        renderer.render(&pose, intr, frame.output())?;
        let (dt, dc) = (ms_since(t0), thread_cpu_ms() - c0);
        let (t1, c1) = (Instant::now(), thread_cpu_ms());
        no_rgb.render(&pose, intr, frame.output())?;
        let (dt2, dc2) = (ms_since(t1), thread_cpu_ms() - c1);
        if i >= WARMUP_FRAMES {
            times.push(dt);
            cpu.push(dc);
            times2.push(dt2);
            cpu2.push(dc2);
            rasterized += renderer.last_stats().triangles_rasterized as u64;
            let done = i + 1 - WARMUP_FRAMES;
            if done.is_multiple_of(100) {
                eprintln!("bench render: {done}/{frames} frames");
            }
        }
    }
    for v in [&mut times, &mut cpu, &mut times2, &mut cpu2] {
        v.sort_by(f64::total_cmp);
    }
    let q = |v: &[f64], p: f64| quantile(v, p).unwrap_or(0.0);
    let pick = |p: f64| q(&times, p);
    let n = times.len().max(1) as f64;
    Ok(BenchReport {
        scene: scene.name.clone(),
        frames: times.len(),
        width: intr.width,
        height: intr.height,
        triangles: renderer.triangle_count(),
        median_ms: pick(0.5),
        p99_ms: pick(0.99),
        mean_ms: times.iter().sum::<f64>() / n,
        min_ms: pick(0.0),
        max_ms: pick(1.0),
        cpu_median_ms: q(&cpu, 0.5),
        cpu_p99_ms: q(&cpu, 0.99),
        mean_triangles_rasterized: rasterized as f64 / n,
        depth_labels_median_ms: q(&times2, 0.5),
        depth_labels_p99_ms: q(&times2, 0.99),
        depth_labels_cpu_median_ms: q(&cpu2, 0.5),
    })
}

/// `n` poses from [`random_pose`] with a seeded generator.
pub fn random_poses(scene: &Scene, n: usize, height: f32, seed: u64) -> Vec<CameraPose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| random_pose(scene, height, &mut rng)).collect()
}

/// A random agent-like camera pose: inside a room, 0.25 m from its walls and 0.2 m clear of
/// every instance box (best of 50 tries), at `height`, random yaw, tilt 0 or -30 degrees.
pub fn random_pose(scene: &Scene, height: f32, rng: &mut impl Rng) -> CameraPose {
    let mut p = [0.0f32; 2];
    for _ in 0..50 {
        let (lo, hi) = match scene.rooms.len() {
            0 => (scene.bounds_min, scene.bounds_max),
            n => {
                let r = &scene.rooms[rng.gen_range(0..n)];
                (r.min, r.max)
            }
        };
        let m = 0.25f32;
        let x = if hi[0] - lo[0] > 2.0 * m {
            rng.gen_range(lo[0] + m..hi[0] - m)
        } else {
            (lo[0] + hi[0]) / 2.0
        };
        let y = if hi[1] - lo[1] > 2.0 * m {
            rng.gen_range(lo[1] + m..hi[1] - m)
        } else {
            (lo[1] + hi[1]) / 2.0
        };
        p = [x, y];
        let clear = scene
            .instances
            .iter()
            .all(|i| x < i.min[0] - 0.2 || x > i.max[0] + 0.2 || y < i.min[1] - 0.2 || y > i.max[1] + 0.2);
        if clear {
            break;
        }
    }
    CameraPose {
        position: [p[0], p[1], height],
        yaw: rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI),
        tilt_deg: if rng.gen_bool(0.5) { 0.0 } else { -30.0 },
    }
}

/// A box-assembled benchmark house: a `nx` × `ny` grid of rooms (each `room_w` × `room_d` m),
/// 2.6 m walls 0.1 m thick with 0.9 m door openings between neighbours, floor and ceiling slabs,
/// and per room a table with legs, four chairs with legs and backs, a bed or sofa, a cabinet, a
/// shelf, a plant and a tv on a stand — roughly what a 100 m², 12-room house holds.
pub fn synthetic_house(seed: u64) -> Scene {
    let (nx, ny, room_w, room_d) = (4usize, 3usize, 2.6f32, 3.4f32);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut m = SceneMesh::default();
    let mat = |m: &mut SceneMesh, rgb: [u8; 3], noise: f32| m.add_material(Material { albedo: rgb, noise });
    let wall = mat(&mut m, [200, 196, 185], 0.15);
    let floor = mat(&mut m, [150, 110, 75], 0.5);
    let ceil = mat(&mut m, [235, 235, 235], 0.05);
    let wood = mat(&mut m, [120, 80, 50], 0.4);
    let fabric = mat(&mut m, [70, 90, 140], 0.3);
    let green = mat(&mut m, [40, 130, 50], 0.6);
    let black = mat(&mut m, [20, 20, 25], 0.05);
    let (w, d, h, t) = (nx as f32 * room_w, ny as f32 * room_d, 2.6f32, 0.1f32);
    m.add_box([0.0, 0.0, -0.1], [w, d, 0.0], 0, ObjectClass::Floor, floor);
    m.add_box([0.0, 0.0, h], [w, d, h + 0.1], 0, ObjectClass::Ceiling, ceil);
    // Walls along x (constant y) and along y (constant x), each with door openings between rooms.
    for j in 0..=ny {
        let y = j as f32 * room_d;
        for i in 0..nx {
            let (x0, x1) = (i as f32 * room_w, (i + 1) as f32 * room_w);
            let door = j > 0 && j < ny;
            wall_segment(&mut m, [x0, y - t / 2.0], [x1, y + t / 2.0], 0, door, h, wall);
        }
    }
    for i in 0..=nx {
        let x = i as f32 * room_w;
        for j in 0..ny {
            let (y0, y1) = (j as f32 * room_d, (j + 1) as f32 * room_d);
            let door = i > 0 && i < nx;
            wall_segment(&mut m, [x - t / 2.0, y0], [x + t / 2.0, y1], 1, door, h, wall);
        }
    }
    let kinds = [
        RoomKind::Bedroom,
        RoomKind::LivingRoom,
        RoomKind::Kitchen,
        RoomKind::Office,
    ];
    let mut rooms = Vec::new();
    let mut instances = Vec::new();
    let mut next_id = 1u16;
    let mut add = |m: &mut SceneMesh, class: ObjectClass, parts: &[([f32; 3], [f32; 3], u16)], room: u16| {
        let id = next_id;
        next_id += 1;
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for (a, b, mat) in parts {
            m.add_box(*a, *b, id, class, *mat);
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        instances.push(Instance {
            id,
            class,
            min: lo,
            max: hi,
            room: Some(room),
        });
    };
    for j in 0..ny {
        for i in 0..nx {
            let r = rooms.len() as u16;
            let (ox, oy) = (i as f32 * room_w + t, j as f32 * room_d + t);
            let (rw, rd) = (room_w - 2.0 * t, room_d - 2.0 * t);
            rooms.push(Room {
                kind: kinds[(i + j) % kinds.len()],
                min: [ox, oy],
                max: [ox + rw, oy + rd],
            });
            let jit = |rng: &mut ChaCha8Rng| rng.gen_range(-0.1f32..0.1);
            // Table with four legs, centred, and four chairs around it.
            let (tx, ty) = (ox + rw * 0.5 + jit(&mut rng), oy + rd * 0.55 + jit(&mut rng));
            add(
                &mut m,
                ObjectClass::Table,
                &legged([tx, ty], [0.5, 0.35], 0.75, 0.04, wood),
                r,
            );
            for (cx, cy, bx, by) in [
                (0.0, -0.6, 0.0, -1.0),
                (0.0, 0.6, 0.0, 1.0),
                (-0.75, 0.0, -1.0, 0.0),
                (0.75, 0.0, 1.0, 0.0),
            ] {
                let c = [tx + cx, ty + cy];
                let mut parts = legged(c, [0.22, 0.22], 0.45, 0.05, wood);
                let back = [c[0] + bx * 0.2, c[1] + by * 0.2];
                parts.push((
                    [back[0] - 0.2, back[1] - 0.2, 0.45],
                    [back[0] + 0.2, back[1] + 0.2, 0.9],
                    fabric,
                ));
                add(&mut m, ObjectClass::Chair, &parts, r);
            }
            // Bed or sofa along the far wall.
            let (class, hgt) = if (i + j) % 2 == 0 {
                (ObjectClass::Bed, 0.55)
            } else {
                (ObjectClass::Sofa, 0.85)
            };
            let (bx0, by0) = (ox + 0.1, oy + rd - 1.0);
            add(
                &mut m,
                class,
                &[
                    ([bx0, by0, 0.0], [bx0 + 1.6, by0 + 0.9, 0.4], fabric),
                    ([bx0, by0 + 0.75, 0.4], [bx0 + 1.6, by0 + 0.9, hgt], fabric),
                    ([bx0, by0, 0.4], [bx0 + 0.15, by0 + 0.9, 0.6], fabric),
                    ([bx0 + 1.45, by0, 0.4], [bx0 + 1.6, by0 + 0.9, 0.6], fabric),
                ],
                r,
            );
            // Cabinet with drawers, shelf with boards, plant, tv on a stand.
            let (cx0, cy0) = (ox + rw - 0.55, oy + 0.05);
            let mut cab = vec![([cx0, cy0, 0.0], [cx0 + 0.5, cy0 + 0.45, 0.9], wood)];
            for k in 0..4 {
                let z = 0.1 + k as f32 * 0.2;
                cab.push((
                    [cx0 + 0.05, cy0 + 0.45, z],
                    [cx0 + 0.45, cy0 + 0.47, z + 0.15],
                    wood,
                ));
            }
            add(&mut m, ObjectClass::ChestOfDrawers, &cab, r);
            let (sx0, sy0) = (ox + 0.05, oy + 0.05);
            let mut shelf = vec![
                ([sx0, sy0, 0.0], [sx0 + 0.03, sy0 + 0.3, 1.8], wood),
                ([sx0 + 0.77, sy0, 0.0], [sx0 + 0.8, sy0 + 0.3, 1.8], wood),
            ];
            for k in 0..5 {
                let z = k as f32 * 0.44;
                shelf.push(([sx0, sy0, z], [sx0 + 0.8, sy0 + 0.3, z + 0.03], wood));
            }
            add(&mut m, ObjectClass::Shelf, &shelf, r);
            let (px, py) = (ox + rw - 0.3, oy + rd - 0.3);
            add(
                &mut m,
                ObjectClass::PottedPlant,
                &[
                    ([px - 0.12, py - 0.12, 0.0], [px + 0.12, py + 0.12, 0.3], wood),
                    ([px - 0.02, py - 0.02, 0.3], [px + 0.02, py + 0.02, 0.7], green),
                    ([px - 0.2, py - 0.2, 0.6], [px + 0.2, py + 0.2, 1.0], green),
                ],
                r,
            );
            let (vx, vy) = (ox + rw * 0.5, oy + 0.05);
            add(
                &mut m,
                ObjectClass::Tv,
                &[
                    ([vx - 0.6, vy, 0.0], [vx + 0.6, vy + 0.4, 0.5], wood),
                    ([vx - 0.45, vy + 0.15, 0.55], [vx + 0.45, vy + 0.2, 1.1], black),
                    ([vx - 0.05, vy + 0.15, 0.5], [vx + 0.05, vy + 0.2, 0.55], black),
                ],
                r,
            );
        }
    }
    Scene {
        name: format!("synthetic-house-{seed}"),
        seed,
        mesh: m,
        instances,
        rooms,
        bounds_min: [0.0, 0.0],
        bounds_max: [w, d],
    }
}

/// A wall box from `lo` to `hi` (xy), optionally with a 0.9 m door opening (2.05 m high, with a
/// lintel above) centred along `axis` (0 = x, 1 = y).
fn wall_segment(m: &mut SceneMesh, lo: [f32; 2], hi: [f32; 2], axis: usize, door: bool, h: f32, mat: u16) {
    let bx = |m: &mut SceneMesh, a: [f32; 2], b: [f32; 2], z0: f32, z1: f32| {
        m.add_box([a[0], a[1], z0], [b[0], b[1], z1], 0, ObjectClass::Wall, mat);
    };
    if !door {
        bx(m, lo, hi, 0.0, h);
        return;
    }
    let mid = (lo[axis] + hi[axis]) / 2.0;
    let (d0, d1) = (mid - 0.45, mid + 0.45);
    let mut a_hi = hi;
    a_hi[axis] = d0;
    let mut b_lo = lo;
    b_lo[axis] = d1;
    let mut l_lo = lo;
    l_lo[axis] = d0;
    let mut l_hi = hi;
    l_hi[axis] = d1;
    bx(m, lo, a_hi, 0.0, h);
    bx(m, b_lo, hi, 0.0, h);
    bx(m, l_lo, l_hi, 2.05, h);
}

/// A table-like part list: a top of half-extent `half` at height `h` and four square legs.
fn legged(c: [f32; 2], half: [f32; 2], h: f32, leg: f32, mat: u16) -> Vec<([f32; 3], [f32; 3], u16)> {
    let mut parts = vec![(
        [c[0] - half[0], c[1] - half[1], h - 0.04],
        [c[0] + half[0], c[1] + half[1], h],
        mat,
    )];
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let lx = c[0] + sx * (half[0] - leg);
        let ly = c[1] + sy * (half[1] - leg);
        parts.push((
            [lx - leg / 2.0, ly - leg / 2.0, 0.0],
            [lx + leg / 2.0, ly + leg / 2.0, h - 0.04],
            mat,
        ));
    }
    parts
}
