//! Buildings from files: `[world] scene` (a glTF file or a folder of them) loaded with its
//! mapping, split into storeys ([`crate::floors`]), one [`Scene`] per storey with that storey's
//! floor moved to z = 0 (the whole building stays in the mesh: the camera still sees the ceiling
//! and, through a stairwell, the floor above).

use crate::assets::{
    hm3d_semantic_companions, load_gltf_with_report, load_hm3d_semantic, CategoryMapping, LoadOptions,
};
use crate::config::WorldConfig;
use crate::error::WorldError;
use crate::floors::{find_floors, Floor, FloorRule};
use crate::scene::Scene;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// One loaded file, as `run.json` and `summary.json` name it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneFileRecord {
    pub path: String,
    /// SHA-256 of the file's bytes, hex.
    pub sha256: String,
    /// Heights of the storeys found, metres (file frame after scale and up axis).
    pub floors_z: Vec<f32>,
    /// Storeys used for episodes.
    pub floors_used: Vec<usize>,
}

/// A loaded building split into the storeys it gives episodes on.
#[derive(Debug, Clone)]
pub struct LoadedBuilding {
    pub record: SceneFileRecord,
    pub floors: Vec<Floor>,
    /// One scene per used storey, its floor at z = 0.
    pub scenes: Vec<Scene>,
    /// The whole building as loaded.
    pub whole: Scene,
    /// What the user should know about the load, each also logged as a warning: the mapping's
    /// ignore entries removed most of the scene ([`crate::assets::IgnoreReport::warning`]).
    pub notes: Vec<String>,
}

/// The glTF files `path` names: the file itself, or the `.glb`/`.gltf` files of a folder
/// (sorted; habitat's `*.semantic.glb` and `*.navmesh` companions are skipped).
pub fn scene_files(path: &Path) -> Result<Vec<PathBuf>, WorldError> {
    let scene_err = |why: String| WorldError::Scene {
        path: path.display().to_string(),
        why,
    };
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    if !path.is_dir() {
        return Err(scene_err(
            "no such file or folder; pass a .glb/.gltf file or a folder of them".into(),
        ));
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(|e| scene_err(e.to_string()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            (name.ends_with(".glb") || name.ends_with(".gltf")) && !name.ends_with(".semantic.glb")
        })
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(scene_err("the folder has no .glb or .gltf file".into()));
    }
    Ok(out)
}

/// The mapping `[world] mapping` names, or the built-in one.
pub fn load_mapping(cfg: &WorldConfig) -> Result<CategoryMapping, WorldError> {
    if cfg.mapping.is_empty() {
        return CategoryMapping::builtin().map_err(|e| WorldError::Scene {
            path: "config/scene_mapping.toml (built in)".into(),
            why: e.to_string(),
        });
    }
    CategoryMapping::from_file(Path::new(&cfg.mapping)).map_err(|e| WorldError::Scene {
        path: cfg.mapping.clone(),
        why: e.to_string(),
    })
}

