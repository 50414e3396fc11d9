//! A minimal ObjectNav world for runtime tests and smoke runs: one walled rectangular room with
//! six box-shaped goal objects (one per goal category) and a ray-cast RGB-D + semantic camera.
//!
//! It is NOT the embedded world (th-world): distances are Euclidean, "viewpoints" are every
//! point within `success_radius_m` of an object's box, and the agent does not slide along walls.
//! It exists so that the runtime and the evaluation harness can be tested without the full
//! world, with the same `Environment` / `Oracle` contract (habitat-lab action space and
//! metric definitions: success = STOP with DTG < 0.1 m, SPL = S · d0 / max(d0, path)).

use crate::stages::WorldBackend;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use th_types::{
    Action, CameraIntrinsics, Category, EnvError, Environment, EpisodeInfo, EpisodeMetrics, GtFrame,
    ObjectClass, Observation, Oracle, Pose, StepInfo,
};

/// Settings of a [`BoxWorld`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxWorldConfig {
    pub seed: u64,
    pub episodes: usize,
    pub width: usize,
    pub height: usize,
    pub max_steps: u32,
    /// Room size, metres.
    pub room: [f32; 2],
}

impl Default for BoxWorldConfig {
    fn default() -> Self {
        BoxWorldConfig {
            seed: 1,
            episodes: 4,
            width: 160,
            height: 120,
            max_steps: 500,
            room: [8.0, 6.0],
        }
    }
}

/// Forward step, metres (habitat ObjectNav: 0.25).
const FORWARD_M: f32 = 0.25;
/// Turn and tilt step, degrees (habitat ObjectNav: 30).
const TURN_DEG: f32 = 30.0;
/// Agent radius used for collisions, metres (habitat: 0.18).
const AGENT_RADIUS_M: f32 = 0.18;
/// Viewpoint radius around an object's box, metres (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics: viewpoints within 1.0 m).
const VIEWPOINT_RADIUS_M: f32 = 1.0;
/// Success distance to the nearest viewpoint, metres (released L3MVN `agents/sem_exp.py`: 0.1).
const SUCCESS_DTG_M: f32 = 0.1;
const WALL_HEIGHT_M: f32 = 2.5;

#[derive(Debug, Clone, Copy)]
struct BoxObj {
    id: u16,
    class: ObjectClass,
    min: [f32; 3],
    max: [f32; 3],
}

/// The box-room world.
pub struct BoxWorld {
    cfg: BoxWorldConfig,
    cam: CameraIntrinsics,
    objects: Vec<BoxObj>,
    /// World-frame agent state.
    pos: [f32; 2],
    yaw: f32,
    tilt_deg: f32,
    start: (f32, f32, f32),
    goal: Category,
    episode: u64,
    steps: u32,
    started: bool,
    done: bool,
    stop_called: bool,
    path: f32,
    d0: f32,
    gt_class: Vec<u8>,
    gt_inst: Vec<u16>,
}

