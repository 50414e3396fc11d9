//! habitat-lab ObjectNav episode files (`ObjectNav-v1`): reading them into plain structs, and
//! writing our own episodes in a form habitat-lab can load.
//!
//! # The file
//!
//! A dataset is one JSON object, usually gzip-compressed (`*.json.gz`; habitat-lab always opens
//! files with `gzip.open`, `PointNavDatasetV1._load_from_file` in
//! habitat-lab/habitat/datasets/pointnav/pointnav_dataset.py). We accept plain `.json` as well and
//! tell the two apart by the gzip magic bytes, not by the name. The object holds:
//!
//! * `episodes`: a list of episodes. Each has an `episode_id` (a string, some files use numbers),
//!   a `scene_id` (path of the scene mesh), `start_position` `[x, y, z]`, `start_rotation` (a unit
//!   quaternion stored as `[x, y, z, w]`), `object_category`, an optional `info` object
//!   (`geodesic_distance`, `euclidean_distance`, `closest_goal_object_id`), and `goals`,
//!   `shortest_paths`, `start_room`, which published ObjectNav files leave empty or null.
//! * `goals_by_category`: the goals, shared by all episodes of one scene and category, under the
//!   key `"<file name of scene_id>_<object_category>"` (for example
//!   `"TEEsavR23oF.basis.glb_chair"`). Each goal is one object instance: `position` (its centre),
//!   `object_id`, `object_category`, optional names and room, and `view_points`, the navigable
//!   agent states `{agent_state: {position, rotation}, iou}` from which the instance can be seen.
//!   Success and distance-to-goal are measured against these viewpoints.
//! * `category_to_task_category_id`: category name → the id the `objectgoal` sensor reports, and
//!   `category_to_scene_annotation_category_id` (older files: `category_to_mp3d_category_id`),
//!   which habitat-lab requires to have the same keys.
//!
//! HM3D splits ship a top file whose `episodes` is empty, next to a `content/` folder holding one
//! `<scene>.json.gz` per scene with that scene's episodes and goals; [`read_dataset`] reads and
//! merges those files in name order (habitat-lab reads them through `content_scenes_path`,
//! default `"{data_path}/content/{scene}.json.gz"`; a top file may override that pattern).
//!
//! # Coordinates
//!
//! habitat's frame is y-up: x right, y up, and an agent with the identity rotation looks along
//! −z. Our world frame is z-up. [`habitat_to_world`] maps `(x, y, z)` to `(x, −z, y)`, the same
//! proper rotation the glTF loader applies to y-up meshes, and [`world_to_habitat`] undoes it.
//! Headings are world yaws, radians counter-clockwise from world +x; the identity rotation thus
//! faces world +y (yaw π/2), and a rotation by θ about habitat +y faces yaw θ + π/2
//! ([`yaw_from_rotation`], [`rotation_from_yaw`]).
//!
//! Every position in [`DatasetEpisode`] and [`DatasetGoal`] is kept in habitat's frame, as stored
//! in the file; convert with [`habitat_to_world`] where world coordinates are needed.
//!
//! # Validation
//!
//! An episode that cannot be used (no finite start, a rotation that is not a unit quaternion, an
//! empty `scene_id`, a category with no [`th_types::Category`], no goals under its key) is never
//! fatal: it is left out and listed in [`Dataset::skipped`] with its index and why. Only a file
//! that is not gzip/JSON, or is not a dataset at all (no `episodes`), is an error.

mod convert;
#[cfg(test)]
mod convert_tests;
mod schema;
mod semantic;
#[cfg(test)]
mod tests;
mod write;

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

pub use convert::{
    category_from_habitat, episodes_to_dataset, habitat_category_name, habitat_to_world, rotation_from_yaw,
    world_to_habitat, yaw_from_rotation,
};
pub use semantic::{parse_semantic_txt, SemanticObject};

/// The pattern habitat-lab uses for per-scene files when a top file names none
/// (`ObjectNavDatasetV1.content_scenes_path`, habitat-lab/habitat/datasets/object_nav/object_nav_dataset.py).
pub const DEFAULT_CONTENT_SCENES_PATH: &str = "{data_path}/content/{scene}.json.gz";