/// SHA-256 of a file, hex.
pub fn file_sha256(path: &Path) -> Result<String, WorldError> {
    let bytes = std::fs::read(path).map_err(|e| WorldError::Scene {
        path: path.display().to_string(),
        why: e.to_string(),
    })?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// A scene seed from the file's hash and the storey (so stats can group episodes by house).
fn seed_of(sha256: &str, floor: usize) -> u64 {
    let head = u64::from_str_radix(sha256.get(..15).unwrap_or("0"), 16).unwrap_or(0);
    head ^ (floor as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// `scene` with everything moved down by `z` (the storey's floor lands on z = 0).
pub fn lowered(scene: &Scene, z: f32) -> Scene {
    let mut s = scene.clone();
    for v in &mut s.mesh.vertices {
        v[2] -= z;
    }
    for i in &mut s.instances {
        i.min[2] -= z;
        i.max[2] -= z;
    }
    s
}

/// Loads one building and splits it into its storeys (`[world] floor` picks one, -1 all).
pub fn load_building(
    path: &Path,
    mapping: &CategoryMapping,
    cfg: &WorldConfig,
) -> Result<LoadedBuilding, WorldError> {
    let opts = LoadOptions {
        scale: cfg.scene_scale,
        up: cfg.scene_up,
    };
    let serr = |e: crate::assets::AssetError| WorldError::Scene {
        path: path.display().to_string(),
        why: e.to_string(),
    };
    let mut notes = Vec::new();
    // HM3D-Semantics: the annotated semantic mesh next to the scene gives the object instances.
    let scene = match hm3d_semantic_companions(path) {
        Some((glb, txt)) => {
            let (scene, stats) = load_hm3d_semantic(&glb, &txt, mapping, &opts).map_err(serr)?;
            tracing::info!(
                "{}: object instances from {} ({} of {} annotated objects are instances, {} of {} triangles unannotated)",
                path.display(),
                glb.display(),
                stats.instances,
                stats.annotated,
                stats.unmatched_triangles,
                stats.triangles
            );
            scene
        }
        None => {
            let (scene, report) = load_gltf_with_report(path, mapping, &opts).map_err(serr)?;
            if let Some(w) = report.warning(&path.display().to_string()) {
                tracing::warn!("{w}");
                notes.push(w);
            }
            scene
        }
    };
    let sha256 = file_sha256(path)?;
    let nav = crate::navgrid::NavGridConfig {
        require_cover: cfg.require_cover,
        ..cfg.nav()
    };
    let rule = FloorRule {
        min_area_m2: cfg.floor_min_area_m2,
        min_storey_height_m: cfg.min_storey_height_m,
    };
    let floors = find_floors(&scene.mesh, nav, rule);
    if floors.is_empty() {
        return Err(WorldError::Scene {
            path: path.display().to_string(),
            why: format!(
                "no walkable storey: no height has {} m² of upward-facing floor that is navigable{} \
                 (check `scene_up` = y|z and `scene_scale`, or lower `floor_min_area_m2`)",
                cfg.floor_min_area_m2,
                if cfg.require_cover { " under a roof" } else { "" }
            ),
        });
    }
    let used: Vec<usize> = match cfg.floor {
        -1 => (0..floors.len()).collect(),
        k if (k as usize) < floors.len() => vec![k as usize],
        k => {
            return Err(WorldError::Scene {
                path: path.display().to_string(),
                why: format!(
                    "`floor` = {k} but the building has {} storey(s) (0..={}) at heights {:?} m",
                    floors.len(),
                    floors.len() - 1,
                    floors.iter().map(|f| f.z).collect::<Vec<_>>()
                ),
            })
        }
    };
    let stem = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let scenes = used
        .iter()
        .map(|&k| storey_scene(&scene, &floors, k, &stem, &sha256))
        .collect();
    Ok(LoadedBuilding {
        record: SceneFileRecord {
            path: path.display().to_string(),
            sha256,
            floors_z: floors.iter().map(|f| f.z).collect(),
            floors_used: used,
        },
        floors,
        scenes,
        whole: scene,
        notes,
    })
}

/// Storey `k` of a building as its own scene: floor at z = 0, goals limited to the storey's own
/// objects (box centre between this floor and the next), named `FILE#floorK` when the building
/// has several storeys, seeded from the file hash and the storey.
pub fn storey_scene(whole: &Scene, floors: &[Floor], k: usize, file_name: &str, sha256: &str) -> Scene {
    let z = floors.get(k).map_or(0.0, |f| f.z);
    let mut s = lowered(whole, z);
    let top = floors.get(k + 1).map_or(f32::INFINITY, |f| f.z - z);
    s.instances.retain(|i| {
        let c = 0.5 * (i.min[2] + i.max[2]);
        (-0.5..top).contains(&c)
    });
    s.name = if floors.len() > 1 {
        format!("{file_name}#floor{k}")
    } else {
        file_name.to_string()
    };
    s.seed = seed_of(sha256, k);
    s
}

/// Every building `[world] scene` names, loaded.
pub fn load_buildings(cfg: &WorldConfig) -> Result<Vec<LoadedBuilding>, WorldError> {
    let mapping = load_mapping(cfg)?;
    scene_files(Path::new(&cfg.scene))?
        .iter()
        .map(|f| load_building(f, &mapping, cfg))
        .collect()
}
