//! The world over a habitat ObjectNav dataset (`[world] dataset` + `scene_dir`): the dataset's
//! own episodes on its scene files, success and DTG judged against the dataset's viewpoints and
//! SPL against its stored geodesic distance. A bad episode is skipped and counted in the notes.

use crate::config::WorldConfig;
use crate::dataset::{
    category_from_habitat, habitat_to_world, read_dataset, yaw_from_rotation, Dataset, DatasetEpisode,
};
use crate::env::{EmbeddedWorld, SceneBundle};
use crate::episodes::{box_distance, EpisodeSpec, GoalSet};
use crate::error::WorldError;
use crate::geodesic::{distance_at, distance_field};
use crate::navgrid::NavGrid;
use crate::scene_files::{load_mapping, storey_scene, SceneFileRecord};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use th_types::Category;

/// How far a dataset start or viewpoint may be snapped to the nearest navigable cell, metres
/// (our grid's agent inflation differs a little from habitat's navmesh).
const SNAP_M: f32 = 0.3;

/// The nearest navigable cell of the largest island within [`SNAP_M`] of `p`.
fn snap(grid: &NavGrid, p: [f32; 2]) -> Option<usize> {
    let (r, c) = grid.cell_of(p)?;
    let k = (SNAP_M / grid.cfg.cell_m).ceil() as i64;
    let mut best: Option<(f32, usize)> = None;
    for dr in -k..=k {
        for dc in -k..=k {
            let (rr, cc) = (r as i64 + dr, c as i64 + dc);
            if rr < 0 || cc < 0 || rr >= grid.rows as i64 || cc >= grid.cols as i64 {
                continue;
            }
            let i = rr as usize * grid.cols + cc as usize;
            if grid.island[i] != grid.largest_island || grid.largest_island == 0 {
                continue;
            }
            let q = grid.cell_centre(i);
            let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            if d <= SNAP_M && best.is_none_or(|b| d < b.0) {
                best = Some((d, i));
            }
        }
    }
    best.map(|b| b.1)
}

/// Where a dataset's `scene_id` lies: under `scene_dir` as written, or by its file name.
fn resolve_scene(scene_dir: &Path, scene_id: &str) -> Option<PathBuf> {
    let direct = scene_dir.join(scene_id);
    if direct.is_file() {
        return Some(direct);
    }
    let name = Path::new(scene_id).file_name()?;
    let flat = scene_dir.join(name);
    flat.is_file().then_some(flat)
}

/// One storey of one scene file, with its episodes' goal sets built lazily per category.
struct Storey {
    bundle: usize,
}