/// A habitat-lab ObjectNav dataset, reduced to what the embedded world uses.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    pub episodes: Vec<DatasetEpisode>,
    /// Goals under habitat's key `"<file name of scene_id>_<object_category>"` ([`goals_key`]).
    pub goals_by_category: BTreeMap<String, Vec<DatasetGoal>>,
    pub category_to_task_category_id: BTreeMap<String, u32>,
    /// Episodes that could not be used, with why (never fatal).
    pub skipped: Vec<SkippedEpisode>,
}

/// One usable episode. Positions are in habitat's frame (y up), as in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetEpisode {
    pub episode_id: String,
    pub scene_id: String,
    pub start_position: [f32; 3],
    /// Unit quaternion `[x, y, z, w]`, as stored.
    pub start_rotation: [f32; 4],
    /// The category name as spelled in the file (it is part of the goals key).
    pub object_category: String,
    /// `info.geodesic_distance`: start → nearest viewpoint, metres.
    pub geodesic_distance: Option<f32>,
    pub euclidean_distance: Option<f32>,
}

/// One goal object instance. Positions are in habitat's frame (y up), as in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetGoal {
    /// The semantic annotation id (a number in HM3D files), kept as text.
    pub object_id: Option<String>,
    pub object_category: String,
    /// Centre of the instance.
    pub position: [f32; 3],
    /// Positions of `view_points[].agent_state` (rotations and iou are not kept).
    pub view_points: Vec<[f32; 3]>,
}

/// An episode left out of [`Dataset::episodes`].
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedEpisode {
    /// Index of the episode in its file's `episodes` list.
    pub index: usize,
    pub episode_id: Option<String>,
    pub reason: String,
}

/// Why a dataset or annotation file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("cannot read {path}: {source}; check that the file exists and is readable")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}; check that the folder exists and is writable")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path} is not a readable gzip file: {reason}; expected a habitat-lab dataset `*.json.gz` (or plain `.json`), re-download or re-compress it")]
    Gzip { path: String, reason: String },
    #[error("{what} is not valid JSON: {reason}; expected a habitat-lab ObjectNav dataset (a JSON object with `episodes`, `goals_by_category`, `category_to_task_category_id`), plain or gzip-compressed")]
    Json { what: String, reason: String },
    #[error("{what} is not a habitat-lab ObjectNav dataset: {reason}; expected a JSON object with an `episodes` list (empty in an HM3D top file, whose episodes live in `content/<scene>.json.gz`), `goals_by_category` and `category_to_task_category_id`")]
    Schema { what: String, reason: String },
    #[error("{what} line {line}: {reason}; expected the header `HM3D Semantic Annotations`, then lines `id,HEXCOLOR,\"name\",region`")]
    Semantic {
        what: String,
        line: usize,
        reason: String,
    },
}

/// habitat-lab's goals key of an episode: `"<basename(scene_id)>_<object_category>"`
/// (`ObjectGoalNavEpisode.goals_key`, habitat-lab/habitat/tasks/nav/object_nav_task.py:42).
pub fn goals_key(scene_id: &str, object_category: &str) -> String {
    let base = scene_id.rsplit('/').next().unwrap_or(scene_id);
    format!("{base}_{object_category}")
}

impl Dataset {
    /// The goals of `ep` (looked up by [`goals_key`]), `None` when the dataset has none.
    pub fn goals_for(&self, ep: &DatasetEpisode) -> Option<&[DatasetGoal]> {
        self.goals_by_category
            .get(&goals_key(&ep.scene_id, &ep.object_category))
            .map(Vec::as_slice)
    }

    /// Appends `other` (a per-scene content file named `what`): its episodes and skips follow
    /// ours, goals under a key we already hold and category ids we already hold stay ours.
    fn merge(&mut self, other: Dataset, what: &str) {
        self.episodes.extend(other.episodes);
        for (key, goals) in other.goals_by_category {
            self.goals_by_category.entry(key).or_insert(goals);
        }
        for (name, id) in other.category_to_task_category_id {
            self.category_to_task_category_id.entry(name).or_insert(id);
        }
        self.skipped.extend(other.skipped.into_iter().map(|mut s| {
            s.reason = format!("{what}: {}", s.reason);
            s
        }));
    }
}

