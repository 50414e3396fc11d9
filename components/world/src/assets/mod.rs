//! Real meshes: glTF 2.0 scenes with a node-name → class mapping ([`load_gltf`],
//! [`CategoryMapping`], [`list_nodes`]) and back ([`scene_to_glb`]), and furniture meshes from OBJ
//! files or Sweet Home 3D catalogs ([`FurnitureCatalog`]) that procedural houses can use instead
//! of box-assembled objects. HM3D-Semantics object annotations (`*.semantic.glb` with
//! `*.semantic.txt`) label a scene's triangles by object ([`load_hm3d_semantic`]).
//!
//! The procedural primitives stay the zero-install default; everything here is optional input.

mod error;
mod export;
#[cfg(test)]
mod export_tests;
mod furniture;
mod gltf_read;
mod gltf_scene;
#[cfg(test)]
mod gltf_tests;
mod hm3d;
#[cfg(test)]
mod hm3d_tests;
mod ignored;
#[cfg(test)]
mod ignored_tests;
mod mapping;
#[cfg(test)]
mod mapping_tests;
mod nodes;
mod obj;
mod sh3d;
#[cfg(test)]
mod tests;

pub use error::AssetError;
pub use export::{scene_to_glb, write_glb};
pub use furniture::{FurnitureCatalog, FurnitureMesh};
pub use gltf_scene::{
    has_floor, load_gltf, load_gltf_slice, load_gltf_slice_with_report, load_gltf_with_report, LoadOptions,
    UpAxis,
};
pub use hm3d::{hm3d_semantic_companions, load_hm3d_semantic, Hm3dColourEncoding, Hm3dStats};
pub use ignored::{IgnoreReport, IgnoredNode, IGNORED_WARN_FRACTION};
pub use mapping::{default_furniture_class, CategoryMapping, IgnoreRule, MappingRule};
pub use nodes::{is_structure, list_nodes, list_nodes_file, NodeReport, NodeVerdict};
pub use sh3d::{locate_sh3d_catalog, DEFAULT_SH3D_DIR, SH3D_CATALOG};