/// Builds the world of `[world] dataset`.
pub fn build(cfg: &WorldConfig) -> Result<EmbeddedWorld, WorldError> {
    let preset = cfg.validate()?;
    let path = Path::new(&cfg.dataset);
    let derr = |why: String| WorldError::Dataset {
        path: path.display().to_string(),
        why,
    };
    let data: Dataset = read_dataset(path).map_err(|e| derr(e.to_string()))?;
    let mut notes: Vec<String> = data
        .skipped
        .iter()
        .map(|s| {
            format!(
                "dataset episode {} ({}) skipped: {}",
                s.index,
                s.episode_id.as_deref().unwrap_or("no id"),
                s.reason
            )
        })
        .collect();
    for n in notes.iter().take(20) {
        tracing::warn!("{n}");
    }
    let scene_dir = if cfg.scene_dir.is_empty() {
        path.parent().map(Path::to_path_buf).unwrap_or_default()
    } else {
        PathBuf::from(&cfg.scene_dir)
    };
    let mapping = load_mapping(cfg)?;
    let mut files: Vec<SceneFileRecord> = Vec::new();
    let mut bundles: Vec<SceneBundle> = Vec::new();
    // (scene_id, storey) → storey; scene_id → (loaded building scene, floors).
    let mut storeys: BTreeMap<(String, usize), Storey> = BTreeMap::new();
    let mut buildings: BTreeMap<String, (crate::scene::Scene, Vec<crate::floors::Floor>, String)> =
        BTreeMap::new();
    let mut episodes: Vec<EpisodeSpec> = Vec::new();
    let mut start_d0: Vec<Option<f32>> = Vec::new();
    let mut skipped = 0usize;
    let mut skip = |notes: &mut Vec<String>, ep: &DatasetEpisode, why: String| {
        skipped += 1;
        let note = format!("dataset episode {} skipped: {why}", ep.episode_id);
        if skipped <= 20 {
            tracing::warn!("{note}");
        }
        notes.push(note);
    };
    // The dataset's episode ids, unless two scenes reuse one (habitat's per-scene files number
    // their episodes from 0): then every id is prefixed with its scene's file name.
    let mut seen = std::collections::BTreeSet::new();
    let unique = data.episodes.iter().all(|e| seen.insert(e.episode_id.as_str()));
    for ep in &data.episodes {
        if episodes.len() >= cfg.episodes {
            break;
        }
        let Some(category) = category_from_habitat(&ep.object_category) else {
            skip(
                &mut notes,
                ep,
                format!("unknown object_category `{}`", ep.object_category),
            );
            continue;
        };
        if !buildings.contains_key(&ep.scene_id) {
            let Some(file) = resolve_scene(&scene_dir, &ep.scene_id) else {
                return Err(derr(format!(
                    "episode {}: scene file `{}` is not under {} (set `scene_dir` / --scene-dir to the folder \
                     habitat's scene_ids are relative to)",
                    ep.episode_id,
                    ep.scene_id,
                    scene_dir.display()
                )));
            };
            let all_floors = WorldConfig {
                floor: -1,
                ..cfg.clone()
            };
            let b = crate::scene_files::load_building(&file, &mapping, &all_floors)?;
            notes.extend(b.notes.iter().cloned());
            files.push(b.record.clone());
            let sha = b.record.sha256.clone();
            buildings.insert(ep.scene_id.clone(), (b.whole, b.floors, sha));
        }
        let (whole, floors, sha) = &buildings[&ep.scene_id];
        let p = habitat_to_world(ep.start_position);
        // The storey the start stands on: the highest floor at most 0.5 m above the start.
        let Some(storey) = floors.iter().rposition(|f| f.z <= p[2] + 0.5) else {
            skip(
                &mut notes,
                ep,
                format!("start height {:.2} m is below every storey", p[2]),
            );
            continue;
        };
        if cfg.floor >= 0 && storey != cfg.floor as usize {
            skip(
                &mut notes,
                ep,
                format!("starts on storey {storey}, not `floor` = {}", cfg.floor),
            );
            continue;
        }
        let key = (ep.scene_id.clone(), storey);
        if !storeys.contains_key(&key) {
            let name = Path::new(&ep.scene_id)
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let s = storey_scene(whole, floors, storey, &name, sha);
            bundles.push(SceneBundle::without_goals(s, cfg)?);
            storeys.insert(
                key.clone(),
                Storey {
                    bundle: bundles.len() - 1,
                },
            );
        }
        let bi = storeys[&key].bundle;
        let fz = floors[storey].z;
        let b = &mut bundles[bi];
        let Some(start_cell) = snap(&b.grid, [p[0], p[1]]) else {
            skip(
                &mut notes,
                ep,
                format!("start ({:.2}, {:.2}) is off the navigable area", p[0], p[1]),
            );
            continue;
        };
        let yaw = match yaw_from_rotation(ep.start_rotation) {
            Ok(y) => y,
            Err(why) => {
                skip(&mut notes, ep, format!("start_rotation: {why}"));
                continue;
            }
        };
        if b.goal(category).is_none() {
            match dataset_goal(&data, ep, b, category, fz, cfg) {
                Some(g) => b.goals.push(g),
                None => {
                    skip(
                        &mut notes,
                        ep,
                        "no goal viewpoint lies on the navigable area of the start's storey (episodes across storeys are not supported)".into(),
                    );
                    continue;
                }
            }
        }
        let Some(g) = b.goal(category) else { continue };
        let start = b.grid.cell_centre(start_cell);
        let d = distance_at(&b.grid, &g.field, start);
        if !d.is_finite() {
            skip(&mut notes, ep, "no viewpoint is reachable from the start".into());
            continue;
        }
        let euclid = g
            .viewpoints
            .iter()
            .map(|&v| {
                let q = b.grid.cell_centre(v);
                ((q[0] - start[0]).powi(2) + (q[1] - start[1]).powi(2)).sqrt()
            })
            .fold(f32::INFINITY, f32::min);
        let d0 = ep.geodesic_distance.filter(|d| d.is_finite() && *d > 0.0);
        start_d0.push(d0);
        let id = if unique {
            ep.episode_id.clone()
        } else {
            format!("{}:{}", b.scene.name, ep.episode_id)
        };
        episodes.push(EpisodeSpec {
            id,
            scene_index: bi,
            scene_seed: b.scene.seed,
            category,
            start,
            start_yaw: yaw,
            d0: d0.unwrap_or(d),
            euclidean: ep.euclidean_distance.unwrap_or(euclid),
            goal_instances: g.instances.clone(),
            viewpoints: g.viewpoints.iter().map(|&v| b.grid.cell_centre(v)).collect(),
        });
    }
    let total_skipped = skipped + data.skipped.len();
    if total_skipped > 0 {
        let note = format!("{total_skipped} dataset episode(s) skipped (reasons above)");
        tracing::warn!("{note}");
        notes.push(note);
    }
    if episodes.is_empty() {
        return Err(derr(format!(
            "no usable episode ({} in the file, {} skipped): {}",
            data.episodes.len() + data.skipped.len(),
            total_skipped,
            notes.first().cloned().unwrap_or_default()
        )));
    }
    let mut w = EmbeddedWorld::assemble(cfg, preset, bundles, episodes, notes);
    w.scene_files = files;
    w.start_d0 = start_d0;
    Ok(w)
}

