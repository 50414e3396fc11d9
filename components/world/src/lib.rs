//! The embedded ObjectNav world: procedural houses, RGB-D + semantic rendering, habitat-lab
//! episodes and metrics, behind the `th_types::Environment` interface.

pub mod agent;
pub mod assets;
pub mod calibration;
pub mod config;
pub mod coverage;
pub mod dataset;
pub mod dataset_world;
pub mod env;
#[cfg(test)]
mod env_tests;
pub mod episodes;
pub mod error;
pub mod floors;
pub mod furniture_swap;
pub mod geodesic;
pub mod mesh;
pub mod metrics;
pub mod navgrid;
pub mod pictures;
pub mod procgen;
pub mod render;
pub mod scene;
pub mod scene_files;
#[cfg(test)]
mod scene_tests;
pub mod topdown;

pub use config::{FurnitureChoice, FurnitureSource, SuccessMode, WorldConfig};
pub use env::EmbeddedWorld;
pub use episodes::EpisodeSpec;
pub use error::WorldError;
pub use mesh::{Material, SceneMesh, Tri};
pub use procgen::{generate_scene, Preset};
pub use scene::{Instance, Room, RoomKind, Scene};
