//! [`Scene`] → GLB (binary glTF 2.0), readable back by [`super::load_gltf`] with
//! [`super::CategoryMapping::builtin`] and by any glTF viewer.
//!
//! Layout: positions y-up (the inverse of the loader's map: world `(x, y, z)` → glTF
//! `(x, z, -y)`); one node per object instance named `"{class}_{id}"` ("chair_12",
//! "potted_plant_3") holding that instance's triangles; one node per class of the remaining
//! triangles (instance 0, or an id without an [`crate::scene::Instance`]) named by the class
//! ("wall", "floor", "door_frame"; class none → "structure"); one primitive per material used in
//! a node; one glTF material per scene material, base colour = albedo sRGB → linear (gamma 2.2,
//! the loader's inverse). Rooms, instance rooms and material noise are not exported.

use super::AssetError;
use crate::mesh::SceneMesh;
use crate::scene::Scene;
use serde_json::{json, Value};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use th_types::ObjectClass;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The scene as a GLB file's bytes.
pub fn scene_to_glb(scene: &Scene) -> Vec<u8> {
    let mesh = &scene.mesh;
    // Node groups: (name, triangle indices), instances first in their order, then the rest by class.
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    let mut by_id: HashMap<u16, usize> = HashMap::new();
    for inst in &scene.instances {
        if inst.id > 0 && !by_id.contains_key(&inst.id) {
            by_id.insert(inst.id, groups.len());
            groups.push((format!("{}_{}", inst.class.name(), inst.id), Vec::new()));
        }
    }
    let mut rest: BTreeMap<u8, Vec<usize>> = BTreeMap::new();
    for (k, t) in mesh.triangles.iter().enumerate() {
        match by_id.get(&t.instance) {
            Some(&g) if t.instance > 0 => groups[g].1.push(k),
            _ => rest.entry(t.class).or_default().push(k),
        }
    }
    for (class, tris) in rest {
        let name = match ObjectClass::from_id(class) {
            ObjectClass::None => "structure".to_string(),
            c => c.name().to_string(),
        };
        groups.push((name, tris));
    }

    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes) = (vec![], vec![], vec![], vec![]);
    for (name, tris) in groups.iter().filter(|(_, t)| !t.is_empty()) {
        let mut by_mat: BTreeMap<u16, Vec<usize>> = BTreeMap::new();
        for &k in tris {
            by_mat.entry(mesh.triangles[k].material).or_default().push(k);
        }
        let mut prims = Vec::new();
        for (mat, tris) in by_mat {
            let (pos, idx) = primitive_arrays(mesh, &tris);
            let (lo, hi) = bounds(&pos);
            let pa = push_accessor(&mut bin, &mut views, &mut accessors, &pos, ARRAY_BUFFER);
            accessors[pa]["type"] = json!("VEC3");
            accessors[pa]["componentType"] = json!(FLOAT);
            accessors[pa]["min"] = json!(lo);
            accessors[pa]["max"] = json!(hi);
            let ia = push_accessor(&mut bin, &mut views, &mut accessors, &idx, ELEMENT_ARRAY_BUFFER);
            accessors[ia]["type"] = json!("SCALAR");
            accessors[ia]["componentType"] = json!(UNSIGNED_INT);
            let mut p = json!({"attributes": {"POSITION": pa}, "indices": ia, "mode": 4});
            if usize::from(mat) < mesh.materials.len() {
                p["material"] = json!(mat);
            }
            prims.push(p);
        }
        nodes.push(json!({"name": name, "mesh": meshes.len()}));
        meshes.push(json!({"name": name, "primitives": prims}));
    }
    let materials: Vec<Value> = mesh
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let lin = |c: u8| (f32::from(c) / 255.0).powf(2.2);
            json!({
                "name": format!("material_{i}"),
                "pbrMetallicRoughness": {
                    "baseColorFactor": [lin(m.albedo[0]), lin(m.albedo[1]), lin(m.albedo[2]), 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0
                }
            })
        })
        .collect();
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "trihelper"},
        "scene": 0,
        "scenes": [{"name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
    });
    if !materials.is_empty() {
        doc["materials"] = Value::Array(materials);
    }
    if !bin.is_empty() {
        doc["buffers"] = json!([{"byteLength": bin.len()}]);
        doc["bufferViews"] = Value::Array(views);
        doc["accessors"] = Value::Array(accessors);
    }
    glb(&doc, &bin)
}

/// Writes [`scene_to_glb`] to `path`.
pub fn write_glb(path: &Path, scene: &Scene) -> Result<(), AssetError> {
    std::fs::write(path, scene_to_glb(scene)).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Local positions (glTF frame) and indices of the triangles `tris`.
fn primitive_arrays(mesh: &SceneMesh, tris: &[usize]) -> (Vec<[f32; 3]>, Vec<u32>) {
    let mut local: HashMap<u32, u32> = HashMap::new();
    let (mut pos, mut idx) = (Vec::new(), Vec::with_capacity(tris.len() * 3));
    for &k in tris {
        for &v in &mesh.triangles[k].idx {
            let i = *local.entry(v).or_insert_with(|| {
                let [x, y, z] = mesh.vertices.get(v as usize).copied().unwrap_or([0.0; 3]);
                pos.push([x, z, -y]);
                (pos.len() - 1) as u32
            });
            idx.push(i);
        }
    }
    (pos, idx)
}

fn bounds(pos: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    pos.iter()
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), p| {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            (lo, hi)
        })
}

/// Little-endian 4-byte values of an export array.
trait Le4 {
    fn write(&self, out: &mut Vec<u8>);
}

impl Le4 for [f32; 3] {
    fn write(&self, out: &mut Vec<u8>) {
        self.iter().for_each(|c| out.extend_from_slice(&c.to_le_bytes()));
    }
}

impl Le4 for u32 {
    fn write(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

/// Appends `items` to `bin` as a new buffer view and accessor (type fields set by the caller);
/// returns the accessor index.
fn push_accessor<T: Le4>(
    bin: &mut Vec<u8>,
    views: &mut Vec<Value>,
    accessors: &mut Vec<Value>,
    items: &[T],
    target: u32,
) -> usize {
    let offset = bin.len();
    items.iter().for_each(|i| i.write(bin));
    views
        .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bin.len() - offset, "target": target}));
    accessors.push(json!({"bufferView": views.len() - 1, "count": items.len()}));
    accessors.len() - 1
}

/// A GLB container: 12-byte header, the JSON chunk padded with spaces, the BIN chunk (if any)
/// padded with zeros.
pub(super) fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = doc.to_string().into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin_len = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin_len };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
        out.resize(total, 0);
    }
    out
}
