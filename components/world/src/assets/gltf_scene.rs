//! glTF 2.0 → [`Scene`]: triangles of every mesh node with the node transforms applied, glTF's
//! y-up turned into our z-up (`(x, y, z)` → `(x, -z, y)`, a proper rotation, so windings keep
//! their sense), one instance per node whose name a [`CategoryMapping`] rule matches (its
//! descendants belong to it), the instance boxes, and the base-colour factor as albedo.
//!
//! Buffers: the GLB binary chunk, `data:` URIs (base64), or files next to the `.gltf`. Render such
//! scenes with `RenderOptions { cull_back_faces: false, .. }` unless their winding is known.

use super::{base64, AssetError, CategoryMapping};
use crate::mesh::{Material, SceneMesh, Tri};
use crate::scene::{Instance, Scene};
use std::path::Path;
use th_types::ObjectClass;

/// Upward-facing area (m²) near z = 0 that [`has_floor`] asks for.
const MIN_FLOOR_AREA_M2: f32 = 0.5;
/// How far from z = 0 floor triangles may lie, metres.
const FLOOR_TOLERANCE_M: f32 = 0.05;

type Mat4 = [[f32; 4]; 4];

/// Loads a `.gltf` or `.glb` file (adjacent buffer files are looked up next to it).
pub fn load_gltf(path: &Path, mapping: &CategoryMapping) -> Result<Scene, AssetError> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    load_gltf_slice(&bytes, path.parent(), &name, mapping)
}

/// Loads glTF JSON or GLB bytes; `base_dir` resolves relative buffer URIs (`None`: only
/// embedded buffers are allowed). Fails with [`AssetError::NoFloor`] when [`has_floor`] is false.
pub fn load_gltf_slice(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    mapping: &CategoryMapping,
) -> Result<Scene, AssetError> {
    let gerr = |reason: String| AssetError::Gltf {
        what: name.to_string(),
        reason,
    };
    let doc = gltf::Gltf::from_slice(bytes).map_err(|e| gerr(e.to_string()))?;
    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => doc
                .blob
                .clone()
                .ok_or_else(|| gerr("GLB binary chunk missing".into()))?,
            gltf::buffer::Source::Uri(uri) => load_uri(uri, base_dir).map_err(gerr)?,
        };
        if data.len() < b.length() {
            return Err(gerr(format!(
                "buffer {} is {} bytes, declared {}",
                b.index(),
                data.len(),
                b.length()
            )));
        }
        buffers.push(data);
    }
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| gerr("no scene".into()))?;
    let mut out = Builder {
        mesh: SceneMesh::default(),
        instances: Vec::new(),
        buffers: &buffers,
        mapping,
    };
    let default_mat = out.mesh.add_material(Material {
        albedo: [160, 160, 160],
        noise: 0.2,
    });
    let mut mats = Vec::new();
    for m in doc.materials() {
        let c = m.pbr_metallic_roughness().base_color_factor();
        // Linear base colour → sRGB (gamma 2.2 approximation).
        let s = |v: f32| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
        mats.push(out.mesh.add_material(Material {
            albedo: [s(c[0]), s(c[1]), s(c[2])],
            noise: 0.2,
        }));
    }
    for node in scene.nodes() {
        out.visit(&node, IDENTITY, None, &mats, default_mat, 0)
            .map_err(gerr)?;
    }
    // Mapped nodes without geometry have no box; their ids are simply unused.
    out.instances.retain(|i| i.min[0] <= i.max[0]);
    if out.mesh.triangles.is_empty() {
        return Err(AssetError::Empty {
            what: name.to_string(),
        });
    }
    if !has_floor(&out.mesh) {
        return Err(AssetError::NoFloor {
            what: name.to_string(),
            tolerance_m: FLOOR_TOLERANCE_M,
        });
    }
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for v in &out.mesh.vertices {
        for a in 0..2 {
            lo[a] = lo[a].min(v[a]);
            hi[a] = hi[a].max(v[a]);
        }
    }
    Ok(Scene {
        name: name.to_string(),
        seed: 0,
        mesh: out.mesh,
        instances: out.instances,
        rooms: Vec::new(),
        bounds_min: lo,
        bounds_max: hi,
    })
}

