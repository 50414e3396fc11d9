//! [`EmbeddedWorld`]: procedural scenes + episodes behind [`th_types::Environment`] (what the
//! agent sees) and [`th_types::Oracle`] (ground truth for metrics and named sensor models).

use crate::agent::{ActionSpace, AgentState};
use crate::config::{SuccessMode, WorldConfig};
use crate::coverage::{clearance_m, floor_area_m2, nearest_object, SeenFloor};
use crate::episodes::{goal_set, sample_episodes, EpisodeSpec, GoalSet};
use crate::error::WorldError;
use crate::furniture_swap::{load_catalog, swap_furniture};
use crate::geodesic::distance_at;
use crate::metrics::EpisodeTracker;
use crate::navgrid::NavGrid;
use crate::procgen::{generate_scene, Preset};
use crate::render::{CameraPose, RenderOutput, Renderer};
use crate::scene::Scene;
use crate::scene_files::SceneFileRecord;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use th_types::{
    Action, Category, EndAnalysis, EnvError, Environment, EpisodeInfo, EpisodeMetrics, GtFrame, Observation,
    Oracle, StepInfo,
};

/// One scene with everything derived from it.
pub struct SceneBundle {
    pub scene: Scene,
    pub grid: NavGrid,
    pub renderer: Renderer,
    /// Goal sets of the goal categories present in the scene, in [`Category::GOALS`] order.
    pub goals: Vec<GoalSet>,
}

impl SceneBundle {
    /// Builds the grid, renderer and goal sets of `scene`.
    pub fn new(scene: Scene, cfg: &WorldConfig) -> Result<SceneBundle, WorldError> {
        let mut b = SceneBundle::without_goals(scene, cfg)?;
        // Viewpoint visibility reads only the instance labels: no colour.
        b.renderer.set_rgb(false);
        b.goals = Category::GOALS
            .iter()
            .filter_map(|&c| goal_set(&b.scene, &b.grid, &mut b.renderer, cfg, c))
            .collect();
        b.renderer.set_rgb(true);
        Ok(b)
    }

    /// The grid and renderer of `scene`, with no goal set yet (a dataset brings its own).
    pub fn without_goals(scene: Scene, cfg: &WorldConfig) -> Result<SceneBundle, WorldError> {
        let grid = NavGrid::build(&scene.mesh, cfg.nav());
        if grid.largest_island == 0 {
            return Err(WorldError::NoNavigableFloor {
                scene: scene.name.clone(),
            });
        }
        // Loaded meshes have no known winding: draw both faces.
        let renderer = if cfg.loads_scenes() {
            Renderer::with_options(
                &scene.mesh,
                crate::render::RenderOptions {
                    cull_back_faces: false,
                    ..crate::render::RenderOptions::default()
                },
            )
        } else {
            Renderer::new(&scene.mesh)
        };
        Ok(SceneBundle {
            scene,
            grid,
            renderer,
            goals: Vec::new(),
        })
    }

    pub fn goal(&self, c: Category) -> Option<&GoalSet> {
        self.goals.iter().find(|g| g.category == c)
    }
}

/// The running episode.
pub(crate) struct Running {
    pub(crate) index: usize,
    pub(crate) start: AgentState,
    pub(crate) agent: AgentState,
    pub(crate) tracker: EpisodeTracker,
    /// Floor cells the camera saw (failure analysis only).
    pub(crate) seen: SeenFloor,
    /// The episode's message id: [`episode_key`] of its id.
    pub(crate) key: u64,
}

/// The embedded ObjectNav world.
pub struct EmbeddedWorld {
    cfg: WorldConfig,
    preset: Preset,
    scenes: Vec<SceneBundle>,
    episodes: Vec<EpisodeSpec>,
    /// Shade the observation's colour image (see [`EmbeddedWorld::set_render_rgb`]).
    render_rgb: bool,
    pub(crate) running: Option<Running>,
    gt_instance: Vec<u16>,
    gt_class: Vec<u8>,
    last_step: u32,
    pub(crate) scene_files: Vec<SceneFileRecord>,
    pub(crate) notes: Vec<String>,
    /// Per-episode start distance given by a dataset (`info.geodesic_distance`), used as d0.
    pub(crate) start_d0: Vec<Option<f32>>,
}