impl BoxWorld {
    pub fn new(cfg: BoxWorldConfig) -> Result<BoxWorld, EnvError> {
        th_types::observation::check_image_size(cfg.width, cfg.height)
            .map_err(|e| EnvError::Other(e.to_string()))?;
        if !(cfg.room[0] >= 4.0 && cfg.room[1] >= 4.0 && cfg.room.iter().all(|v| v.is_finite())) {
            return Err(EnvError::Other("box world room must be at least 4 x 4 m".into()));
        }
        let cam = CameraIntrinsics {
            width: cfg.width as u32,
            height: cfg.height as u32,
            ..CameraIntrinsics::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let classes = [
            ObjectClass::Chair,
            ObjectClass::Bed,
            ObjectClass::PottedPlant,
            ObjectClass::Toilet,
            ObjectClass::Tv,
            ObjectClass::Sofa,
        ];
        let (w, h) = (cfg.room[0], cfg.room[1]);
        // Objects along the walls: perimeter slots, shuffled per seed.
        let slots = [
            (0.15, 0.2),
            (0.5, 0.2),
            (0.85, 0.2),
            (0.15, 0.8),
            (0.5, 0.8),
            (0.85, 0.8),
        ];
        let mut order: Vec<usize> = (0..6).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.gen_range(0..=i));
        }
        let objects = classes
            .iter()
            .zip(order)
            .enumerate()
            .map(|(i, (&class, s))| {
                let (fx, fy) = slots[s];
                let (cx, cy) = (fx * w, fy * h);
                let half = 0.35;
                BoxObj {
                    id: i as u16 + 1,
                    class,
                    min: [cx - half, cy - half, 0.0],
                    max: [cx + half, cy + half, 0.9],
                }
            })
            .collect();
        let n = cfg.width * cfg.height;
        Ok(BoxWorld {
            cfg,
            cam,
            objects,
            pos: [0.0; 2],
            yaw: 0.0,
            tilt_deg: 0.0,
            start: (0.0, 0.0, 0.0),
            goal: Category::Chair,
            episode: 0,
            steps: 0,
            started: false,
            done: false,
            stop_called: false,
            path: 0.0,
            d0: 0.0,
            gt_class: vec![0; n],
            gt_inst: vec![0; n],
        })
    }

    fn free(&self, p: [f32; 2]) -> bool {
        let r = AGENT_RADIUS_M;
        if p[0] < r || p[1] < r || p[0] > self.cfg.room[0] - r || p[1] > self.cfg.room[1] - r {
            return false;
        }
        !self
            .objects
            .iter()
            .any(|o| p[0] > o.min[0] - r && p[0] < o.max[0] + r && p[1] > o.min[1] - r && p[1] < o.max[1] + r)
    }

    fn dtg(&self) -> f32 {
        self.objects
            .iter()
            .filter(|o| o.class.category() == Some(self.goal))
            .map(|o| {
                let dx = (o.min[0] - self.pos[0]).max(0.0).max(self.pos[0] - o.max[0]);
                let dy = (o.min[1] - self.pos[1]).max(0.0).max(self.pos[1] - o.max[1]);
                ((dx * dx + dy * dy).sqrt() - VIEWPOINT_RADIUS_M).max(0.0)
            })
            .fold(f32::INFINITY, f32::min)
    }

    fn render(&mut self, obs: &mut Observation) {
        let (w, h) = (self.cfg.width, self.cfg.height);
        let f = self.cam.focal_px();
        let (cx, cy) = self.cam.centre_px();
        let (sy, cyaw) = self.yaw.sin_cos();
        let (st, ct) = self.tilt_deg.to_radians().sin_cos();
        let fwd = [ct * cyaw, ct * sy, st];
        let up = [-st * cyaw, -st * sy, ct];
        let right = [sy, -cyaw, 0.0];
        let eye = [self.pos[0], self.pos[1], self.cam.camera_height_m];
        for v in 0..h {
            for u in 0..w {
                let xr = (u as f32 - cx) / f;
                let yu = (cy - v as f32) / f;
                let d: [f32; 3] = std::array::from_fn(|k| right[k] * xr + up[k] * yu + fwd[k]);
                let (t, class, inst) = self.cast(eye, d);
                let i = v * w + u;
                let depth = if t >= self.cam.min_depth_m && t <= self.cam.max_depth_m {
                    t
                } else {
                    0.0
                };
                obs.depth[i] = depth;
                let base = class_colour(class);
                let shade = (1.0 - (t / 12.0).min(0.6)).max(0.3);
                for (k, b) in base.iter().enumerate() {
                    obs.rgb[i * 3 + k] = (*b as f32 * shade) as u8;
                }
                self.gt_class[i] = class as u8;
                self.gt_inst[i] = inst;
            }
        }
    }

    /// Nearest hit along `eye + t d` (t = z-depth, since d's forward component is 1).
    fn cast(&self, eye: [f32; 3], d: [f32; 3]) -> (f32, ObjectClass, u16) {
        let mut best = (f32::INFINITY, ObjectClass::None, 0u16);
        if d[2] < -1e-6 {
            best = (-eye[2] / d[2], ObjectClass::Floor, 0);
        } else if d[2] > 1e-6 {
            best = ((WALL_HEIGHT_M - eye[2]) / d[2], ObjectClass::Ceiling, 0);
        }
        // Walls: the room's inner faces.
        for (axis, lim) in [(0, 0.0), (0, self.cfg.room[0]), (1, 0.0), (1, self.cfg.room[1])] {
            if d[axis].abs() > 1e-9 {
                let t = (lim - eye[axis]) / d[axis];
                if t > 0.0 && t < best.0 {
                    best = (t, ObjectClass::Wall, 0);
                }
            }
        }
        for o in &self.objects {
            if let Some(t) = ray_box(eye, d, o.min, o.max) {
                if t < best.0 {
                    best = (t, o.class, o.id);
                }
            }
        }
        best
    }

    fn write_pose(&self, obs: &mut Observation) {
        let (x0, y0, yaw0) = self.start;
        let (s, c) = (-yaw0).sin_cos();
        let (dx, dy) = (self.pos[0] - x0, self.pos[1] - y0);
        obs.episode = self.episode;
        obs.step = self.steps;
        obs.goal = self.goal.id();
        obs.camera = self.cam;
        obs.pose = Pose::new(c * dx - s * dy, s * dx + c * dy, self.yaw - yaw0);
        obs.tilt_deg = self.tilt_deg;
    }
}

