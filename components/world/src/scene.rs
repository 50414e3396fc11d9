//! A scene: its triangles plus the object instances and rooms the generator (or a loader) knows.

use crate::mesh::SceneMesh;
use serde::{Deserialize, Serialize};
use th_types::ObjectClass;

/// Room types of the procedural houses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomKind {
    Bedroom,
    Bathroom,
    LivingRoom,
    Kitchen,
    Dining,
    Office,
    Hallway,
}

/// One object instance (ground truth).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    /// Instance id as rendered (>= 1).
    pub id: u16,
    pub class: ObjectClass,
    /// Axis-aligned bounding box in the world frame (metres, z up).
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// Index into [`Scene::rooms`], if the instance belongs to a room.
    pub room: Option<u16>,
}

/// One room's footprint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Room {
    pub kind: RoomKind,
    /// Footprint rectangle in the world frame, metres.
    pub min: [f32; 2],
    pub max: [f32; 2],
}

/// A complete scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Scene {
    pub name: String,
    pub seed: u64,
    pub mesh: SceneMesh,
    pub instances: Vec<Instance>,
    pub rooms: Vec<Room>,
    /// Horizontal extent of the scene, metres.
    pub bounds_min: [f32; 2],
    pub bounds_max: [f32; 2],
}

impl Scene {
    pub fn instance(&self, id: u16) -> Option<&Instance> {
        self.instances.iter().find(|i| i.id == id)
    }
}