const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Reads a dataset file (`.json.gz` or `.json`). When the file has no episodes and a content
/// folder exists beside it (HM3D splits), every per-scene file in it is read and merged, in name
/// order.
pub fn read_dataset(path: &Path) -> Result<Dataset, DatasetError> {
    let bytes = read_file(path)?;
    let what = path.display().to_string();
    if path.extension().is_some_and(|e| e == "gz") && !bytes.starts_with(&GZIP_MAGIC) {
        return Err(DatasetError::Gzip {
            path: what,
            reason: "the name ends in .gz but the data has no gzip header".into(),
        });
    }
    let parsed = schema::parse(bytes_to_json(&bytes, &what)?, &what)?;
    let mut dataset = parsed.dataset;
    if parsed.raw_episodes > 0 {
        return Ok(dataset);
    }
    let pattern = parsed
        .content_scenes_path
        .as_deref()
        .unwrap_or(DEFAULT_CONTENT_SCENES_PATH);
    let Some((dir, suffix)) = content_location(path, pattern) else {
        return Ok(dataset);
    };
    if !dir.is_dir() {
        return Ok(dataset);
    }
    let entries = std::fs::read_dir(&dir).map_err(|source| DatasetError::Io {
        path: dir.clone(),
        source,
    })?;
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| DatasetError::Io {
            path: dir.clone(),
            source,
        })?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(&suffix) && name.len() > suffix.len() && entry.path().is_file() {
            files.push((name, entry.path()));
        }
    }
    files.sort();
    for (name, file) in files {
        let bytes = read_file(&file)?;
        let what = file.display().to_string();
        let part = schema::parse(bytes_to_json(&bytes, &what)?, &what)?;
        let label = dir
            .file_name()
            .map_or(name.clone(), |d| format!("{}/{name}", d.to_string_lossy()));
        dataset.merge(part.dataset, &label);
    }
    Ok(dataset)
}

/// Parses one dataset file's bytes (gzip detected by its magic bytes); `what` names the input in
/// errors. Does not look for content files.
pub fn parse_dataset(bytes: &[u8], what: &str) -> Result<Dataset, DatasetError> {
    Ok(schema::parse(bytes_to_json(bytes, what)?, what)?.dataset)
}

/// Writes `d` as habitat-lab ObjectNav JSON, gzip-compressed when `path` ends in `.gz`
/// (habitat-lab itself only opens gzip files). Skipped episodes are not written.
pub fn write_dataset(path: &Path, d: &Dataset) -> Result<(), DatasetError> {
    let what = path.display().to_string();
    let json = serde_json::to_vec(&write::to_file(d)).map_err(|e| DatasetError::Json {
        what: what.clone(),
        reason: e.to_string(),
    })?;
    let bytes = if path.extension().is_some_and(|e| e == "gz") {
        use std::io::Write;
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        enc.write_all(&json)
            .and_then(|()| enc.finish())
            .map_err(|source| DatasetError::Write {
                path: path.to_path_buf(),
                source,
            })?
    } else {
        json
    };
    std::fs::write(path, bytes).map_err(|source| DatasetError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn read_file(path: &Path) -> Result<Vec<u8>, DatasetError> {
    std::fs::read(path).map_err(|source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Gunzips when the magic bytes say so, then parses JSON (accepting Python's `NaN` / `Infinity`
/// literals, read as null).
fn bytes_to_json(bytes: &[u8], what: &str) -> Result<serde_json::Value, DatasetError> {
    let mut plain = Vec::new();
    let data: &[u8] = if bytes.starts_with(&GZIP_MAGIC) {
        flate2::read::MultiGzDecoder::new(bytes)
            .read_to_end(&mut plain)
            .map_err(|e| DatasetError::Gzip {
                path: what.to_string(),
                reason: e.to_string(),
            })?;
        &plain
    } else {
        bytes
    };
    let data = data.strip_prefix("\u{feff}".as_bytes()).unwrap_or(data);
    schema::json_value(data).map_err(|reason| DatasetError::Json {
        what: what.to_string(),
        reason,
    })
}

/// The content folder and file-name suffix of `pattern` (`{data_path}` = the top file's folder,
/// `{scene}` = the per-scene part), as habitat-lab's `PointNavDatasetV1._get_scenes_from_folder`
/// splits it. `None` when the pattern has no `{scene}`.
fn content_location(top: &Path, pattern: &str) -> Option<(PathBuf, String)> {
    let (prefix, suffix) = pattern.split_once("{scene}")?;
    let data_path = match top.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let dir = prefix.replace("{data_path}", &data_path.to_string_lossy());
    Some((PathBuf::from(dir), suffix.to_string()))
}
