//! Real meshes: glTF 2.0 scenes with a node-name → class mapping ([`load_gltf`],
//! [`CategoryMapping`]) and furniture meshes from OBJ files or Sweet Home 3D catalogs
//! ([`FurnitureCatalog`]) that procedural houses can use instead of box-assembled objects.
//!
//! The procedural primitives stay the zero-install default; everything here is optional input.

mod base64;
mod error;
mod furniture;
mod gltf_scene;
mod mapping;
mod obj;
mod sh3d;
#[cfg(test)]
mod tests;

pub use error::AssetError;
pub use furniture::{FurnitureCatalog, FurnitureMesh};
pub use gltf_scene::{has_floor, load_gltf, load_gltf_slice};
pub use mapping::{default_furniture_class, CategoryMapping, MappingRule};
pub use sh3d::DEFAULT_SH3D_DIR;
