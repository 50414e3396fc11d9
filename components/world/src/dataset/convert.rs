//! Frames, headings and category names between habitat-lab and the embedded world, and our
//! procedural episodes written as a habitat-lab dataset.

use super::{goals_key, Dataset, DatasetEpisode, DatasetGoal, SkippedEpisode};
use crate::episodes::{box_distance, EpisodeSpec};
use crate::scene::{Instance, Scene};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::btree_map::Entry;
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;
use th_types::Category;

/// habitat (x, y-up, z) → world (x, −z, y): z up, a proper rotation (the glTF loader uses the
/// same map for y-up meshes).
pub fn habitat_to_world(p: [f32; 3]) -> [f32; 3] {
    [p[0], -p[2], p[1]]
}

/// world (x, y, z-up) → habitat (x, z, −y), the inverse of [`habitat_to_world`].
pub fn world_to_habitat(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

/// Largest accepted deviation of a rotation's norm from 1 (files store rounded coefficients).
const NORM_TOLERANCE: f64 = 1e-2;

/// World yaw (radians CCW from world +x, in (−π, π]) of a habitat agent rotation `q` stored as
/// `[x, y, z, w]`.
///
/// habitat reads `start_rotation` as `[x, y, z, w]` (`quaternion_from_coeff`,
/// habitat-lab/habitat/utils/geometry_utils.py:55; `NavigationTask.overwrite_sim_config`,
/// habitat-lab/habitat/tasks/nav/nav.py:1325, hands it to `set_agent_state` as such), and the
/// agent looks along its local −z (`HeadingSensor._quat_to_xy_heading`, nav.py:353, rotates
/// `[0, 0, -1]`). The forward vector `q · (0, 0, −1) · q⁻¹` is
/// `(−2(wy + xz), 2(wx − yz), 2(x² + y²) − 1)` in habitat's frame, `(f_x, −f_z, f_y)` in ours, so
/// the yaw is `atan2(−f_z, f_x)`. For a rotation by θ about +y, `(x, y, z, w) = (0, sin θ/2, 0,
/// cos θ/2)`, the forward vector is `(−sin θ, 0, −cos θ)` and the yaw `atan2(cos θ, −sin θ) =
/// θ + π/2`; habitat's own heading sensor reports θ for it, so world yaw = habitat heading + π/2.
///
/// Errors (the caller skips the episode): a non-finite component, a norm off 1 by more than 1 %,
/// or a forward vector (nearly) vertical, which has no heading.
pub fn yaw_from_rotation(q: [f32; 4]) -> Result<f32, String> {
    if q.iter().any(|c| !c.is_finite()) {
        return Err(format!("rotation {q:?} has a non-finite component"));
    }
    let [x, y, z, w] = q.map(f64::from);
    let raw = Quaternion::new(w, x, y, z);
    let norm = raw.norm();
    if (norm - 1.0).abs() > NORM_TOLERANCE {
        return Err(format!(
            "rotation {q:?} is not a unit quaternion [x, y, z, w] (norm {norm:.4})"
        ));
    }
    let f = UnitQuaternion::from_quaternion(raw) * Vector3::new(0.0, 0.0, -1.0);
    let (fx, fz) = (f.x, f.z);
    if fx.hypot(fz) < 1e-3 {
        return Err(format!(
            "rotation {q:?} looks straight up or down, it has no heading"
        ));
    }
    Ok((-fz).atan2(fx) as f32)
}

/// The habitat rotation `[x, y, z, w]` of an upright agent with world yaw `yaw`: a rotation by
/// `yaw − π/2` about habitat +y (see [`yaw_from_rotation`]).
pub fn rotation_from_yaw(yaw: f32) -> [f32; 4] {
    let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), f64::from(yaw) - FRAC_PI_2);
    let q = r.quaternion();
    // `+ 0.0`: the axis' zero x and z times a negative sine are −0.0; files get 0.
    [q.i, q.j, q.k, q.w].map(|c| c as f32 + 0.0)
}

/// The [`Category`] of a habitat category name: the HM3D names (`chair`, `bed`, `plant`,
/// `toilet`, `tv_monitor`, `sofa`), the MP3D ObjectNav names (`table`, `cabinet`, `sink`,
/// `bathtub`, `chest_of_drawers`, ...), the Gibson / COCO names (`couch`, `potted plant`, `tv`,
/// `dining-table`) and mpcat40's `shelving`. Case, spaces and hyphens do not matter.
pub fn category_from_habitat(name: &str) -> Option<Category> {
    Category::from_name(name).or_else(|| {
        match name.trim().to_ascii_lowercase().replace([' ', '-'], "_").as_str() {
            "dining_table" => Some(Category::Table),
            "shelving" | "bookshelf" | "shelves" => Some(Category::Shelf),
            _ => None,
        }
    })
}

/// The habitat spelling of `c` (HM3D / MP3D: `tv_monitor`, `sofa`, `plant`, `chest_of_drawers`).
pub fn habitat_category_name(c: Category) -> &'static str {
    c.name()
}

