//! `[world]` configuration: which houses and episodes to build, the camera, the action space and
//! the success rule. `Default` = habitat ObjectNav HM3D values (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics3.3).

use crate::error::WorldError;
use crate::navgrid::NavGridConfig;
use crate::procgen::Preset;
use serde::{Deserialize, Serialize};
use th_types::CameraIntrinsics;

/// How success and DTG are judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SuccessMode {
    /// habitat-lab ObjectNav: stop with geodesic distance to the nearest viewpoint below
    /// `success_distance_m` (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics).
    Viewpoint,
    /// SemExp / L3MVN Gibson: stop inside the object region dilated by
    /// `gibson_success_distance_m` on the grid, no visibility check; d0 = geodesic + that distance
    /// (habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics).
    GibsonRegion,
}

/// Format of the folder named by [`WorldConfig::furniture_dir`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureSource {
    /// A flat folder of `*.obj` files, the class taken from each file name.
    ObjDir,
    /// A Sweet Home 3D furniture catalog (`*.sh3f`, e.g. Debian's `sweethome3d-furniture`).
    Sweethome3d,
}

/// Which furniture the houses get.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureChoice {
    /// `furniture_dir` when set, else procedural boxes; the runtime picks the Sweet Home 3D
    /// catalog when a real detector reads the frames.
    Auto,
    /// Procedural box-assembled furniture, whatever `furniture_dir` says.
    Procedural,
    /// The Sweet Home 3D catalog at `furniture_dir`, or when empty the one the data search finds
    /// ([`crate::assets::SH3D_CATALOG`]: a data folder's, then Debian's `sweethome3d-furniture`).
    Sweethome3d,
}