fn ray_box(o: [f32; 3], d: [f32; 3], min: [f32; 3], max: [f32; 3]) -> Option<f32> {
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-9 {
            if o[k] < min[k] || o[k] > max[k] {
                return None;
            }
        } else {
            let (a, b) = ((min[k] - o[k]) / d[k], (max[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

fn class_colour(c: ObjectClass) -> [u8; 3] {
    match c {
        ObjectClass::Floor => [150, 120, 90],
        ObjectClass::Wall => [200, 200, 190],
        ObjectClass::Ceiling => [230, 230, 230],
        ObjectClass::None => [0, 0, 0],
        other => {
            let k = other as u8 as u32;
            [
                (k * 53 % 200 + 40) as u8,
                (k * 97 % 200 + 40) as u8,
                (k * 151 % 200 + 40) as u8,
            ]
        }
    }
}

impl Environment for BoxWorld {
    fn num_episodes(&self) -> usize {
        self.cfg.episodes
    }

    fn reset(&mut self, index: usize, obs: &mut Observation) -> Result<EpisodeInfo, EnvError> {
        if index >= self.cfg.episodes {
            return Err(EnvError::NoSuchEpisode {
                index,
                count: self.cfg.episodes,
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.cfg.seed ^ (index as u64 + 1).wrapping_mul(0x9E37_79B9));
        self.goal = Category::GOALS[index % Category::GOALS.len()];
        let [w, h] = self.cfg.room;
        let mut p = [w / 2.0, h / 2.0];
        for _ in 0..1000 {
            let q = [rng.gen_range(0.5..w - 0.5), rng.gen_range(0.5..h - 0.5)];
            if self.free(q) {
                p = q;
                break;
            }
        }
        self.pos = p;
        self.yaw = rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI);
        self.tilt_deg = 0.0;
        self.start = (p[0], p[1], self.yaw);
        self.episode = self.cfg.seed.wrapping_mul(1_000_003).wrapping_add(index as u64);
        self.steps = 0;
        self.started = true;
        self.done = false;
        self.stop_called = false;
        self.path = 0.0;
        self.d0 = self.dtg();
        obs.set_size(self.cfg.width, self.cfg.height)
            .map_err(|e| EnvError::Other(e.to_string()))?;
        self.write_pose(obs);
        self.render(obs);
        Ok(EpisodeInfo {
            episode: self.episode,
            goal: self.goal,
            max_steps: self.cfg.max_steps,
        })
    }

    fn step(&mut self, action: Action, obs: &mut Observation) -> Result<StepInfo, EnvError> {
        if !self.started {
            return Err(EnvError::NotStarted);
        }
        if self.done {
            return Err(EnvError::EpisodeOver);
        }
        let mut collided = false;
        match action {
            Action::Stop => self.stop_called = true,
            Action::MoveForward => {
                let q = [
                    self.pos[0] + FORWARD_M * self.yaw.cos(),
                    self.pos[1] + FORWARD_M * self.yaw.sin(),
                ];
                if self.free(q) {
                    self.path += FORWARD_M;
                    self.pos = q;
                } else {
                    collided = true;
                }
            }
            Action::TurnLeft => self.yaw = th_types::geometry::wrap_angle(self.yaw + TURN_DEG.to_radians()),
            Action::TurnRight => self.yaw = th_types::geometry::wrap_angle(self.yaw - TURN_DEG.to_radians()),
            Action::LookUp => self.tilt_deg = (self.tilt_deg + TURN_DEG).min(30.0),
            Action::LookDown => self.tilt_deg = (self.tilt_deg - TURN_DEG).max(-60.0),
        }
        self.steps += 1;
        self.done = self.stop_called || self.steps >= self.cfg.max_steps;
        self.write_pose(obs);
        self.render(obs);
        Ok(StepInfo {
            done: self.done,
            collided,
            steps: self.steps,
        })
    }
}

impl Oracle for BoxWorld {
    fn gt_frame(&self, out: &mut GtFrame) {
        let n = self.gt_class.len();
        out.episode = self.episode;
        out.step = self.steps;
        out.width = self.cfg.width as u32;
        out.height = self.cfg.height as u32;
        out.class[..n].copy_from_slice(&self.gt_class);
        out.instance[..n].copy_from_slice(&self.gt_inst);
    }

    fn metrics(&self) -> EpisodeMetrics {
        let dtg = self.dtg();
        let success = self.stop_called && dtg < SUCCESS_DTG_M;
        let ratio = if self.d0 > 0.0 {
            self.d0 / self.d0.max(self.path)
        } else {
            1.0
        };
        let progress = if self.d0 > 0.0 {
            (1.0 - dtg / self.d0).max(0.0)
        } else {
            1.0
        };
        EpisodeMetrics {
            success,
            spl: if success { ratio } else { 0.0 },
            soft_spl: progress * ratio,
            dtg,
            start_dtg: self.d0,
            path_length: self.path,
            steps: self.steps,
            stop_called: self.stop_called,
        }
    }
}

impl WorldBackend for BoxWorld {
    fn scene_seed(&self, _index: usize) -> u64 {
        self.cfg.seed
    }

    fn episode_id(&self, index: usize) -> String {
        format!("box/s{}/e{index}", self.cfg.seed)
    }

    fn agent_position(&self) -> [f32; 2] {
        self.pos
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_and_moves() {
        let mut w = BoxWorld::new(BoxWorldConfig::default()).unwrap();
        let mut obs = Observation::new_boxed();
        let info = w.reset(0, &mut obs).unwrap();
        assert_eq!(info.goal, Category::Chair);
        let valid = obs.depth_slice().iter().filter(|&&d| d > 0.0).count();
        assert!(valid > obs.pixels() / 4, "{valid}");
        let mut gt = GtFrame::new_boxed();
        w.gt_frame(&mut gt);
        assert!(gt.class[..gt.pixels()].contains(&(ObjectClass::Floor as u8)));
        let p0 = obs.pose;
        assert!(p0.x.abs() < 1e-5 && p0.y.abs() < 1e-5 && p0.yaw.abs() < 1e-5);
        w.step(Action::TurnLeft, &mut obs).unwrap();
        assert!((obs.pose.yaw - 30f32.to_radians()).abs() < 1e-4);
        let s = w.step(Action::Stop, &mut obs).unwrap();
        assert!(s.done);
        assert!(w.step(Action::MoveForward, &mut obs).is_err());
        assert!(w.reset(99, &mut obs).is_err());
    }
}
