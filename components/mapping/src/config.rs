//! Configuration of the mapping stage (`[mapping]` in `config/mapping.toml`).
//!
//! `Default` holds the paper's values; where the paper is silent the released L3MVN/TriHelper
//! code's value is used, and each field names its source.

use crate::MappingError;
use serde::{Deserialize, Serialize};

/// Which cells form the boundary of the explored region (paper §III-B-2, first step).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrontierBoundary {
    /// The outer contour of the largest explored blob, as the released code does
    /// (`findContours`, largest by area; L3MVN `main_llm_zeroshot.py:684-721`).
    LargestContour,
    /// Every explored cell that has an unexplored 4-neighbour (classic frontier definition,
    /// includes holes and separate blobs).
    ExploredUnknown,
}

/// All tunables of the semantic map and the frontier map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MappingConfig {
    /// Map rows, cells (L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: 960 = 48 m).
    pub map_rows: u32,
    /// Map columns, cells (L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: 960).
    pub map_cols: u32,
    /// Cell size, metres (paper §III-B-1 / L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: 0.05).
    pub resolution_m: f32,
    /// Pixel stride of the depth frame used for mapping; 1 = every pixel, 4 = the released
    /// code's 160x120 at 640x480 (L3MVN `agents/sem_exp.py:425-440`). The offset is `subsample / 2`.
    pub subsample: u32,
    /// Lowest obstacle point above the floor, metres (L3MVN `model.py:100-133`: 0.25).
    pub obstacle_min_height_m: f32,
    /// Highest obstacle point, metres above the camera (L3MVN `model.py:100-133`: +0.50).
    pub obstacle_max_above_camera_m: f32,
    /// Lowest point that marks a cell explored, metres (L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: z range -0.40).
    pub explored_min_height_m: f32,
    /// Highest point that marks a cell explored, metres (L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: z range 2.00).
    pub explored_max_height_m: f32,
    /// Lowest point whose label enters a category channel, metres (L3MVN `model.py:100-133` and
    /// the released code uses the obstacle band, 0.25).
    pub semantic_min_height_m: f32,
    /// Highest labelled point, metres above the camera (L3MVN `model.py:100-133`: +0.50).
    pub semantic_max_above_camera_m: f32,
    /// Depth readings above `min + fraction * (max - min)` are saturated and skipped
    /// (L3MVN `agents/sem_exp.py:425-440`: normalized depth > 0.99 is invalid).
    pub depth_saturation_fraction: f32,
    /// Points per cell per frame that mark an obstacle (L3MVN `model.py:100-133`: map_pred_threshold 1).
    pub obstacle_threshold: u32,
    /// Labelled points per cell per frame that mark a category, at
    /// `cat_threshold_reference_pixels` mapped pixels (L3MVN `model.py:100-133`: cat_pred_threshold 5).
    pub cat_pred_threshold: u32,
    /// Mapped pixels per frame at which `cat_pred_threshold` holds (L3MVN `arguments.py:62-65` and `agents/sem_exp.py:425-440`: 160x120).
    pub cat_threshold_reference_pixels: u32,
    /// Scale `cat_pred_threshold` by (mapped pixels / reference pixels), so a full-resolution
    /// frame needs as much surface per cell as the released 160x120 frame (this port).
    pub scale_cat_threshold: bool,
    /// Clear obstacle cells where the current frame sees free floor (L3MVN `model.py:120-185`).
    pub clear_obstacles: bool,
    /// Clear only when the camera is level, as the released code (L3MVN `model.py:120-185`).
    pub clear_obstacles_level_only: bool,
    /// Radius of the max-pool around this frame's obstacles that is never cleared, cells
    /// (L3MVN `model.py:120-185`: maxpool 3x3 = radius 1).
    pub clear_dilation_cells: u32,
    /// Half side of the square stamped on the current/past location channels, cells
    /// (L3MVN `arguments.py:144-146`, `main_llm_zeroshot.py:142-145`: 5x5 stamp = radius 2).
    pub location_stamp_radius_cells: u32,
    /// lambda_CU of S^CU = U - lambda_CU * C, cells of utility per metre of path cost
    /// (paper Eq. 1; the paper gives no value and the released code has none, this port: 1.0).
    pub frontier_lambda_cu: f32,
    /// Smallest frontier component kept, cells (L3MVN `main_llm_zeroshot.py:684-721` step 6: area > 4).
    pub frontier_min_cells: u32,
    /// Obstacle dilation before subtracting from the boundary, cells of radius
    /// (L3MVN `main_llm_zeroshot.py:684-721` step 1: 5x5 after the first call = radius 2).
    pub frontier_obstacle_dilation_cells: u32,
    /// MORPH_CLOSE radius on the explored map, cells (L3MVN `main_llm_zeroshot.py:684-721` step 2: 5x5 = 2).
    pub frontier_close_radius_cells: u32,
    /// Which boundary of the explored region is used (L3MVN `main_llm_zeroshot.py:684-721`).
    pub frontier_boundary: FrontierBoundary,
    /// Cells zeroed along the edge of the frontier window (L3MVN `main_llm_zeroshot.py:684-721` step 4: 2).
    pub frontier_border_cells: u32,
    /// Keep only frontiers whose path cost lies in the distance window
    /// (L3MVN `main_llm_zeroshot.py:684-721` step 6: 0.5 .. 5 m; the paper has none, so off by default).
    pub frontier_use_distance_window: bool,
    /// Lower end of the distance window, metres (L3MVN `main_llm_zeroshot.py:684-721`: 0.5).
    pub frontier_min_distance_m: f32,
    /// Upper end of the distance window, metres (L3MVN `main_llm_zeroshot.py:684-721`: 5.0).
    pub frontier_max_distance_m: f32,
    /// Most frontiers reported, best score first (L3MVN `main_llm_zeroshot.py:684-721`: top 4; at most
    /// th_types::MAX_FRONTIERS).
    pub frontier_max: u32,
    /// Side of the square around a frontier whose categories form `objects_mask`, metres
    /// (L3MVN `main_llm_zeroshot.py:728-756`: local_w / 6 = 80 cells = 4 m).
    pub frontier_object_window_m: f32,
    /// Skip the first connected component as the released code does (L3MVN `main_llm_zeroshot.py:684-721`
    /// ; off = fixed).
    pub frontier_skip_first_component: bool,
    /// Extract frontiers only inside the agent-centred 480x480 window, like the released local
    /// map (L3MVN `main_llm_zeroshot.py:684-721`); off = the whole explored bounding box of the map.
    pub frontier_window_only: bool,
}

