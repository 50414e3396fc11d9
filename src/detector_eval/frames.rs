//! The bench frames: fixed-seed houses, camera poses near goal instances and random ones, each
//! rendered with its ground truth (the simulator's side; the detector sees only the colour image).

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use th_types::{CameraIntrinsics, Category};
use th_world::assets::FurnitureCatalog;
use th_world::render::{bench::random_pose, CameraPose, Frame, Renderer};
use th_world::{Scene, WorldConfig};

/// Which frames to render.
#[derive(Debug, Clone)]
pub struct FrameSet {
    pub preset: String,
    pub first_seed: u64,
    pub houses: usize,
    /// Poses 1–3.5 m from a goal instance, facing it, per house.
    pub near_goal_per_house: usize,
    /// Random poses per house.
    pub random_per_house: usize,
    /// Real furniture catalog folder ("" = procedural boxes).
    pub furniture_dir: String,
}

impl FrameSet {
    pub fn frames(&self) -> usize {
        self.houses * (self.near_goal_per_house + self.random_per_house)
    }
}

/// One house of the set, its renderer and its poses.
pub struct House {
    pub renderer: Renderer,
    pub poses: Vec<CameraPose>,
}

/// Loads the set's furniture catalog once (`None` = procedural boxes).
pub fn catalog(set: &FrameSet, cfg: &WorldConfig) -> anyhow::Result<Option<FurnitureCatalog>> {
    let wcfg = WorldConfig {
        furniture_dir: set.furniture_dir.clone(),
        ..cfg.clone()
    };
    Ok(th_world::furniture_swap::load_catalog(&wcfg)?)
}

/// Builds house `k` of `set` (deterministic from the seed).
pub fn house(
    set: &FrameSet,
    k: usize,
    cfg: &WorldConfig,
    catalog: Option<&FurnitureCatalog>,
) -> anyhow::Result<House> {
    let seed = set.first_seed + k as u64;
    let preset = th_world::Preset::from_name(&set.preset)?;
    let mut scene = th_world::generate_scene(preset, seed)
        .with_context(|| format!("house {} seed {seed}", set.preset))?;
    if let Some(cat) = catalog {
        th_world::furniture_swap::swap_furniture(&mut scene, cat);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xde7ec7);
    let mut poses = Vec::with_capacity(set.near_goal_per_house + set.random_per_house);
    let goals: Vec<_> = scene
        .instances
        .iter()
        .filter(|i| i.class.category().is_some_and(|c| Category::GOALS.contains(&c)))
        .collect();
    let h = cfg.camera_height_m;
    for _ in 0..set.near_goal_per_house {
        poses.push(match goals.len() {
            0 => random_pose(&scene, h, &mut rng),
            n => near_pose(&scene, goals[rng.gen_range(0..n)], h, &mut rng),
        });
    }
    for _ in 0..set.random_per_house {
        poses.push(random_pose(&scene, h, &mut rng));
    }
    let renderer = Renderer::new(&scene.mesh);
    Ok(House { renderer, poses })
}

/// A pose 1–3.5 m from `inst`'s centre inside a room and clear of every instance box (best of
/// 40 tries), facing the instance with up to 15° of yaw jitter, tilt 0 or -30°.
fn near_pose(scene: &Scene, inst: &th_world::Instance, h: f32, rng: &mut ChaCha8Rng) -> CameraPose {
    let c = [
        (inst.min[0] + inst.max[0]) / 2.0,
        (inst.min[1] + inst.max[1]) / 2.0,
    ];
    let inside_room = |x: f32, y: f32| {
        scene
            .rooms
            .iter()
            .any(|r| x > r.min[0] + 0.25 && x < r.max[0] - 0.25 && y > r.min[1] + 0.25 && y < r.max[1] - 0.25)
    };
    let clear = |x: f32, y: f32| {
        scene
            .instances
            .iter()
            .all(|i| x < i.min[0] - 0.2 || x > i.max[0] + 0.2 || y < i.min[1] - 0.2 || y > i.max[1] + 0.2)
    };
    let mut p = [c[0] + 1.5, c[1]];
    for _ in 0..40 {
        let d = rng.gen_range(1.0f32..3.5);
        let a = rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI);
        let q = [c[0] + d * a.cos(), c[1] + d * a.sin()];
        p = q;
        if inside_room(q[0], q[1]) && clear(q[0], q[1]) {
            break;
        }
    }
    let yaw = (c[1] - p[1]).atan2(c[0] - p[0]) + rng.gen_range(-0.26f32..0.26);
    CameraPose {
        position: [p[0], p[1], h],
        yaw,
        tilt_deg: if rng.gen_bool(0.5) { 0.0 } else { -30.0 },
    }
}

/// Renders `pose` into `frame`.
pub fn render(
    house: &mut House,
    pose: &CameraPose,
    intr: &CameraIntrinsics,
    frame: &mut Frame,
) -> anyhow::Result<()> {
    house.renderer.render(pose, intr, frame.output())?;
    Ok(())
}
