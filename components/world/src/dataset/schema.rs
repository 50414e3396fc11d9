//! Reading habitat-lab's `ObjectNav-v1` JSON: the schema as serde structs, and their validation
//! into the plain structs of [`super`] (the writer is in `write.rs`).
//!
//! Reading is lenient per episode: each episode is decoded on its own, so one malformed episode
//! is skipped with a reason instead of failing the file. Field names follow habitat-lab:
//! `Episode` / `BaseEpisode` (habitat-lab/habitat/core/dataset.py), `NavigationEpisode` and
//! `NavigationGoal` (habitat-lab/habitat/tasks/nav/nav.py), `ObjectGoalNavEpisode`, `ObjectGoal`
//! and `ObjectViewLocation` (habitat-lab/habitat/tasks/nav/object_nav_task.py), and the top-level
//! keys read by `ObjectNavDatasetV1.from_json`
//! (habitat-lab/habitat/datasets/object_nav/object_nav_dataset.py:90).

use super::{
    category_from_habitat, goals_key, yaw_from_rotation, Dataset, DatasetEpisode, DatasetError, DatasetGoal,
    SkippedEpisode,
};
use serde::Deserialize;
use serde_json::Value;
use std::collections::BTreeMap;

/// Top level of a dataset file, as read.
#[derive(Deserialize)]
struct InFile {
    /// Required (an HM3D top file has it empty).
    episodes: Option<Vec<Value>>,
    /// Absent in files written before goals were shared per category; habitat-lab then takes
    /// each key's goals from its first episode (`ObjectNavDatasetV1.dedup_goals`).
    #[serde(default)]
    goals_by_category: Option<BTreeMap<String, Vec<Value>>>,
    #[serde(default)]
    category_to_task_category_id: BTreeMap<String, u32>,
    #[serde(default)]
    content_scenes_path: Option<String>,
}

/// One episode, as read (every field may be absent or null; validation says which is missing).
#[derive(Deserialize)]
struct InEpisode {
    #[serde(default)]
    episode_id: Option<Value>,
    #[serde(default)]
    scene_id: Option<String>,
    #[serde(default)]
    start_position: Option<Vec<Option<f64>>>,
    #[serde(default)]
    start_rotation: Option<Vec<Option<f64>>>,
    #[serde(default)]
    object_category: Option<String>,
    #[serde(default)]
    info: Option<InInfo>,
    #[serde(default)]
    goals: Option<Vec<Value>>,
}

#[derive(Deserialize, Default)]
struct InInfo {
    #[serde(default)]
    geodesic_distance: Option<f64>,
    #[serde(default)]
    euclidean_distance: Option<f64>,
}

#[derive(Deserialize)]
struct InGoal {
    #[serde(default)]
    position: Option<Vec<Option<f64>>>,
    #[serde(default)]
    object_id: Option<Value>,
    #[serde(default)]
    object_category: Option<String>,
    #[serde(default)]
    view_points: Option<Vec<InViewPoint>>,
}

#[derive(Deserialize)]
struct InViewPoint {
    agent_state: InAgentState,
}

#[derive(Deserialize)]
struct InAgentState {
    #[serde(default)]
    position: Option<Vec<Option<f64>>>,
}

/// What [`parse`] found in one file.
pub(super) struct Parsed {
    pub dataset: Dataset,
    /// Length of the file's `episodes` list, usable or not.
    pub raw_episodes: usize,
    pub content_scenes_path: Option<String>,
}

/// Parses JSON, retrying with Python's non-standard `NaN` / `Infinity` / `-Infinity` literals
/// (which `json.dump` writes by default) read as `null`.
pub(super) fn json_value(data: &[u8]) -> Result<Value, String> {
    match serde_json::from_slice(data) {
        Ok(v) => Ok(v),
        Err(first) => {
            let text = std::str::from_utf8(data).map_err(|_| first.to_string())?;
            let cleaned = null_non_finite_literals(text).ok_or_else(|| first.to_string())?;
            serde_json::from_str(&cleaned).map_err(|_| first.to_string())
        }
    }
}