impl Default for MappingConfig {
    fn default() -> Self {
        MappingConfig {
            map_rows: 960,
            map_cols: 960,
            resolution_m: 0.05,
            subsample: 1,
            obstacle_min_height_m: 0.25,
            obstacle_max_above_camera_m: 0.50,
            explored_min_height_m: -0.40,
            explored_max_height_m: 2.00,
            semantic_min_height_m: 0.25,
            semantic_max_above_camera_m: 0.50,
            depth_saturation_fraction: 0.99,
            obstacle_threshold: 1,
            cat_pred_threshold: 5,
            cat_threshold_reference_pixels: 160 * 120,
            scale_cat_threshold: true,
            clear_obstacles: true,
            clear_obstacles_level_only: true,
            clear_dilation_cells: 1,
            location_stamp_radius_cells: 2,
            frontier_lambda_cu: 1.0,
            frontier_min_cells: 5,
            frontier_obstacle_dilation_cells: 2,
            frontier_close_radius_cells: 2,
            frontier_boundary: FrontierBoundary::LargestContour,
            frontier_border_cells: 2,
            frontier_use_distance_window: false,
            frontier_min_distance_m: 0.5,
            frontier_max_distance_m: 5.0,
            frontier_max: 4,
            frontier_object_window_m: 4.0,
            frontier_skip_first_component: false,
            frontier_window_only: true,
        }
    }
}

/// The `[mapping]` table of a TOML file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
struct MappingFile {
    mapping: MappingConfig,
}

impl MappingConfig {
    /// Parses the `[mapping]` table of a TOML document and validates it.
    pub fn from_toml_str(text: &str) -> Result<MappingConfig, MappingError> {
        let f: MappingFile = toml::from_str(text).map_err(|e| MappingError::Config(e.to_string()))?;
        f.mapping.validate()?;
        Ok(f.mapping)
    }

