//! Semantic map (n+5 channels), depth projection and frontier extraction with cost-utility
//! scores (paper §III-B).
//!
//! * [`SemanticMap`]: the C x H x W map of §III-B-1 (obstacle, explored, current location,
//!   past locations, n categories, false targets); [`SemanticMap::update`] integrates a frame.
//! * [`SemanticMap::frontiers`]: the frontier map of §III-B-2 with `S^CU = U - lambda_CU * C`.
//! * [`SemanticMap::write_view`]: the agent-centred [`th_types::MapView`] window.
//! * [`render::render_map`]: a picture in the paper's style.
//! * [`synth`]: procedural frames; `bench` (feature `bench`, off by default): the
//!   `trihelper bench map` measurement on them.
//!
//! Choices where the paper is silent or the released code has quirks (all in [`MappingConfig`]):
//! * Explored = any valid depth point between -0.40 m and 2.00 m (the released voxel z range),
//!   so floor cells seen are explored; there is no free-space ray casting (as released).
//! * Points are binned to the nearest cell instead of the released trilinear splat; zero-depth
//!   holes are skipped (and counted) instead of filled with the column maximum.
//! * `cat_pred_threshold` (5 at 160x120) is scaled by the mapped pixel count (80 at 640x480).
//! * Semantics come from the obstacle band unless `semantic_min_height_m` is lowered.
//! * Frontiers: 5x5 obstacle dilation always, label
//!   1 not skipped (an option), no 0.5-5 m distance window (option), lambda_CU = 1 cell/m
//!   (the paper gives no value), top 4 frontiers (as released; up to 32).

#[cfg(any(test, feature = "bench"))]
pub mod bench;
#[cfg(any(test, feature = "bench"))]
pub mod bench_projection;
pub mod config;
pub mod error;
pub mod frontier;
pub mod map;
pub mod morph;
pub mod path_cost;
mod projection;
pub mod render;
mod stamps;
pub mod synth;
pub mod update;
pub mod view;

pub use config::{FrontierBoundary, MappingConfig};
pub use error::MappingError;
pub use frontier::{cost_utility_score, rerank_frontiers, FrontierSet};
pub use map::{Channel, SemanticMap, NUM_CHANNELS};
pub use path_cost::{DistanceFieldCost, EuclideanCost, PathCost, PathCostModel};
pub use update::UpdateStats;
pub use view::window_for;