/// Scene seed `k` of a run seed (SplitMix64 of both, so neighbouring runs share no scenes).
pub fn scene_seed(run_seed: u64, k: u64) -> u64 {
    let mut z = run_seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(k.wrapping_add(1).wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The message id of an episode: 52 bits of SHA-256 of its id string (exact in JSON), never 0.
/// Every per-episode random draw (sensor models, the policy) is seeded from it, so an episode
/// gives the same result alone, in a shard or in the full list.
pub fn episode_key(id: &str) -> u64 {
    use sha2::Digest;
    let h = sha2::Sha256::digest(id.as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&h[..8]);
    (u64::from_le_bytes(b) & ((1 << 52) - 1)).max(1)
}

impl EmbeddedWorld {
    /// Builds the scenes and episodes of `cfg`: procedural houses of its preset, the glTF
    /// buildings of `[world] scene`, or the episodes of a habitat dataset (`[world] dataset`).
    /// Deterministic: the same config gives the same scenes and episodes.
    pub fn new(cfg: &WorldConfig) -> Result<EmbeddedWorld, WorldError> {
        cfg.validate()?;
        if !cfg.dataset.is_empty() {
            return crate::dataset_world::build(cfg);
        }
        if !cfg.scene.is_empty() {
            let buildings = crate::scene_files::load_buildings(cfg)?;
            let files = buildings.iter().map(|b| b.record.clone()).collect();
            let notes: Vec<String> = buildings.iter().flat_map(|b| b.notes.clone()).collect();
            let scenes = buildings.into_iter().flat_map(|b| b.scenes).collect();
            let mut w = EmbeddedWorld::from_scenes(cfg, scenes)?;
            w.scene_files = files;
            w.notes.splice(0..0, notes);
            return Ok(w);
        }
        let preset = cfg.validate()?;
        // Real furniture (issue 2 item 7): loaded once, swapped into every generated scene.
        let catalog = load_catalog(cfg)?;
        let wanted_scenes = cfg.episodes.div_ceil(cfg.episodes_per_scene);
        let max_tries = wanted_scenes * 3 + 2;
        let mut supply = (0..max_tries).map(|k| {
            let seed = scene_seed(cfg.seed, k as u64);
            generate_scene(preset, seed).map(|mut s| {
                if let Some(cat) = &catalog {
                    swap_furniture(&mut s, cat);
                }
                s
            })
        });
        Self::build(cfg, &mut supply, false)
    }

    /// Builds the episode list of `cfg` on the given scenes (procedural or loaded; each one
    /// storey with its floor at z = 0): episodes are drawn on them in turn, `episodes_per_scene`
    /// at a time, until `cfg.episodes` are reached or no scene gives another. The one
    /// constructor behind [`EmbeddedWorld::new`].
    pub fn from_scenes(cfg: &WorldConfig, scenes: Vec<Scene>) -> Result<EmbeddedWorld, WorldError> {
        cfg.validate()?;
        let mut supply = scenes.into_iter().map(Ok);
        Self::build(cfg, &mut supply, true)
    }

    /// `cycle`: a finite list of scenes drawn from round after round (loaded buildings);
    /// otherwise every scene is used once (procedural houses, generated until enough).
    fn build(
        cfg: &WorldConfig,
        supply: &mut dyn Iterator<Item = Result<Scene, WorldError>>,
        cycle: bool,
    ) -> Result<EmbeddedWorld, WorldError> {
        let preset = cfg.validate()?;
        let params = preset.params();
        let mut scenes: Vec<SceneBundle> = Vec::new();
        let mut rngs: Vec<ChaCha8Rng> = Vec::new();
        let mut drawn: Vec<usize> = Vec::new();
        let mut episodes: Vec<EpisodeSpec> = Vec::new();
        let mut notes = Vec::new();
        let mut tried = 0;
        let mut last_why = String::from("no scene gave an episode");
        let draw = |k: usize,
                    b: &SceneBundle,
                    rng: &mut ChaCha8Rng,
                    done: usize,
                    episodes: &mut Vec<EpisodeSpec>| {
            let want = cfg.episodes_per_scene.min(cfg.episodes - episodes.len());
            let mut eps = sample_episodes(
                k,
                &b.scene,
                &b.grid,
                &b.goals,
                &params,
                cfg,
                preset.name(),
                want,
                rng,
            );
            if cycle {
                for (j, e) in eps.iter_mut().enumerate() {
                    e.id = format!("{}-{}", b.scene.name, done + j);
                }
            }
            let n = eps.len();
            episodes.extend(eps);
            n
        };
        while episodes.len() < cfg.episodes {
            let Some(next) = supply.next() else { break };
            tried += 1;
            let bundle = match next.and_then(|s| SceneBundle::new(s, cfg)) {
                Ok(b) => b,
                Err(e) if !cycle => {
                    last_why = e.to_string();
                    continue;
                }
                Err(e) => return Err(e),
            };
            if cycle {
                let missing: Vec<&str> = Category::GOALS
                    .iter()
                    .filter(|&&c| params.weight(c) > 0.0)
                    .filter(|&&c| bundle.goal(c).is_none_or(|g| g.viewpoints.is_empty()))
                    .map(|c| c.name())
                    .collect();
                if !missing.is_empty() {
                    let note = format!(
                        "scene {}: no reachable {}; those goals are skipped",
                        bundle.scene.name,
                        missing.join(", ")
                    );
                    tracing::warn!("{note}");
                    notes.push(note);
                }
            }
            let mut rng = ChaCha8Rng::seed_from_u64(bundle.scene.seed ^ 0xe915_0de5);
            let k = scenes.len();
            let n = draw(k, &bundle, &mut rng, 0, &mut episodes);
            if n == 0 && !cycle {
                last_why = format!(
                    "scene seed {} has no start/goal pair within the preset's limits",
                    bundle.scene.seed
                );
                continue;
            }
            scenes.push(bundle);
            rngs.push(rng);
            drawn.push(n);
        }
        // Loaded scenes: further rounds over the same scenes.
        while cycle && episodes.len() < cfg.episodes {
            let before = episodes.len();
            for k in 0..scenes.len() {
                if episodes.len() >= cfg.episodes {
                    break;
                }
                let n = draw(k, &scenes[k], &mut rngs[k], drawn[k], &mut episodes);
                drawn[k] += n;
            }
            if episodes.len() == before {
                break;
            }
        }
        if cycle && episodes.is_empty() {
            let names: Vec<String> = scenes.iter().map(|b| b.scene.name.clone()).collect();
            if scenes
                .iter()
                .all(|b| b.goals.iter().all(|g| g.viewpoints.is_empty()))
            {
                return Err(WorldError::NoGoalCategory {
                    scene: names.join(", "),
                    categories: Category::GOALS
                        .iter()
                        .map(|c| c.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
        if episodes.is_empty() || (!cycle && episodes.len() < cfg.episodes) {
            return Err(WorldError::NoValidEpisode {
                preset: preset.name().into(),
                seed: cfg.seed,
                tried,
                why: format!(
                    "got {} of {} episodes; last: {last_why}",
                    episodes.len(),
                    cfg.episodes
                ),
            });
        }
        if episodes.len() < cfg.episodes {
            let note = format!(
                "the scenes give {} distinct episodes of the {} asked for; running those",
                episodes.len(),
                cfg.episodes
            );
            tracing::warn!("{note}");
            notes.push(note);
        }
        Ok(EmbeddedWorld::assemble(cfg, preset, scenes, episodes, notes))
    }

    /// The world over built scenes and episodes.
    pub(crate) fn assemble(
        cfg: &WorldConfig,
        preset: Preset,
        scenes: Vec<SceneBundle>,
        episodes: Vec<EpisodeSpec>,
        notes: Vec<String>,
    ) -> EmbeddedWorld {
        let n = cfg.width as usize * cfg.height as usize;
        EmbeddedWorld {
            cfg: cfg.clone(),
            preset,
            scenes,
            episodes,
            render_rgb: true,
            running: None,
            gt_instance: vec![0; n],
            gt_class: vec![0; n],
            last_step: 0,
            scene_files: Vec::new(),
            notes,
            start_d0: Vec::new(),
        }
    }

    /// The scene files the world was built from, with their hashes (empty for procedural houses).
    pub fn scene_files(&self) -> &[SceneFileRecord] {
        &self.scene_files
    }

    /// What was skipped while building the world (categories a scene lacks, bad dataset episodes,
    /// most of a scene removed by the mapping's ignore entries).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// Whether observations get a colour image (default: yes). Off, the renderer computes only
    /// depth and the ground-truth labels (about half the frame time) and `Observation::rgb` is
    /// all zero: for pipelines where no stage reads the colour.
    pub fn set_render_rgb(&mut self, on: bool) {
        self.render_rgb = on;
    }

    pub fn render_rgb(&self) -> bool {
        self.render_rgb
    }

    pub fn preset(&self) -> Preset {
        self.preset
    }

    /// The dataset record of episode `i`.
    pub fn episode_spec(&self, i: usize) -> Option<&EpisodeSpec> {
        self.episodes.get(i)
    }

    /// All episodes.
    pub fn episode_specs(&self) -> &[EpisodeSpec] {
        &self.episodes
    }

    /// The scene of episode `i`.
    pub fn scene_for(&self, i: usize) -> Option<&Scene> {
        self.bundle_for(i).map(|b| &b.scene)
    }

    /// The scene bundle (grid, goal sets) of episode `i`.
    pub fn bundle_for(&self, i: usize) -> Option<&SceneBundle> {
        self.episodes.get(i).and_then(|e| self.scenes.get(e.scene_index))
    }

    /// All scenes.
    pub fn scenes(&self) -> &[SceneBundle] {
        &self.scenes
    }

    /// World x, y of the agent (ground truth; evaluation and pictures only).
    pub fn agent_world_position(&self) -> Option<[f32; 2]> {
        self.running.as_ref().map(|r| r.agent.position)
    }

    /// DTG and success-zone membership of a world point for episode `i`.
    fn judge(&self, i: usize, p: [f32; 2]) -> (f32, bool) {
        let (Some(e), Some(b)) = (self.episodes.get(i), self.bundle_for(i)) else {
            return (f32::INFINITY, false);
        };
        let Some(g) = b.goal(e.category) else {
            return (f32::INFINITY, false);
        };
        match self.cfg.success_mode {
            SuccessMode::Viewpoint => {
                let d = distance_at(&b.grid, &g.field, p);
                (d, d < self.cfg.success_distance_m)
            }
            SuccessMode::GibsonRegion => {
                let d = distance_at(&b.grid, &g.region_field, p);
                let inside = b
                    .grid
                    .index_of(p)
                    .is_some_and(|c| g.region_field.get(c) == Some(&0.0));
                (if inside { 0.0 } else { d }, inside)
            }
        }
    }

    fn space(&self) -> ActionSpace {
        ActionSpace {
            forward_m: self.cfg.forward_step_m,
            turn_rad: self.cfg.turn_deg.to_radians(),
            tilt_deg: self.cfg.tilt_deg,
            min_tilt_deg: self.cfg.min_tilt_deg,
            max_tilt_deg: self.cfg.max_tilt_deg,
        }
    }

    /// Renders the agent's view into `obs` and the ground-truth buffers.
    fn observe(&mut self, obs: &mut Observation) -> Result<(), EnvError> {
        let run = self.running.as_ref().ok_or(EnvError::NotStarted)?;
        let e = &self.episodes[run.index];
        obs.set_size(self.cfg.width as usize, self.cfg.height as usize)
            .map_err(|err| EnvError::Other(err.to_string()))?;
        let intr = self.cfg.intrinsics();
        let cam = CameraPose {
            position: [
                run.agent.position[0],
                run.agent.position[1],
                self.cfg.camera_height_m,
            ],
            yaw: run.agent.yaw,
            tilt_deg: run.agent.tilt_deg,
        };
        let n = intr.width as usize * intr.height as usize;
        let bundle = &mut self.scenes[e.scene_index];
        bundle.renderer.set_rgb(self.render_rgb);
        if !self.render_rgb {
            // Nothing downstream reads the colour: a defined all-black image, not old frames.
            obs.rgb[..n * 3].fill(0);
        }
        bundle
            .renderer
            .render(
                &cam,
                &intr,
                RenderOutput {
                    rgb: &mut obs.rgb[..n * 3],
                    depth: &mut obs.depth[..n],
                    instance: &mut self.gt_instance[..n],
                    class: &mut self.gt_class[..n],
                },
            )
            .map_err(|err| EnvError::Other(err.to_string()))?;
        if let Some(run) = self.running.as_mut() {
            run.seen.mark(&bundle.grid, &cam, &intr, &obs.depth[..n]);
        }
        let run = self.running.as_ref().ok_or(EnvError::NotStarted)?;
        obs.t_capture_ns = th_types::clock::now_ns();
        obs.camera = intr;
        obs.episode = run.key;
        obs.step = run.tracker.steps;
        obs.goal = e.category.id();
        obs.pose = run.agent.relative_pose(&run.start);
        obs.tilt_deg = run.agent.tilt_deg;
        self.last_step = run.tracker.steps;
        Ok(())
    }
}

impl Environment for EmbeddedWorld {
    fn num_episodes(&self) -> usize {
        self.episodes.len()
    }

    fn reset(&mut self, index: usize, obs: &mut Observation) -> Result<EpisodeInfo, EnvError> {
        let e = self.episodes.get(index).ok_or(EnvError::NoSuchEpisode {
            index,
            count: self.episodes.len(),
        })?;
        let start = AgentState {
            position: e.start,
            yaw: e.start_yaw,
            tilt_deg: 0.0,
        };
        let goal = e.category;
        let key = episode_key(&e.id);
        let (dtg, zone) = self.judge(index, e.start);
        let d0 = match self.cfg.success_mode {
            // A dataset's stored geodesic distance is the episode's d0 (habitat's SPL).
            _ if self.start_d0.get(index).copied().flatten().is_some() => self.start_d0[index].unwrap_or(dtg),
            SuccessMode::Viewpoint => dtg,
            // SemExp: starting_distance = fmm distance to the dilated region + success_dist.
            SuccessMode::GibsonRegion => dtg + self.cfg.gibson_success_distance_m,
        };
        self.running = Some(Running {
            index,
            start,
            agent: start,
            tracker: EpisodeTracker::new(e.start, d0, dtg, zone),
            seen: SeenFloor::new(&self.scenes[e.scene_index].grid),
            key,
        });
        self.observe(obs)?;
        Ok(EpisodeInfo {
            episode: key,
            goal,
            max_steps: self.cfg.max_steps,
        })
    }

    fn step(&mut self, action: Action, obs: &mut Observation) -> Result<StepInfo, EnvError> {
        let space = self.space();
        let max_steps = self.cfg.max_steps;
        let run = self.running.as_ref().ok_or(EnvError::NotStarted)?;
        if run.tracker.done(max_steps) {
            return Err(EnvError::EpisodeOver);
        }
        let index = run.index;
        let scene_index = self.episodes[index].scene_index;
        let mut agent = run.agent;
        let outcome = agent.apply(action, &space, &self.scenes[scene_index].grid);
        let (dtg, zone) = self.judge(index, agent.position);
        let run = self.running.as_mut().ok_or(EnvError::NotStarted)?;
        run.agent = agent;
        run.tracker.record(agent.position, dtg, zone, outcome.stop);
        let done = run.tracker.done(max_steps);
        let steps = run.tracker.steps;
        self.observe(obs)?;
        Ok(StepInfo {
            done,
            collided: outcome.collided,
            steps,
        })
    }
}

impl Oracle for EmbeddedWorld {
    fn gt_frame(&self, out: &mut GtFrame) {
        let n = (self.cfg.width * self.cfg.height) as usize;
        out.width = self.cfg.width;
        out.height = self.cfg.height;
        out.episode = self.running.as_ref().map_or(0, |r| r.key);
        out.step = self.last_step;
        out.instance[..n].copy_from_slice(&self.gt_instance[..n]);
        out.class[..n].copy_from_slice(&self.gt_class[..n]);
    }

    fn metrics(&self) -> EpisodeMetrics {
        self.running
            .as_ref()
            .map(|r| r.tracker.metrics())
            .unwrap_or_default()
    }

    fn end_analysis(&self) -> EndAnalysis {
        let Some(run) = self.running.as_ref() else {
            return EndAnalysis::default();
        };
        let Some(b) = self.bundle_for(run.index) else {
            return EndAnalysis::default();
        };
        let p = run.agent.position;
        let near = nearest_object(&b.scene, p);
        EndAnalysis {
            nearest_class: near.map(|n| n.0 as u8),
            nearest_m: near.map(|n| n.1),
            clearance_m: Some(clearance_m(&b.grid, p)).filter(|c| c.is_finite()),
            seen_area_m2: Some(run.seen.area_m2(&b.grid)),
            floor_area_m2: Some(floor_area_m2(&b.grid)),
        }
    }
}
