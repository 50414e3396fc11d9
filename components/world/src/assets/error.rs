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
    #[error("category mapping is malformed: {reason}; expected [[rule]] tables with `pattern` and `class` (a snake_case ObjectClass name) and [[ignore]] tables with `pattern`, each with an optional `except` list")]
    Mapping { reason: String },
    #[error("glTF {what} is invalid: {reason}; re-export it as glTF 2.0 (.gltf with embedded or adjacent buffers, or .glb)")]
    Gltf { what: String, reason: String },
    #[error("glTF {what} requires the extension {extension}, which this loader does not support (it reads uncompressed float geometry only); re-export the scene without it (e.g. Blender's glTF exporter with Compression unchecked)")]
    Extension { what: String, extension: String },
    #[error("invalid scene load options: {reason}; scene_scale must be a finite number > 0 (0.001 for a model in millimetres, 0.01 for centimetres)")]
    Options { reason: String },
    #[error("scene {what} spans {extent_m} m horizontally, outside the plausible 1 m .. 2 km; check [world] scene_scale (0.001 for a model in millimetres, 0.01 for centimetres) and scene_up")]
    Extent { what: String, extent_m: f32 },
    #[error("scene {what} has no floor: only {area_m2:.2} m² of upward-facing triangles (at least {min_m2} m² needed, at any height); check [world] scene_up and scene_scale: a z-up file read as y-up puts floors on their side; a model in millimetres needs scene_scale = 0.001")]
    NoFloor { what: String, area_m2: f32, min_m2: f32 },
    #[error(
        "scene {what} has no triangles; check that its nodes reference meshes with TRIANGLES primitives and that the mapping does not ignore them (--list-nodes)"
    )]
    Empty { what: String },
    /// `nodes`: [`super::IgnoreReport::summary`].
    #[error("scene {what}: the mapping's [[ignore]] entries removed all of its {triangles} triangles: {nodes}; an entry that matches a root or grouping node drops everything below it (IFC exports put the whole building under the site node): narrow its pattern or add an `except`, and see what each node gets with `trihelper scene --list-nodes --scene FILE`")]
    AllIgnored {
        what: String,
        triangles: usize,
        nodes: String,
    },
    /// A check after loading failed (`cause`: [`AssetError::Extent`] or [`AssetError::NoFloor`])
    /// on a scene whose ignore entries removed most of it (`warning`:
    /// [`super::IgnoreReport::warning`]).
    #[error("{warning}; and then: {cause}")]
    MostlyIgnored { warning: String, cause: Box<AssetError> },
    #[error("OBJ {what} cannot be read: {reason}")]
    Obj { what: String, reason: String },
    #[error("furniture catalog {path} is unusable: {reason}")]
    Catalog { path: PathBuf, reason: String },
    /// `reason` says what to fix (for a malformed line: the [`crate::dataset::DatasetError`]
    /// message).
    #[error("HM3D semantic annotation {path} is unusable: {reason}")]
    Hm3dAnnotation { path: PathBuf, reason: String },
    #[error("glTF {what} has no COLOR_0 vertex colours: not an HM3D semantic mesh; pass the scene's `<id>.semantic.glb` (the `<id>.basis.glb` render mesh carries no labels)")]
    NotSemanticMesh { what: String },
    #[error("no triangle of the semantic mesh {what} has a colour listed in {txt} ({colours} distinct triangle colours, {annotated} annotated objects); check that the .semantic.glb and .semantic.txt belong to the same scene and the same HM3D-Semantics release")]
    NoSemanticMatch {
        what: String,
        txt: PathBuf,
        colours: usize,
        annotated: usize,
    },
}