/// The embedded world's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorldConfig {
    /// House/episode preset: `gibson`, `hm3d-v2`, `hm3d-v1` (issue 2: default hm3d-v2).
    pub preset: String,
    /// Seed of the run; scene seeds derive from it.
    pub seed: u64,
    /// Number of episodes (habitat val: 2000 for HM3D v1, 1000 for v2; small here by default).
    pub episodes: usize,
    /// Episodes per scene (HM3D v1 val: ≈100 per scene; 10 keeps runs varied).
    pub episodes_per_scene: usize,
    /// Image width, pixels (habitat ObjectNav: 640).
    pub width: u32,
    /// Image height, pixels (habitat ObjectNav: 480).
    pub height: u32,
    /// Horizontal field of view, degrees (habitat ObjectNav: 79).
    pub hfov_deg: f32,
    /// Camera height above the floor, metres (habitat ObjectNav: 0.88).
    pub camera_height_m: f32,
    /// Depth sensor minimum, metres (habitat: 0.5).
    pub min_depth_m: f32,
    /// Depth sensor maximum, metres (habitat: 5.0).
    pub max_depth_m: f32,
    /// move_forward distance, metres (habitat `forward_step_size`: 0.25).
    pub forward_step_m: f32,
    /// turn_left / turn_right angle, degrees (habitat `turn_angle`: 30).
    pub turn_deg: f32,
    /// look_up / look_down angle, degrees (habitat `tilt_angle`: 30).
    pub tilt_deg: f32,
    /// Lowest camera tilt, degrees (L3MVN keeps −60; habitat's ObjectNav config sets no limit).
    pub min_tilt_deg: f32,
    /// Highest camera tilt, degrees (one look_up above level).
    pub max_tilt_deg: f32,
    /// Episode step limit (habitat `max_episode_steps`: 500).
    pub max_steps: u32,
    /// Success radius around viewpoints, metres (habitat ObjectNav `success_distance`: 0.1).
    pub success_distance_m: f32,
    /// Success rule: `viewpoint` (habitat-lab) or `gibson_region` (SemExp/L3MVN Gibson).
    pub success_mode: SuccessMode,
    /// Object-region dilation of the Gibson rule, metres (L3MVN `success_dist`: 1.0).
    pub gibson_success_distance_m: f32,
    /// Agent cylinder radius, metres (habitat ObjectNav: 0.18).
    pub agent_radius_m: f32,
    /// Agent height, metres (habitat ObjectNav: 0.88).
    pub agent_height_m: f32,
    /// Highest climbable step, metres (habitat AgentConfig `max_climb`: 0.2).
    pub max_climb_m: f32,
    /// Navigation-grid cell, metres (SemExp/L3MVN map resolution: 0.05).
    pub nav_cell_m: f32,
    /// Viewpoints lie within this distance of the object's box, metres (pirlnav `build_goal`
    /// `max_distance`: 1.0).
    pub viewpoint_max_distance_m: f32,
    /// Candidate viewpoints are tested every this many grid cells; each tested cell stands for
    /// its block (3 → 15 cm, a speed/accuracy trade-off of this implementation).
    pub viewpoint_stride_cells: usize,
    /// Width of the visibility renders, pixels (habitat renders at the sensor size; 80 here).
    pub viewpoint_render_width: u32,
    /// Height of the visibility renders, pixels.
    pub viewpoint_render_height: u32,
    /// Smallest island radius for a start, metres (habitat `ISLAND_RADIUS_LIMIT`: 1.5).
    pub island_radius_min_m: f32,
    /// Episodes with geodesic/Euclidean below this are rejected with probability (habitat
    /// pointnav generator: 1.05 for ObjectNav, per habitat-lab's ObjectNav definitions and the HM3D/Gibson episode statistics).
    pub straight_ratio_min: f32,
    /// Folder of real furniture meshes that replace the procedural box-assembled objects of the
    /// matching classes (issue 2 item 7); empty = procedural boxes (the zero-install default).
    pub furniture_dir: String,
    /// Format of `furniture_dir`: `obj_dir` or `sweethome3d`.
    pub furniture_source: FurnitureSource,
    /// Which furniture: `auto`, `procedural` or `sweethome3d` ([`FurnitureChoice`]).
    pub furniture: FurnitureChoice,
    /// A glTF building (`.glb`/`.gltf`) or a folder of them to build the episodes on; empty =
    /// procedural houses of `preset` (whose geodesic range and category mix still apply).
    pub scene: String,
    /// Node-name → class mapping of `scene` (TOML, see config/scene_mapping.toml); empty = that
    /// built-in mapping.
    pub mapping: String,
    /// Factor applied to the scene's positions (0.001 for a model in millimetres).
    pub scene_scale: f32,
    /// Up axis of the scene file: `y` (glTF's own convention) or `z`.
    pub scene_up: crate::assets::UpAxis,
    /// Storey of a loaded building to use (0 = lowest); -1 = every storey, each episode within the
    /// floor it starts on (habitat's single-floor ObjectNav episodes).
    pub floor: i32,
    /// Least upward-facing area at one height, and least navigable area, that makes a storey, m².
    pub floor_min_area_m2: f32,
    /// Least height between two storeys, metres.
    pub min_storey_height_m: f32,
    /// Loaded scenes: keep only floor under a roof, so that episodes start inside the building and
    /// not on the terrain around it.
    pub require_cover: bool,
    /// habitat ObjectNav episode file (`ObjectNavDatasetV1`, `.json.gz`) to run instead of
    /// generated episodes; its `scene_id`s are looked up in `scene_dir`.
    pub dataset: String,
    /// Folder the dataset's `scene_id`s are relative to (habitat's `scenes_dir`).
    pub scene_dir: String,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            preset: "hm3d-v2".into(),
            seed: 0,
            episodes: 20,
            episodes_per_scene: 10,
            width: 640,
            height: 480,
            hfov_deg: 79.0,
            camera_height_m: 0.88,
            min_depth_m: 0.5,
            max_depth_m: 5.0,
            forward_step_m: 0.25,
            turn_deg: 30.0,
            tilt_deg: 30.0,
            min_tilt_deg: -60.0,
            max_tilt_deg: 30.0,
            max_steps: 500,
            success_distance_m: 0.1,
            success_mode: SuccessMode::Viewpoint,
            gibson_success_distance_m: 1.0,
            agent_radius_m: 0.18,
            agent_height_m: 0.88,
            max_climb_m: 0.2,
            nav_cell_m: 0.05,
            viewpoint_max_distance_m: 1.0,
            viewpoint_stride_cells: 3,
            viewpoint_render_width: 80,
            viewpoint_render_height: 60,
            island_radius_min_m: 1.5,
            straight_ratio_min: 1.05,
            furniture_dir: String::new(),
            furniture_source: FurnitureSource::Sweethome3d,
            furniture: FurnitureChoice::Auto,
            scene: String::new(),
            mapping: String::new(),
            scene_scale: 1.0,
            scene_up: crate::assets::UpAxis::Y,
            floor: -1,
            floor_min_area_m2: 4.0,
            min_storey_height_m: 2.0,
            require_cover: true,
            dataset: String::new(),
            scene_dir: String::new(),
        }
    }
}