    /// Checks every field; the error names the first bad key.
    pub fn validate(&self) -> Result<(), MappingError> {
        let bad = |m: String| Err(MappingError::Config(m));
        if self.map_rows < 8 || self.map_cols < 8 || self.map_rows > 8192 || self.map_cols > 8192 {
            return bad(format!(
                "map_rows/map_cols {}x{} must be in 8..=8192",
                self.map_rows, self.map_cols
            ));
        }
        if !(self.resolution_m.is_finite() && self.resolution_m > 0.0) {
            return bad(format!("resolution_m {} must be > 0", self.resolution_m));
        }
        if self.subsample == 0 || self.subsample > 32 {
            return bad(format!("subsample {} must be in 1..=32", self.subsample));
        }
        let finite = [
            ("obstacle_min_height_m", self.obstacle_min_height_m),
            ("obstacle_max_above_camera_m", self.obstacle_max_above_camera_m),
            ("explored_min_height_m", self.explored_min_height_m),
            ("explored_max_height_m", self.explored_max_height_m),
            ("semantic_min_height_m", self.semantic_min_height_m),
            ("semantic_max_above_camera_m", self.semantic_max_above_camera_m),
            ("frontier_lambda_cu", self.frontier_lambda_cu),
            ("frontier_min_distance_m", self.frontier_min_distance_m),
            ("frontier_max_distance_m", self.frontier_max_distance_m),
        ];
        for (k, v) in finite {
            if !v.is_finite() {
                return bad(format!("{k} = {v} must be finite"));
            }
        }
        if self.explored_min_height_m >= self.explored_max_height_m {
            return bad("explored_min_height_m must be below explored_max_height_m".into());
        }
        if !(self.depth_saturation_fraction > 0.0 && self.depth_saturation_fraction <= 1.0) {
            return bad(format!(
                "depth_saturation_fraction {} must be in (0, 1]",
                self.depth_saturation_fraction
            ));
        }
        if self.obstacle_threshold == 0 || self.cat_pred_threshold == 0 {
            return bad("obstacle_threshold and cat_pred_threshold must be >= 1".into());
        }
        if self.cat_threshold_reference_pixels == 0 {
            return bad("cat_threshold_reference_pixels must be >= 1".into());
        }
        if self.clear_dilation_cells > 16 || self.location_stamp_radius_cells > 32 {
            return bad("clear_dilation_cells must be <= 16 and location_stamp_radius_cells <= 32".into());
        }
        if self.frontier_obstacle_dilation_cells > 32 || self.frontier_close_radius_cells > 32 {
            return bad(
                "frontier_obstacle_dilation_cells and frontier_close_radius_cells must be <= 32".into(),
            );
        }
        if self.frontier_min_distance_m > self.frontier_max_distance_m {
            return bad("frontier_min_distance_m must not exceed frontier_max_distance_m".into());
        }
        if self.frontier_max as usize > th_types::MAX_FRONTIERS {
            return bad(format!(
                "frontier_max {} exceeds th_types::MAX_FRONTIERS",
                self.frontier_max
            ));
        }
        if !(self.frontier_object_window_m.is_finite() && self.frontier_object_window_m >= 0.0) {
            return bad("frontier_object_window_m must be finite and >= 0".into());
        }
        Ok(())
    }

    /// The map grid with the agent starting at its centre (paper §III-B-1).
    pub fn geometry(&self) -> th_types::MapGeometry {
        th_types::MapGeometry {
            rows: self.map_rows,
            cols: self.map_cols,
            resolution_m: self.resolution_m,
            origin_row: self.map_rows / 2,
            origin_col: self.map_cols / 2,
        }
    }

    /// Labelled points per cell needed in one frame of `mapped_pixels` pixels.
    pub fn effective_cat_threshold(&self, mapped_pixels: usize) -> u32 {
        if !self.scale_cat_threshold {
            return self.cat_pred_threshold;
        }
        let scale = mapped_pixels as f64 / self.cat_threshold_reference_pixels as f64;
        ((self.cat_pred_threshold as f64 * scale).round() as u32).max(1)
    }
}