/// The goal of `category` in this storey from the dataset's goals: its viewpoints at this
/// storey's height, snapped onto the grid; the instances are the scene's own of that category
/// (for the Gibson region rule and the failure analysis).
fn dataset_goal(
    data: &Dataset,
    ep: &DatasetEpisode,
    b: &SceneBundle,
    category: Category,
    floor_z: f32,
    cfg: &WorldConfig,
) -> Option<GoalSet> {
    let goals = data.goals_for(ep)?;
    let mut per_goal: Vec<Vec<usize>> = Vec::new();
    for g in goals {
        let cells: Vec<usize> = g
            .view_points
            .iter()
            .map(|&v| habitat_to_world(v))
            .filter(|v| (v[2] - floor_z).abs() < 1.0)
            .filter_map(|v| snap(&b.grid, [v[0], v[1]]))
            .collect();
        per_goal.push(cells);
    }
    let mut viewpoints: Vec<usize> = per_goal.iter().flatten().copied().collect();
    viewpoints.sort_unstable();
    viewpoints.dedup();
    if viewpoints.is_empty() {
        return None;
    }
    let insts: Vec<&crate::scene::Instance> = b
        .scene
        .instances
        .iter()
        .filter(|i| i.class.category() == Some(category))
        .collect();
    let region: Vec<usize> = (0..b.grid.navigable.len())
        .filter(|&i| {
            b.grid.navigable[i]
                && insts
                    .iter()
                    .any(|inst| box_distance(inst, b.grid.cell_centre(i)) <= cfg.gibson_success_distance_m)
        })
        .collect();
    Some(GoalSet {
        category,
        instances: insts.iter().map(|i| i.id).collect(),
        field: distance_field(&b.grid, &viewpoints),
        region_field: distance_field(&b.grid, &region),
        viewpoints,
        instance_viewpoints: per_goal,
        region,
    })
}