/// Our procedural episodes as a habitat-lab dataset.
///
/// `scene_ids[spec.scene_index]` becomes the episode's `scene_id` and `scenes[spec.scene_index]`
/// supplies the goal instances. Starts and viewpoints are put at floor height 0. Each goal
/// instance becomes one goal whose `position` is the centre of its box, and each of the spec's
/// viewpoints is given to the instance whose box is nearest (so all viewpoints of the category
/// stay, as habitat measures distance to the nearest viewpoint of any instance). As in
/// habitat-lab's `dedup_goals`, the first episode of a scene and category defines its goals.
/// `geodesic_distance` = `d0`, `euclidean_distance` = `euclidean`; task ids are
/// [`Category::id`] for the goal categories (and any other category an episode uses).
///
/// Specs whose scene index has no scene or scene id, whose start or yaw is not finite, or whose
/// goal instances are not all in the scene are listed in [`Dataset::skipped`].
pub fn episodes_to_dataset(specs: &[EpisodeSpec], scenes: &[&Scene], scene_ids: &[String]) -> Dataset {
    let mut d = Dataset::default();
    for c in Category::GOALS {
        d.category_to_task_category_id
            .insert(habitat_category_name(c).to_string(), u32::from(c.id()));
    }
    for (index, spec) in specs.iter().enumerate() {
        match convert_spec(spec, scenes, scene_ids, &mut d.goals_by_category) {
            Ok(ep) => {
                d.category_to_task_category_id
                    .entry(ep.object_category.clone())
                    .or_insert(u32::from(spec.category.id()));
                d.episodes.push(ep);
            }
            Err(reason) => d.skipped.push(SkippedEpisode {
                index,
                episode_id: Some(spec.id.clone()),
                reason,
            }),
        }
    }
    d
}

fn convert_spec(
    spec: &EpisodeSpec,
    scenes: &[&Scene],
    scene_ids: &[String],
    goals: &mut BTreeMap<String, Vec<DatasetGoal>>,
) -> Result<DatasetEpisode, String> {
    let i = spec.scene_index;
    let scene_id = scene_ids
        .get(i)
        .ok_or_else(|| format!("scene_index {i} has no scene_id ({} given)", scene_ids.len()))?;
    let scene = scenes
        .get(i)
        .ok_or_else(|| format!("scene_index {i} has no scene ({} given)", scenes.len()))?;
    if scene_id.trim().is_empty() {
        return Err(format!("scene_id of scene_index {i} is empty"));
    }
    if !(spec.start.iter().all(|c| c.is_finite()) && spec.start_yaw.is_finite()) {
        return Err(format!(
            "start {:?} / yaw {} is not finite",
            spec.start, spec.start_yaw
        ));
    }
    let name = habitat_category_name(spec.category);
    let key = goals_key(scene_id, name);
    if let Entry::Vacant(slot) = goals.entry(key) {
        slot.insert(spec_goals(spec, scene, name)?);
    }
    let finite = |v: f32| Some(v).filter(|v| v.is_finite());
    Ok(DatasetEpisode {
        episode_id: spec.id.clone(),
        scene_id: scene_id.clone(),
        start_position: world_to_habitat([spec.start[0], spec.start[1], 0.0]),
        start_rotation: rotation_from_yaw(spec.start_yaw),
        object_category: name.to_string(),
        geodesic_distance: finite(spec.d0),
        euclidean_distance: finite(spec.euclidean),
    })
}

fn spec_goals(spec: &EpisodeSpec, scene: &Scene, name: &str) -> Result<Vec<DatasetGoal>, String> {
    let mut insts: Vec<&Instance> = Vec::with_capacity(spec.goal_instances.len());
    let mut missing = Vec::new();
    for &id in &spec.goal_instances {
        match scene.instance(id) {
            Some(inst) => insts.push(inst),
            None => missing.push(id),
        }
    }
    if !missing.is_empty() {
        return Err(format!(
            "goal instances {missing:?} are not in scene {:?}",
            scene.name
        ));
    }
    if insts.is_empty() {
        return Err("the episode has no goal instances".into());
    }
    let mut goals: Vec<DatasetGoal> = insts
        .iter()
        .map(|inst| {
            let centre = [0, 1, 2].map(|k| 0.5 * (inst.min[k] + inst.max[k]));
            DatasetGoal {
                object_id: Some(inst.id.to_string()),
                object_category: name.to_string(),
                position: world_to_habitat(centre),
                view_points: Vec::new(),
            }
        })
        .collect();
    for &vp in &spec.viewpoints {
        let nearest = insts
            .iter()
            .enumerate()
            .map(|(k, inst)| (k, box_distance(inst, vp)))
            .fold(
                (0, f32::INFINITY),
                |best, cur| if cur.1 < best.1 { cur } else { best },
            )
            .0;
        goals[nearest]
            .view_points
            .push(world_to_habitat([vp[0], vp[1], 0.0]));
    }
    Ok(goals)
}
