//! ObjectNav episodes built the way habitat-lab builds them (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics3.4, pirlnav
//! `object_nav_generator.py`): goal = every instance of the target category; viewpoints =
//! navigable cells (on the largest island) within 1.0 m of an instance's box from which it is
//! visible; start on the largest island (island radius ≥ 1.5 m) with a random yaw; geodesic to
//! the nearest viewpoint in the preset's range; near-straight episodes rejected with habitat's
//! sampling rate.

use crate::config::WorldConfig;
use crate::geodesic::{distance_at, distance_field};
use crate::navgrid::NavGrid;
use crate::procgen::PresetParams;
use crate::render::{CameraPose, Frame, Renderer};
use crate::scene::{Instance, Scene};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use th_types::Category;

/// Tilts at which visibility is tested, degrees (pirlnav: down, level, up).
pub const VIEW_TILTS_DEG: [f32; 3] = [0.0, -30.0, 30.0];

/// The goal of one category in one scene.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalSet {
    pub category: Category,
    /// Instance ids of the category.
    pub instances: Vec<u16>,
    /// Viewpoint cells (habitat rule), all instances merged.
    pub viewpoints: Vec<usize>,
    /// Viewpoint cells per instance, in [`GoalSet::instances`] order (to find the instance closest
    /// to a start, as habitat's `goals_sorted[0]`).
    pub instance_viewpoints: Vec<Vec<usize>>,
    /// Geodesic distance to the nearest viewpoint per cell.
    pub field: Vec<f32>,
    /// Navigable cells within the Gibson radius of any instance box (SemExp rule, no visibility).
    pub region: Vec<usize>,
    /// Geodesic distance to the region per cell.
    pub region_field: Vec<f32>,
}

/// One episode, as a dataset record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSpec {
    /// `<preset>-<scene seed>-<k>`.
    pub id: String,
    /// Index of the scene in the world.
    pub scene_index: usize,
    pub scene_seed: u64,
    pub category: Category,
    /// Start position (world x, y) and yaw (radians CCW from +x).
    pub start: [f32; 2],
    pub start_yaw: f32,
    /// Geodesic distance start → nearest viewpoint (habitat `info.geodesic_distance`), metres.
    pub d0: f32,
    /// Euclidean distance start → nearest viewpoint of the geodesically closest instance, metres.
    /// (habitat's generator stores the distance to that instance's centre instead,
    /// [`closest_object_distance`], reported by the calibration.)
    pub euclidean: f32,
    /// Goal instance ids.
    pub goal_instances: Vec<u16>,
    /// Viewpoint positions (world x, y).
    pub viewpoints: Vec<[f32; 2]>,
}

