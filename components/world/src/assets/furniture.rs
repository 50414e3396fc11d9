//! A catalog of real furniture meshes by [`ObjectClass`], normalised to a unit box so a
//! procedural house can put one where it would otherwise assemble boxes.

use super::mapping::default_furniture_class;
use super::obj::{self, RawMesh};
use super::AssetError;
use crate::mesh::{Material, SceneMesh, Tri};
use std::collections::BTreeMap;
use std::path::Path;
use th_types::ObjectClass;

/// Meshes with more triangles are skipped (they would dominate the render budget).
pub const MAX_FURNITURE_TRIANGLES: usize = 20_000;
/// At most this many meshes are kept per class.
pub const MAX_PER_CLASS: usize = 8;

/// One furniture model, z up, fitted into the unit box `[0, 1]³` (footprint `[0, 1]²`).
#[derive(Debug, Clone, PartialEq)]
pub struct FurnitureMesh {
    pub name: String,
    pub class: ObjectClass,
    /// Vertices in the unit box.
    pub vertices: Vec<[f32; 3]>,
    /// Vertex indices and an index into `colors`.
    pub triangles: Vec<([u32; 3], u16)>,
    /// Diffuse colours (sRGB).
    pub colors: Vec<[u8; 3]>,
    /// Real size (x width, y depth, z height), metres.
    pub size_m: [f32; 3],
}

impl FurnitureMesh {
    /// Turns an OBJ mesh (y up) into a unit-box mesh (z up: `(x, y, z)` → `(x, -z, y)`).
    /// `size_m` overrides the size taken from the mesh's own extent (in metres).
    pub(crate) fn from_raw(
        name: &str,
        class: ObjectClass,
        raw: RawMesh,
        size_m: Option<[f32; 3]>,
    ) -> Option<FurnitureMesh> {
        let verts: Vec<[f32; 3]> = raw.vertices.iter().map(|v| [v[0], -v[2], v[1]]).collect();
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for v in &verts {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        if !ext.iter().all(|e| e.is_finite() && *e > 1e-6) {
            return None;
        }
        let vertices = verts
            .iter()
            .map(|v| [0, 1, 2].map(|a| (v[a] - lo[a]) / ext[a]))
            .collect();
        Some(FurnitureMesh {
            name: name.to_string(),
            class,
            vertices,
            triangles: raw.triangles,
            colors: raw.colors,
            size_m: size_m.unwrap_or(ext),
        })
    }

    /// Appends the mesh scaled into the box `[min, max]` (world frame) to `mesh`, labelled with
    /// `instance` and the mesh's class; its colours become new materials with texture `noise`.
    pub fn place(&self, mesh: &mut SceneMesh, min: [f32; 3], max: [f32; 3], instance: u16, noise: f32) {
        let mbase = mesh.materials.len() as u16;
        for c in &self.colors {
            mesh.add_material(Material { albedo: *c, noise });
        }
        let vbase = mesh.vertices.len() as u32;
        let size = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
        mesh.vertices.extend(
            self.vertices
                .iter()
                .map(|v| [0, 1, 2].map(|a| min[a] + v[a] * size[a])),
        );
        mesh.triangles.extend(self.triangles.iter().map(|(t, m)| Tri {
            idx: t.map(|i| vbase + i),
            instance,
            class: self.class as u8,
            material: mbase + (*m).min(self.colors.len().saturating_sub(1) as u16),
        }));
    }
}

/// Furniture meshes by class.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FurnitureCatalog {
    pub by_class: BTreeMap<ObjectClass, Vec<FurnitureMesh>>,
}

impl FurnitureCatalog {
    /// The meshes of `class` (empty if none).
    pub fn get(&self, class: ObjectClass) -> &[FurnitureMesh] {
        self.by_class.get(&class).map(|v| v.as_slice()).unwrap_or(&[])
    }

    /// Total number of meshes.
    pub fn len(&self) -> usize {
        self.by_class.values().map(|v| v.len()).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds a mesh unless its class is full or it is too large; returns whether it was kept.
    pub fn insert(&mut self, m: FurnitureMesh) -> bool {
        let list = self.by_class.entry(m.class).or_default();
        if list.len() >= MAX_PER_CLASS || m.triangles.len() > MAX_FURNITURE_TRIANGLES {
            return false;
        }
        list.push(m);
        true
    }

    /// Whether a mesh of `class` would still be kept (used to skip decoding).
    pub(crate) fn wants(&self, class: ObjectClass) -> bool {
        self.get(class).len() < MAX_PER_CLASS
    }

    /// Reads every `*.obj` in `dir` (not recursive); the class comes from the file name
    /// ([`default_furniture_class`]), sizes from the mesh extent in metres, colours from `.mtl`
    /// files in the same folder. Files with an unknown class are skipped; a broken OBJ is an error.
    pub fn load_dir(dir: &Path) -> Result<FurnitureCatalog, AssetError> {
        let io = |source| AssetError::Io {
            path: dir.to_path_buf(),
            source,
        };
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")))
            .collect();
        paths.sort();
        let mut cat = FurnitureCatalog::default();
        for p in paths {
            let name = p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let Some(class) = default_furniture_class(&name) else {
                continue;
            };
            if !cat.wants(class) {
                continue;
            }
            let bytes = std::fs::read(&p).map_err(|source| AssetError::Io {
                path: p.clone(),
                source,
            })?;
            let raw = obj::parse(&bytes, |m| std::fs::read(dir.join(m)).ok()).map_err(|reason| {
                AssetError::Obj {
                    what: p.display().to_string(),
                    reason,
                }
            })?;
            if let Some(m) = FurnitureMesh::from_raw(&name, class, raw, None) {
                cat.insert(m);
            }
        }
        Ok(cat)
    }
}
