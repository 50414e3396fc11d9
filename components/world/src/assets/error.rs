//! Typed errors of the asset loaders.

use std::path::PathBuf;

/// Why an asset could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum AssetError {
    #[error("cannot read {path}: {source}; check that the file exists and is readable")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("category mapping is malformed: {reason}; expected [[rule]] tables with `pattern` and `class` (a snake_case ObjectClass name)")]
    Mapping { reason: String },
    #[error("glTF {what} is invalid: {reason}; re-export it as glTF 2.0 (.gltf with embedded or adjacent buffers, or .glb)")]
    Gltf { what: String, reason: String },
    #[error("scene {what} has no floor: no upward-facing geometry within {tolerance_m} m of z = 0 (after y-up → z-up); check the up axis and that the floor is at height 0")]
    NoFloor { what: String, tolerance_m: f32 },
    #[error(
        "scene {what} has no triangles; check that its nodes reference meshes with TRIANGLES primitives"
    )]
    Empty { what: String },
    #[error("OBJ {what} cannot be read: {reason}")]
    Obj { what: String, reason: String },
    #[error("furniture catalog {path} is unusable: {reason}")]
    Catalog { path: PathBuf, reason: String },
}