/// True when the mesh has at least 0.5 m² of upward-facing triangles within 5 cm of z = 0:
/// a cheap check that there is a floor to stand on (navigability itself is the navgrid's job).
pub fn has_floor(mesh: &SceneMesh) -> bool {
    let mut area = 0.0f32;
    for t in &mesh.triangles {
        let v = t.idx.map(|i| mesh.vertices.get(i as usize).copied());
        let [Some(a), Some(b), Some(c)] = v else { continue };
        if [a, b, c].iter().any(|p| p[2].abs() > FLOOR_TOLERANCE_M) {
            continue;
        }
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        // Either winding counts: floors are often single quads of unknown orientation.
        if len > 0.0 && n[2].abs() / len > 0.9 {
            area += 0.5 * len;
        }
    }
    area >= MIN_FLOOR_AREA_M2
}

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Column-major 4x4 product `a * b`.
fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0f32; 4]; 4];
    for (c, col) in r.iter_mut().enumerate() {
        for (row, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][row] * b[c][k]).sum();
        }
    }
    r
}

fn load_uri(uri: &str, base_dir: Option<&Path>) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest
            .split_once(";base64,")
            .ok_or("only base64 data URIs are supported")?;
        return base64::decode(data).ok_or_else(|| "invalid base64 in a data URI".to_string());
    }
    let dir = base_dir.ok_or("external buffer without a base directory")?;
    if uri.contains("..") || uri.starts_with('/') {
        return Err(format!("buffer URI {uri} leaves the scene's folder"));
    }
    let path = dir.join(uri.replace("%20", " "));
    std::fs::read(&path).map_err(|e| format!("buffer {}: {e}", path.display()))
}

struct Builder<'a> {
    mesh: SceneMesh,
    instances: Vec<Instance>,
    buffers: &'a [Vec<u8>],
    mapping: &'a CategoryMapping,
}

impl Builder<'_> {
    fn visit(
        &mut self,
        node: &gltf::Node<'_>,
        parent: Mat4,
        owner: Option<usize>,
        mats: &[u16],
        default_mat: u16,
        depth: usize,
    ) -> Result<(), String> {
        if depth > 64 {
            return Err("node hierarchy deeper than 64 (a cycle?)".into());
        }
        let world = mul(&parent, &node.transform().matrix());
        let mut owner = owner;
        if let Some(class) = node.name().and_then(|n| self.mapping.classify(n)) {
            let id = u16::try_from(self.instances.len() + 1).map_err(|_| "more than 65535 instances")?;
            self.instances.push(Instance {
                id,
                class,
                min: [f32::MAX; 3],
                max: [f32::MIN; 3],
                room: None,
            });
            owner = Some(self.instances.len() - 1);
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let mat = prim
                    .material()
                    .index()
                    .and_then(|i| mats.get(i).copied())
                    .unwrap_or(default_mat);
                self.primitive(&prim, &world, owner, mat)?;
            }
        }
        for child in node.children() {
            self.visit(&child, world, owner, mats, default_mat, depth + 1)?;
        }
        Ok(())
    }

    fn primitive(
        &mut self,
        prim: &gltf::Primitive<'_>,
        m: &Mat4,
        owner: Option<usize>,
        mat: u16,
    ) -> Result<(), String> {
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|v| v.as_slice()));
        let Some(pos) = reader.read_positions() else {
            return Ok(());
        };
        let base = self.mesh.vertices.len();
        for p in pos {
            let x = m[0][0] * p[0] + m[1][0] * p[1] + m[2][0] * p[2] + m[3][0];
            let y = m[0][1] * p[0] + m[1][1] * p[1] + m[2][1] * p[2] + m[3][1];
            let z = m[0][2] * p[0] + m[1][2] * p[1] + m[2][2] * p[2] + m[3][2];
            if !(x.is_finite() && y.is_finite() && z.is_finite()) {
                return Err("non-finite vertex position".into());
            }
            self.mesh.vertices.push([x, -z, y]);
        }
        let n = (self.mesh.vertices.len() - base) as u32;
        let idx: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..n).collect(),
        };
        let (id, class) = match owner {
            Some(o) => (self.instances[o].id, self.instances[o].class),
            None => (0, ObjectClass::None),
        };
        for t in idx.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err(format!(
                    "index {} out of range ({} vertices)",
                    t.iter().max().unwrap_or(&0),
                    n
                ));
            }
            let tri = [t[0] + base as u32, t[1] + base as u32, t[2] + base as u32];
            if let Some(o) = owner {
                for &i in &tri {
                    let v = self.mesh.vertices[i as usize];
                    let inst = &mut self.instances[o];
                    for ((lo, hi), c) in inst.min.iter_mut().zip(inst.max.iter_mut()).zip(v) {
                        *lo = lo.min(c);
                        *hi = hi.max(c);
                    }
                }
            }
            self.mesh.triangles.push(Tri {
                idx: tri,
                instance: id,
                class: class as u8,
                material: mat,
            });
        }
        Ok(())
    }
}