/// Horizontal distance from `p` to the footprint of `inst`'s box.
pub fn box_distance(inst: &Instance, p: [f32; 2]) -> f32 {
    let dx = (inst.min[0] - p[0]).max(0.0).max(p[0] - inst.max[0]);
    let dy = (inst.min[1] - p[1]).max(0.0).max(p[1] - inst.max[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Whether instance `inst` covers at least one pixel of a frame taken at `p`, facing its box
/// centre, at one of [`VIEW_TILTS_DEG`].
pub fn visible_from(
    renderer: &mut Renderer,
    frame: &mut Frame,
    cfg: &WorldConfig,
    inst: &Instance,
    p: [f32; 2],
) -> bool {
    let intr = cfg.viewpoint_intrinsics();
    let cx = 0.5 * (inst.min[0] + inst.max[0]);
    let cy = 0.5 * (inst.min[1] + inst.max[1]);
    let yaw = (cy - p[1]).atan2(cx - p[0]);
    VIEW_TILTS_DEG.iter().any(|&tilt| {
        let cam = CameraPose {
            position: [p[0], p[1], cfg.camera_height_m],
            yaw,
            tilt_deg: tilt,
        };
        renderer.render(&cam, &intr, frame.output()).is_ok() && frame.instance.contains(&inst.id)
    })
}

/// Viewpoint cells of one instance. Candidates on the largest island within
/// `viewpoint_max_distance_m` of the box are tested every `viewpoint_stride_cells` cells (on the
/// global grid lattice, so the result does not depend on the order of instances); a visible tested
/// cell stands for the candidates of its stride x stride block.
pub fn instance_viewpoints(
    grid: &NavGrid,
    renderer: &mut Renderer,
    frame: &mut Frame,
    cfg: &WorldConfig,
    inst: &Instance,
) -> Vec<usize> {
    let s = cfg.viewpoint_stride_cells.max(1);
    let reach = cfg.viewpoint_max_distance_m;
    let candidate = |i: usize| {
        grid.largest_island != 0
            && grid.island[i] == grid.largest_island
            && box_distance(inst, grid.cell_centre(i)) <= reach
    };
    let lo = grid.cell_of([inst.min[0] - reach, inst.min[1] - reach]);
    let hi = grid.cell_of([inst.max[0] + reach, inst.max[1] + reach]);
    let (r0, c0) = lo.unwrap_or((0, 0));
    let (r1, c1) = hi.unwrap_or((grid.rows - 1, grid.cols - 1));
    let mut out = Vec::new();
    let (rs, cs) = (r0 - r0 % s, c0 - c0 % s);
    for br in (rs..=r1).step_by(s) {
        for bc in (cs..=c1).step_by(s) {
            // The tested cell is the block's centre cell (or the first candidate in the block).
            let block: Vec<usize> = (br..(br + s).min(grid.rows))
                .flat_map(|r| (bc..(bc + s).min(grid.cols)).map(move |c| r * grid.cols + c))
                .filter(|&i| candidate(i))
                .collect();
            if block.is_empty() {
                continue;
            }
            let centre = (br + s / 2).min(grid.rows - 1) * grid.cols + (bc + s / 2).min(grid.cols - 1);
            let test = if block.contains(&centre) { centre } else { block[0] };
            if visible_from(renderer, frame, cfg, inst, grid.cell_centre(test)) {
                out.extend(block);
            }
        }
    }
    out.sort_unstable();
    out
}

/// Builds the goal of `category` in `scene`; `None` when the scene has no instance of it.
pub fn goal_set(
    scene: &Scene,
    grid: &NavGrid,
    renderer: &mut Renderer,
    cfg: &WorldConfig,
    category: Category,
) -> Option<GoalSet> {
    let insts: Vec<&Instance> = scene
        .instances
        .iter()
        .filter(|i| i.class.category() == Some(category))
        .collect();
    if insts.is_empty() {
        return None;
    }
    let mut frame = Frame::new(&cfg.viewpoint_intrinsics());
    let per_instance: Vec<Vec<usize>> = insts
        .iter()
        .map(|inst| instance_viewpoints(grid, renderer, &mut frame, cfg, inst))
        .collect();
    let mut viewpoints: Vec<usize> = per_instance.iter().flatten().copied().collect();
    viewpoints.sort_unstable();
    viewpoints.dedup();
    let region: Vec<usize> = (0..grid.navigable.len())
        .filter(|&i| {
            grid.navigable[i]
                && insts
                    .iter()
                    .any(|inst| box_distance(inst, grid.cell_centre(i)) <= cfg.gibson_success_distance_m)
        })
        .collect();
    Some(GoalSet {
        category,
        instances: insts.iter().map(|i| i.id).collect(),
        field: distance_field(grid, &viewpoints),
        region_field: distance_field(grid, &region),
        viewpoints,
        instance_viewpoints: per_instance,
        region,
    })
}

/// Tries at one drawn category before a new category is drawn.
const TRIES_PER_CATEGORY: usize = 30;

/// habitat pointnav generator's keep-probability for near-straight episodes:
/// `20 * (ratio - 0.98)^2`, used when ratio < the threshold.
pub fn straight_keep_probability(ratio: f32) -> f32 {
    (20.0 * (ratio - 0.98).powi(2)).clamp(0.0, 1.0)
}

/// Index (into [`GoalSet::instances`]) of the instance whose viewpoints are geodesically closest
/// to `start_cell`, as habitat's `goals_sorted[0]`; `None` when none is reachable.
pub fn closest_instance(grid: &NavGrid, goal: &GoalSet, start_cell: usize) -> Option<usize> {
    let from_start = distance_field(grid, &[start_cell]);
    let nearest = |vps: &Vec<usize>| {
        vps.iter()
            .filter_map(|&v| from_start.get(v).copied())
            .fold(f32::INFINITY, f32::min)
    };
    goal.instance_viewpoints
        .iter()
        .map(nearest)
        .enumerate()
        .filter(|(_, d)| d.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(k, _)| k)
}

/// habitat's stored `euclidean_distance`: from the start (on the floor) to the box centre of the
/// goal instance geodesically closest to it (`norm(s - goals_sorted[0].position)`, 3-D).
/// Infinity when no instance is reachable.
pub fn closest_object_distance(
    scene: &Scene,
    grid: &NavGrid,
    goal: &GoalSet,
    start_cell: usize,
    start: [f32; 2],
) -> f32 {
    let id = closest_instance(grid, goal, start_cell).and_then(|k| goal.instances.get(k));
    let Some(inst) = id.and_then(|&id| scene.instances.iter().find(|i| i.id == id)) else {
        return f32::INFINITY;
    };
    let c = [0, 1, 2].map(|k| 0.5 * (inst.min[k] + inst.max[k]));
    ((c[0] - start[0]).powi(2) + (c[1] - start[1]).powi(2) + c[2].powi(2)).sqrt()
}

/// Draws up to `count` episodes in one scene. Fewer (possibly none) come back when the scene
/// cannot give more valid ones.
#[allow(clippy::too_many_arguments)]
pub fn sample_episodes(
    scene_index: usize,
    scene: &Scene,
    grid: &NavGrid,
    goals: &[GoalSet],
    params: &PresetParams,
    cfg: &WorldConfig,
    preset_name: &str,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<EpisodeSpec> {
    let mut out = Vec::new();
    let island = grid.largest_island;
    if island == 0 || grid.island_radius_m(island) < cfg.island_radius_min_m {
        return out;
    }
    let island_cells = grid.island_cells(island);
    let usable: Vec<&GoalSet> = goals.iter().filter(|g| !g.viewpoints.is_empty()).collect();
    let total_w: f32 = usable.iter().map(|g| params.weight(g.category)).sum();
    if usable.is_empty() || total_w <= 0.0 {
        return out;
    }
    let (mu, sigma) = params.geodesic_lognormal();
    let (dmin, dmax) = params.geodesic_range;
    let mut attempts = 0;
    // The category of the episode being drawn: kept over failed tries (up to
    // `TRIES_PER_CATEGORY`), so that categories whose episodes are rejected more often (chairs
    // everywhere give near-straight paths) keep their share of the preset's mix.
    let mut pending: Option<(&GoalSet, usize)> = None;
    while out.len() < count && attempts < count * 60 {
        attempts += 1;
        let goal = match pending {
            Some((g, tries)) if tries < TRIES_PER_CATEGORY => {
                pending = Some((g, tries + 1));
                g
            }
            _ => {
                // Category by the preset's mix.
                let mut pick = rng.gen_range(0.0..total_w);
                let mut goal = usable[usable.len() - 1];
                for g in &usable {
                    pick -= params.weight(g.category);
                    if pick < 0.0 {
                        goal = g;
                        break;
                    }
                }
                pending = Some((goal, 1));
                goal
            }
        };
        // Target distance from the preset's log-normal (Box–Muller), clipped by resampling.
        let target = (0..20)
            .map(|_| {
                let u1: f32 = rng.gen_range(1e-6..1.0);
                let u2: f32 = rng.gen_range(0.0..1.0);
                let z = (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos();
                (mu + sigma * z).exp()
            })
            .find(|d| (dmin..=dmax).contains(d))
            .unwrap_or(params.geodesic_mean_median.1);
        // Start cells whose geodesic is closest to the target.
        let mut cands: Vec<(f32, usize)> = island_cells
            .iter()
            .filter_map(|&i| {
                let d = goal.field[i];
                (d.is_finite() && d >= dmin && d <= dmax).then(|| ((d - target).abs(), i))
            })
            .collect();
        if cands.is_empty() {
            continue;
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let near = cands
            .iter()
            .take_while(|c| c.0 < 0.15)
            .count()
            .max(cands.len().min(40));
        let cell = cands[rng.gen_range(0..near)].1;
        let start = grid.cell_centre(cell);
        let d0 = distance_at(grid, &goal.field, start);
        // Straight-line distance to the nearest viewpoint of the instance the geodesic goes to
        // (habitat's `goals_sorted[0]`), so that the ratio compares the path with its own
        // straight line.
        let vps = closest_instance(grid, goal, cell).and_then(|k| goal.instance_viewpoints.get(k));
        let euclid = vps
            .into_iter()
            .flatten()
            .map(|&v| {
                let q = grid.cell_centre(v);
                ((q[0] - start[0]).powi(2) + (q[1] - start[1]).powi(2)).sqrt()
            })
            .fold(f32::INFINITY, f32::min);
        if !(d0.is_finite() && d0 >= dmin && d0 <= dmax && euclid.is_finite() && euclid > 0.0) {
            continue;
        }
        let ratio = d0 / euclid;
        if ratio < cfg.straight_ratio_min && rng.gen_range(0.0..1.0) > straight_keep_probability(ratio) {
            continue;
        }
        let start_yaw = rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI);
        let insts = &goal.instances;
        pending = None;
        out.push(EpisodeSpec {
            id: format!("{preset_name}-{}-{}", scene.seed, out.len()),
            scene_index,
            scene_seed: scene.seed,
            category: goal.category,
            start,
            start_yaw,
            d0,
            euclidean: euclid,
            goal_instances: insts.clone(),
            viewpoints: goal.viewpoints.iter().map(|&v| grid.cell_centre(v)).collect(),
        });
    }
    out
}
