//! The embedded ObjectNav world: procedural houses, RGB-D + semantic rendering, habitat-lab
//! episodes and metrics, behind the `th_types::Environment` interface.

pub mod mesh;
pub mod scene;

pub use mesh::{Material, SceneMesh, Tri};
pub use scene::{Instance, Room, RoomKind, Scene};
