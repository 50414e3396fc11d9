//! Writing a [`Dataset`] as habitat-lab `ObjectNav-v1` JSON: every key habitat-lab's loader
//! reads or validates is present (`ObjectNavDatasetV1.from_json`,
//! habitat-lab/habitat/datasets/object_nav/object_nav_dataset.py:90; the attrs classes
//! `ObjectGoalNavEpisode` / `ObjectGoal` / `ObjectViewLocation` in
//! habitat-lab/habitat/tasks/nav/object_nav_task.py, whose `not_none_validator` fields must not
//! be null).

use super::{Dataset, DatasetGoal};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;

#[derive(Serialize)]
pub(super) struct OutFile<'a> {
    episodes: Vec<OutEpisode<'a>>,
    goals_by_category: BTreeMap<&'a str, Vec<OutGoal<'a>>>,
    category_to_task_category_id: &'a BTreeMap<String, u32>,
    /// habitat-lab asserts it has the same keys as `category_to_task_category_id`
    /// (`ObjectNavDatasetV1.from_json`, object_nav_dataset.py:112-118); we hold no scene
    /// annotation ids, so the task ids are written again.
    category_to_scene_annotation_category_id: &'a BTreeMap<String, u32>,
}

#[derive(Serialize)]
struct OutEpisode<'a> {
    episode_id: &'a str,
    scene_id: &'a str,
    start_position: [f32; 3],
    start_rotation: [f32; 4],
    info: OutInfo,
    /// Always empty: habitat-lab fills it from `goals_by_category` (`to_json` empties it too).
    goals: [u8; 0],
    shortest_paths: Option<()>,
    start_room: Option<()>,
    object_category: &'a str,
}

#[derive(Serialize)]
struct OutInfo {
    #[serde(skip_serializing_if = "Option::is_none")]
    geodesic_distance: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    euclidean_distance: Option<f32>,
}

#[derive(Serialize)]
struct OutGoal<'a> {
    position: [f32; 3],
    radius: Option<f32>,
    object_id: Value,
    object_name: String,
    object_category: &'a str,
    room_id: Option<()>,
    room_name: Option<()>,
    view_points: Vec<OutViewPoint>,
}

#[derive(Serialize)]
struct OutViewPoint {
    agent_state: OutAgentState,
    iou: f32,
}

#[derive(Serialize)]
struct OutAgentState {
    position: [f32; 3],
    rotation: [f32; 4],
}

/// The habitat-lab JSON of `d`. `object_id` must not be null for habitat-lab (`ObjectGoal`'s
/// `not_none_validator`): an integer id is written as a number (as HM3D files do), other text as
/// a string, and a missing one as the goal's index in its list. View points get the identity
/// rotation and iou 1.0 (neither is kept when reading).
pub(super) fn to_file(d: &Dataset) -> OutFile<'_> {
    let episodes = d
        .episodes
        .iter()
        .map(|e| OutEpisode {
            episode_id: &e.episode_id,
            scene_id: &e.scene_id,
            start_position: e.start_position,
            start_rotation: e.start_rotation,
            info: OutInfo {
                geodesic_distance: e.geodesic_distance,
                euclidean_distance: e.euclidean_distance,
            },
            goals: [],
            shortest_paths: None,
            start_room: None,
            object_category: &e.object_category,
        })
        .collect();
    let goals_by_category = d
        .goals_by_category
        .iter()
        .map(|(k, goals)| {
            (
                k.as_str(),
                goals.iter().enumerate().map(|(i, g)| out_goal(i, g)).collect(),
            )
        })
        .collect();
    OutFile {
        episodes,
        goals_by_category,
        category_to_task_category_id: &d.category_to_task_category_id,
        category_to_scene_annotation_category_id: &d.category_to_task_category_id,
    }
}

fn out_goal(index: usize, g: &DatasetGoal) -> OutGoal<'_> {
    let id_text = g.object_id.clone().unwrap_or_else(|| index.to_string());
    let object_id = match id_text.parse::<u64>() {
        Ok(n) if n.to_string() == id_text => Value::from(n),
        _ => Value::from(id_text.clone()),
    };
    OutGoal {
        position: g.position,
        radius: None,
        object_id,
        object_name: format!("{}_{id_text}", g.object_category),
        object_category: &g.object_category,
        room_id: None,
        room_name: None,
        view_points: g
            .view_points
            .iter()
            .map(|&position| OutViewPoint {
                agent_state: OutAgentState {
                    position,
                    rotation: [0.0, 0.0, 0.0, 1.0],
                },
                iou: 1.0,
            })
            .collect(),
    }
}