/// `text` with `NaN`, `Infinity`, `-Infinity` outside strings replaced by `null`; `None` when
/// there is none.
fn null_non_finite_literals(text: &str) -> Option<String> {
    let mut out = String::with_capacity(text.len());
    let (mut in_string, mut escaped, mut changed) = (false, false, false);
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
        } else if c == '"' {
            in_string = true;
        } else if let Some(lit) = ["NaN", "Infinity", "-Infinity"]
            .iter()
            .find(|l| rest.starts_with(**l))
        {
            out.push_str("null");
            rest = &rest[lit.len()..];
            changed = true;
            continue;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    changed.then_some(out)
}

/// Decodes one file's JSON into a [`Dataset`], validating each episode.
pub(super) fn parse(value: Value, what: &str) -> Result<Parsed, DatasetError> {
    let schema = |reason: String| DatasetError::Schema {
        what: what.to_string(),
        reason,
    };
    if !value.is_object() {
        return Err(schema(format!(
            "the top level is {}, not an object",
            kind(&value)
        )));
    }
    let file: InFile = serde_json::from_value(value).map_err(|e| schema(e.to_string()))?;
    let raw = file
        .episodes
        .ok_or_else(|| schema("there is no `episodes` key".into()))?;
    let decoded: Vec<Result<InEpisode, String>> = raw
        .iter()
        .map(|v| InEpisode::deserialize(v).map_err(|e| format!("not an episode object: {e}")))
        .collect();

    let raw_goals = match file.goals_by_category {
        Some(g) => g,
        None => goals_from_episodes(&decoded),
    };
    let mut goals_by_category = BTreeMap::new();
    let mut bad_goals: BTreeMap<String, String> = BTreeMap::new();
    for (key, list) in raw_goals {
        let goals: Result<Vec<DatasetGoal>, String> = list
            .iter()
            .enumerate()
            .map(|(i, g)| goal(g).map_err(|e| format!("goals_by_category[{key:?}][{i}] {e}")))
            .collect();
        match goals {
            Ok(goals) => {
                goals_by_category.insert(key, goals);
            }
            Err(why) => {
                bad_goals.insert(key, why);
            }
        }
    }

    let mut episodes = Vec::new();
    let mut skipped = Vec::new();
    for (index, ep) in decoded.into_iter().enumerate() {
        let checked = ep
            .map_err(|why| (raw[index].get("episode_id").and_then(id_text), why))
            .and_then(|ep| episode(ep, &goals_by_category, &bad_goals));
        match checked {
            Ok(ep) => episodes.push(ep),
            Err((episode_id, reason)) => skipped.push(SkippedEpisode {
                index,
                episode_id,
                reason,
            }),
        }
    }
    let raw_episodes = raw.len();
    Ok(Parsed {
        dataset: Dataset {
            episodes,
            goals_by_category,
            category_to_task_category_id: file.category_to_task_category_id,
            skipped,
        },
        raw_episodes,
        content_scenes_path: file.content_scenes_path,
    })
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

/// The episode's category: its own, or its first inline goal's (as `dedup_goals` does).
fn episode_category(ep: &InEpisode) -> Option<String> {
    ep.object_category.clone().or_else(|| {
        let first = ep.goals.as_ref()?.first()?;
        first.get("object_category")?.as_str().map(str::to_string)
    })
}

/// habitat-lab's `dedup_goals`: each key's goals are those of the first episode with that key.
fn goals_from_episodes(decoded: &[Result<InEpisode, String>]) -> BTreeMap<String, Vec<Value>> {
    let mut out = BTreeMap::new();
    for ep in decoded.iter().flatten() {
        let (Some(scene), Some(cat), Some(goals)) = (&ep.scene_id, episode_category(ep), &ep.goals) else {
            continue;
        };
        if !goals.is_empty() {
            out.entry(goals_key(scene, &cat)).or_insert_with(|| goals.clone());
        }
    }
    out
}

/// A finite `[x, y, z]` (finite also as f32).
fn vec3(v: &Option<Vec<Option<f64>>>, name: &str) -> Result<[f32; 3], String> {
    let v = v.as_ref().ok_or_else(|| format!("has no `{name}`"))?;
    finite::<3>(v).ok_or_else(|| not_finite(name, v, 3))
}

/// Why `v` is not `n` finite numbers (the values only when there are `n` of them).
fn not_finite(name: &str, v: &[Option<f64>], n: usize) -> String {
    if v.len() == n {
        format!("`{name}` {v:?} has a missing or non-finite value")
    } else {
        format!("`{name}` has {} values instead of {n}", v.len())
    }
}

fn finite<const N: usize>(v: &[Option<f64>]) -> Option<[f32; N]> {
    if v.len() != N {
        return None;
    }
    let mut out = [0.0f32; N];
    for (o, x) in out.iter_mut().zip(v) {
        *o = x.map(|x| x as f32).filter(|x| x.is_finite())?;
    }
    Some(out)
}

fn id_text(v: &Value) -> Option<String> {
    match v {
        Value::Null => None,
        Value::String(s) => Some(s.clone()),
        other => Some(other.to_string()),
    }
}

fn goal(v: &Value) -> Result<DatasetGoal, String> {
    let g = InGoal::deserialize(v).map_err(|e| format!("is not a goal object: {e}"))?;
    let position = vec3(&g.position, "position")?;
    let mut view_points = Vec::new();
    for (i, vp) in g.view_points.iter().flatten().enumerate() {
        view_points.push(vec3(
            &vp.agent_state.position,
            &format!("view_points[{i}].agent_state.position"),
        )?);
    }
    Ok(DatasetGoal {
        object_id: g.object_id.as_ref().and_then(id_text),
        object_category: g.object_category.unwrap_or_default(),
        position,
        view_points,
    })
}

type Skip = (Option<String>, String);

fn episode(
    ep: InEpisode,
    goals: &BTreeMap<String, Vec<DatasetGoal>>,
    bad_goals: &BTreeMap<String, String>,
) -> Result<DatasetEpisode, Skip> {
    let id = ep.episode_id.as_ref().and_then(id_text);
    let fail = |reason: String| (id.clone(), reason);
    let episode_id = id.clone().ok_or_else(|| fail("has no `episode_id`".into()))?;
    let scene_id = ep.scene_id.clone().unwrap_or_default();
    if scene_id.trim().is_empty() {
        return Err(fail("has an empty or missing `scene_id`".into()));
    }
    let start_position = vec3(&ep.start_position, "start_position").map_err(&fail)?;
    let rot = ep
        .start_rotation
        .as_ref()
        .ok_or_else(|| fail("has no `start_rotation`".into()))?;
    let start_rotation = finite::<4>(rot).ok_or_else(|| fail(not_finite("start_rotation", rot, 4)))?;
    yaw_from_rotation(start_rotation).map_err(|e| fail(format!("`start_rotation`: {e}")))?;
    let object_category = episode_category(&ep).ok_or_else(|| fail("has no `object_category`".into()))?;
    if category_from_habitat(&object_category).is_none() {
        return Err(fail(format!(
            "`object_category` {object_category:?} has no th_types::Category"
        )));
    }
    let key = goals_key(&scene_id, &object_category);
    if let Some(why) = bad_goals.get(&key) {
        return Err(fail(format!("its goals are unusable: {why}")));
    }
    if goals.get(&key).is_none_or(|g| g.is_empty()) {
        return Err(fail(format!("`goals_by_category` has no goals under {key:?}")));
    }
    let info = ep.info.unwrap_or_default();
    let dist = |d: Option<f64>| d.map(|d| d as f32).filter(|d| d.is_finite());
    Ok(DatasetEpisode {
        episode_id,
        scene_id,
        start_position,
        start_rotation,
        object_category,
        geodesic_distance: dist(info.geodesic_distance),
        euclidean_distance: dist(info.euclidean_distance),
    })
}