fn bad(field: &'static str, value: impl std::fmt::Display, why: &'static str) -> WorldError {
    WorldError::BadConfig {
        field,
        value: value.to_string(),
        why,
    }
}

impl WorldConfig {
    /// Parses a `[world]` table (or a bare table) from TOML text.
    pub fn from_toml(text: &str) -> Result<WorldConfig, WorldError> {
        #[derive(Deserialize)]
        struct Wrapper {
            world: WorldConfig,
        }
        let parsed = toml::from_str::<Wrapper>(text)
            .map(|w| w.world)
            .or_else(|_| toml::from_str::<WorldConfig>(text))
            .map_err(|e| {
                bad(
                    "toml",
                    e.message().replace('\n', " "),
                    "not a valid [world] table",
                )
            })?;
        parsed.validate()?;
        Ok(parsed)
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<Preset, WorldError> {
        let preset = Preset::from_name(&self.preset)?;
        let pos = |v: f32| v.is_finite() && v > 0.0;
        if self.episodes == 0 {
            return Err(bad("episodes", self.episodes, "need at least 1"));
        }
        if self.episodes_per_scene == 0 {
            return Err(bad("episodes_per_scene", 0, "need at least 1"));
        }
        th_types::observation::check_image_size(self.width as usize, self.height as usize)?;
        if !(self.hfov_deg.is_finite() && self.hfov_deg > 1.0 && self.hfov_deg < 179.0) {
            return Err(bad("hfov_deg", self.hfov_deg, "must be in (1, 179)"));
        }
        if !pos(self.camera_height_m) || self.camera_height_m > 3.0 {
            return Err(bad("camera_height_m", self.camera_height_m, "must be in (0, 3]"));
        }
        if !(self.min_depth_m.is_finite() && self.min_depth_m >= 0.0 && self.max_depth_m > self.min_depth_m) {
            return Err(bad(
                "max_depth_m",
                self.max_depth_m,
                "need 0 <= min_depth_m < max_depth_m",
            ));
        }
        for (name, v) in [
            ("forward_step_m", self.forward_step_m),
            ("turn_deg", self.turn_deg),
            ("tilt_deg", self.tilt_deg),
            ("success_distance_m", self.success_distance_m),
            ("gibson_success_distance_m", self.gibson_success_distance_m),
            ("agent_radius_m", self.agent_radius_m),
            ("agent_height_m", self.agent_height_m),
            ("viewpoint_max_distance_m", self.viewpoint_max_distance_m),
        ] {
            if !pos(v) {
                return Err(bad(name, v, "must be a positive number"));
            }
        }
        if !(self.nav_cell_m.is_finite() && (0.01..=0.5).contains(&self.nav_cell_m)) {
            return Err(bad("nav_cell_m", self.nav_cell_m, "must be in [0.01, 0.5]"));
        }
        if !(self.min_tilt_deg.is_finite() && self.max_tilt_deg.is_finite() && self.min_tilt_deg <= 0.0)
            || self.max_tilt_deg < 0.0
        {
            return Err(bad(
                "min_tilt_deg",
                self.min_tilt_deg,
                "need min_tilt_deg <= 0 <= max_tilt_deg",
            ));
        }
        if self.max_steps == 0 {
            return Err(bad("max_steps", 0, "need at least 1"));
        }
        if !(self.max_climb_m.is_finite()
            && self.max_climb_m >= 0.0
            && self.max_climb_m < self.agent_height_m)
        {
            return Err(bad(
                "max_climb_m",
                self.max_climb_m,
                "need 0 <= max_climb_m < agent_height_m",
            ));
        }
        if self.viewpoint_stride_cells == 0 || self.viewpoint_stride_cells > 10 {
            return Err(bad(
                "viewpoint_stride_cells",
                self.viewpoint_stride_cells,
                "must be in 1..=10",
            ));
        }
        th_types::observation::check_image_size(
            self.viewpoint_render_width as usize,
            self.viewpoint_render_height as usize,
        )?;
        if !(self.island_radius_min_m.is_finite() && self.island_radius_min_m >= 0.0) {
            return Err(bad(
                "island_radius_min_m",
                self.island_radius_min_m,
                "must be >= 0",
            ));
        }
        if !(self.straight_ratio_min.is_finite() && self.straight_ratio_min >= 1.0) {
            return Err(bad("straight_ratio_min", self.straight_ratio_min, "must be >= 1"));
        }
        if !(self.scene_scale.is_finite() && self.scene_scale > 0.0) {
            return Err(bad("scene_scale", self.scene_scale, "must be a positive number"));
        }
        if self.floor < -1 {
            return Err(bad(
                "floor",
                self.floor,
                "use -1 (every storey) or a storey index >= 0",
            ));
        }
        if !pos(self.floor_min_area_m2) {
            return Err(bad(
                "floor_min_area_m2",
                self.floor_min_area_m2,
                "must be a positive number",
            ));
        }
        if !pos(self.min_storey_height_m) {
            return Err(bad(
                "min_storey_height_m",
                self.min_storey_height_m,
                "must be a positive number",
            ));
        }
        if !self.dataset.is_empty() && !self.scene.is_empty() {
            return Err(bad(
                "scene",
                &self.scene,
                "a dataset names its own scenes: set `scene_dir` (the folder of its scene_ids) and leave `scene` empty",
            ));
        }
        Ok(preset)
    }

    /// The camera of the observations.
    pub fn intrinsics(&self) -> CameraIntrinsics {
        CameraIntrinsics {
            width: self.width,
            height: self.height,
            hfov_deg: self.hfov_deg,
            camera_height_m: self.camera_height_m,
            min_depth_m: self.min_depth_m,
            max_depth_m: self.max_depth_m,
        }
    }

    /// The camera of the viewpoint visibility renders (same optics, lower resolution).
    pub fn viewpoint_intrinsics(&self) -> CameraIntrinsics {
        CameraIntrinsics {
            width: self.viewpoint_render_width,
            height: self.viewpoint_render_height,
            ..self.intrinsics()
        }
    }

    /// Whether the episodes are built on loaded scenes (a glTF file or a dataset) rather than
    /// procedural houses.
    pub fn loads_scenes(&self) -> bool {
        !self.scene.is_empty() || !self.dataset.is_empty()
    }

    /// The navigation-grid geometry.
    pub fn nav(&self) -> NavGridConfig {
        NavGridConfig {
            cell_m: self.nav_cell_m,
            agent_radius_m: self.agent_radius_m,
            agent_height_m: self.agent_height_m,
            max_climb_m: self.max_climb_m,
            floor_z: 0.0,
            require_cover: self.require_cover && self.loads_scenes(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_toml_matches_defaults_and_bad_values_are_named() {
        let text = include_str!("../../../config/world.toml");
        let c = WorldConfig::from_toml(text).expect("config/world.toml parses");
        assert_eq!(c, WorldConfig::default());
        let e = WorldConfig::from_toml("[world]\npreset = \"mp3d\"\n").unwrap_err();
        assert!(e.to_string().contains("mp3d"));
        let e = WorldConfig::from_toml("[world]\nhfov_deg = nan\n").unwrap_err();
        assert!(e.to_string().contains("hfov_deg"));
        let e = WorldConfig::from_toml("[world]\nwidth = 641\n").unwrap_err();
        assert!(e.to_string().contains("641"));
        assert!(WorldConfig::from_toml("[world]\nbogus = 1\n").is_err());
    }
}
