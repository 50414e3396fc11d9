//! The flags that point a command at real buildings instead of procedural houses: `--scene`,
//! `--mapping`, `--floor`, `--scene-scale`, `--scene-up`, `--dataset`, `--scene-dir` (the
//! `[world]` keys of the same names).

use serde::Deserialize;
use std::path::PathBuf;
use th_world::config::WorldConfig;
use trihelper_runtime::config::ConfigSources;

#[derive(clap::Args, Debug, Clone, Default)]
pub struct SceneArgs {
    /// A glTF building (.glb/.gltf) or a folder of them: episodes are generated on it as on the
    /// procedural houses (`[world] scene`).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Node-name → class mapping of the scene, TOML (default: config/scene_mapping.toml, built in).
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Storey of a multi-storey building (0 = lowest; default: every storey, each episode on the
    /// floor it starts on).
    #[arg(long)]
    pub floor: Option<i32>,
    /// Factor applied to the scene's positions (0.001 for a model in millimetres).
    #[arg(long)]
    pub scene_scale: Option<f32>,
    /// Up axis of the scene file: y (glTF's convention) or z.
    #[arg(long, value_parser = ["y", "z"])]
    pub scene_up: Option<String>,
    /// habitat ObjectNav episode file (ObjectNavDatasetV1, .json.gz) to run.
    #[arg(long)]
    pub dataset: Option<PathBuf>,
    /// Folder the dataset's scene_id paths are relative to (default: the dataset's folder).
    #[arg(long)]
    pub scene_dir: Option<PathBuf>,
}

/// A path as the config stores it: absolute, so that stage processes started elsewhere and the
/// recorded config find the same file.
fn abs(p: &std::path::Path) -> String {
    std::path::absolute(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

impl SceneArgs {
    /// The flags as `[world]` overrides.
    pub fn overrides(&self) -> Vec<(&'static str, toml::Value)> {
        let mut out: Vec<(&'static str, toml::Value)> = Vec::new();
        if let Some(p) = &self.scene {
            out.push(("world.scene", abs(p).into()));
        }
        if let Some(p) = &self.mapping {
            out.push(("world.mapping", abs(p).into()));
        }
        if let Some(f) = self.floor {
            out.push(("world.floor", (f as i64).into()));
        }
        if let Some(s) = self.scene_scale {
            out.push(("world.scene_scale", (s as f64).into()));
        }
        if let Some(u) = &self.scene_up {
            out.push(("world.scene_up", u.clone().into()));
        }
        if let Some(p) = &self.dataset {
            out.push(("world.dataset", abs(p).into()));
        }
        if let Some(p) = &self.scene_dir {
            out.push(("world.scene_dir", abs(p).into()));
        }
        out
    }

    /// Adds the flags to a command's config layers.
    pub fn apply(&self, src: &mut ConfigSources) {
        for (k, v) in self.overrides() {
            src.set(k, v);
        }
    }

    /// Applies the flags to a bare world config (commands that build no pipeline).
    pub fn apply_world(&self, cfg: &mut WorldConfig) -> anyhow::Result<()> {
        let mut table = toml::Table::new();
        for (k, v) in self.overrides() {
            table.insert(k.trim_start_matches("world.").to_string(), v);
        }
        let mut merged = toml::Table::try_from(&*cfg)?;
        merged.extend(table);
        *cfg = WorldConfig::deserialize(toml::Value::Table(merged))?;
        Ok(())
    }

    /// Whether any flag names a real building or dataset.
    pub fn is_set(&self) -> bool {
        self.scene.is_some() || self.dataset.is_some()
    }
}

/// The files a world config builds on, with their hashes, for `run.json` and `summary.json`
/// (empty for procedural houses).
pub fn scene_refs(w: &WorldConfig) -> anyhow::Result<Vec<crate::eval::harness::SceneRef>> {
    use th_world::scene_files::{file_sha256, scene_files};
    let mut out = Vec::new();
    let mut add = |role: &str, p: &std::path::Path| -> anyhow::Result<()> {
        out.push(crate::eval::harness::SceneRef {
            role: role.into(),
            path: p.display().to_string(),
            sha256: file_sha256(p)?,
        });
        Ok(())
    };
    if !w.scene.is_empty() {
        for f in scene_files(std::path::Path::new(&w.scene))? {
            add("scene", &f)?;
        }
    }
    if !w.dataset.is_empty() {
        add("dataset", std::path::Path::new(&w.dataset))?;
    }
    if w.loads_scenes() && !w.mapping.is_empty() {
        add("mapping", std::path::Path::new(&w.mapping))?;
    }
    Ok(out)
}
