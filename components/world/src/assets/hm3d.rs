//! HM3D-Semantics v0.2 object annotations: a scene's `<id>.semantic.glb` (the geometry of the
//! `<id>.basis.glb` render mesh, each vertex's `COLOR_0` being the colour of the object it belongs
//! to) read with its `<id>.semantic.txt` (`id,HEXCOLOR,"name",region` per object, see
//! [`crate::dataset::parse_semantic_txt`]) into a [`Scene`] whose triangles carry object
//! instances and classes.
//!
//! # Geometry
//!
//! As [`super::load_gltf`] reads it: the triangles of every mesh node with the node transforms,
//! [`LoadOptions::scale`] and [`LoadOptions::up`] applied (HM3D files are y-up glTF, the default),
//! degenerate triangles dropped and exactly doubled faces kept once, and the horizontal extent
//! checked ([`AssetError::Extent`]). Node names play no part here.
//!
//! # Labels
//!
//! A triangle takes the colour of its first vertex (HM3D colours are constant over an object).
//! The object listing that colour in the txt (the first such line, if several do) names it; its
//! name is classified by a [`CategoryMapping`] ([`CategoryMapping::classify`]):
//!
//! * an object class: the triangle belongs to that object's [`Instance`]. Instances are made for
//!   the objects that have triangles, with ids 1, 2, ... in the order of the txt's ids, and boxes
//!   around their triangles;
//! * a structure class (wall, floor, ceiling, door frame, step, [`super::is_structure`]): the class
//!   without an instance;
//! * no rule, or a rule with `class = "none"`: class `None`, instance 0.
//!
//! Triangles whose colour no object lists (or in a primitive without `COLOR_0`) are structure
//! without a class (instance 0, class `None`) and counted in [`Hm3dStats::unmatched_triangles`].
//!
//! # Colours
//!
//! `COLOR_0` may be VEC3 or VEC4 of float, normalized unsigned byte or normalized unsigned short;
//! each channel is read as a value `v` in 0..1. habitat-sim compares a glTF semantic mesh's vertex
//! colours with the txt after converting them from linear to sRGB bytes (`toSrgb`, in
//! `BaseMesh::convertMeshColors`, called with `convertToSRGB` for every non-PLY file by
//! `ResourceManager::flattenImportedMeshAndBuildSemantic`), while a file that stores the hex
//! colour's bytes as they are needs `round(v * 255)`. Both readings are tried, and the one under
//! which more triangles match an annotated colour is used ([`Hm3dStats::encoding`]; on a tie the
//! habitat-sim one).
//!
//! habitat-sim itself renders HM3D v0.2 semantics from the semantic mesh's textures; the vertex
//! colours read here are what it builds the objects' bounding boxes from.

use super::gltf_read;
use super::gltf_scene::{degenerate, face_key};
use super::nodes::walk;
use super::{is_structure, AssetError, CategoryMapping, LoadOptions, UpAxis};
use crate::dataset::{parse_semantic_txt, SemanticObject};
use crate::mesh::{Material, SceneMesh, Tri};
use crate::scene::{Instance, Scene};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use th_types::ObjectClass;

/// Plausible horizontal extent of a scene, metres (as for [`super::load_gltf`]).
const MIN_EXTENT_M: f32 = 1.0;
const MAX_EXTENT_M: f32 = 2000.0;

/// How the vertex colours were turned into the txt's 8-bit colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hm3dColourEncoding {
    /// Linear values converted to sRGB bytes, as habitat-sim reads glTF semantic meshes.
    #[default]
    LinearToSrgb,
    /// The stored values as bytes, `round(v * 255)`.
    AsStored,
}

/// What [`load_hm3d_semantic`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Hm3dStats {
    /// Annotated objects (txt lines) whose colour labels at least one triangle.
    pub objects: usize,
    /// Instances made (objects of an object class with triangles).
    pub instances: usize,
    /// Triangles whose colour no annotated object lists (or without vertex colours).
    pub unmatched_triangles: usize,
    /// Triangles of the scene (after dropping degenerate and doubled ones).
    pub triangles: usize,
    /// Objects listed in the txt.
    pub annotated: usize,
    /// The colour reading that was used.
    pub encoding: Hm3dColourEncoding,
}

/// `<stem>.semantic.glb` and `<stem>.semantic.txt` next to a scene file `<stem>.basis.glb` or
/// `<stem>.glb` (either naming; a `<stem>.semantic.glb` itself works too), when both exist.
pub fn hm3d_semantic_companions(scene_path: &Path) -> Option<(PathBuf, PathBuf)> {
    let name = scene_path.file_name()?.to_str()?;
    let stem = [".semantic.glb", ".basis.glb", ".glb"]
        .iter()
        .find_map(|suffix| name.strip_suffix(suffix))
        .filter(|s| !s.is_empty())?;
    let dir = scene_path.parent().unwrap_or_else(|| Path::new(""));
    let glb = dir.join(format!("{stem}.semantic.glb"));
    let txt = dir.join(format!("{stem}.semantic.txt"));
    (glb.is_file() && txt.is_file()).then_some((glb, txt))
}

/// The semantic mesh as a [`Scene`] labelled by the objects of the txt (see the module
/// documentation), with a neutral grey material per class, and what matched.
pub fn load_hm3d_semantic(
    semantic_glb: &Path,
    semantic_txt: &Path,
    mapping: &CategoryMapping,
    opts: &LoadOptions,
) -> Result<(Scene, Hm3dStats), AssetError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(AssetError::Options {
            reason: format!("scale {}", opts.scale),
        });
    }
    let objects = read_annotation(semantic_txt)?;
    let bytes = std::fs::read(semantic_glb).map_err(|source| AssetError::Io {
        path: semantic_glb.to_path_buf(),
        source,
    })?;
    let what = semantic_glb.display().to_string();
    let raw = read_geometry(&bytes, semantic_glb.parent(), &what, opts)?;
    label(raw, &objects, mapping, semantic_glb, semantic_txt)
}

fn read_annotation(path: &Path) -> Result<Vec<SemanticObject>, AssetError> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let err = |reason: String| AssetError::Hm3dAnnotation {
        path: path.to_path_buf(),
        reason,
    };
    let text = String::from_utf8(bytes).map_err(|e| {
        err(format!(
            "it is not UTF-8 text ({e}); pass the scene's `<id>.semantic.txt`, not the mesh"
        ))
    })?;
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    parse_semantic_txt(&text, &name).map_err(|e| err(e.to_string()))
}

/// The transformed geometry, each triangle with its first vertex's colour under both readings.
struct Raw {
    vertices: Vec<[f32; 3]>,
    triangles: Vec<RawTri>,
}

struct RawTri {
    idx: [u32; 3],
    /// `[LinearToSrgb, AsStored]` keys, or `None` without vertex colours.
    colour: Option<[u32; 2]>,
}

fn read_geometry(
    bytes: &[u8],
    base_dir: Option<&Path>,
    what: &str,
    opts: &LoadOptions,
) -> Result<Raw, AssetError> {
    let gerr = |reason: String| AssetError::Gltf {
        what: what.to_string(),
        reason,
    };
    let doc = gltf_read::open(bytes, base_dir, what)?;
    let mut raw = Raw {
        vertices: Vec::new(),
        triangles: Vec::new(),
    };
    let mut faces: HashSet<[[u32; 3]; 3]> = HashSet::new();
    let mut coloured = false;
    let s = opts.scale;
    // The empty mapping leaves every node unmapped and ignores none.
    walk(&doc, &CategoryMapping::default(), false, |v| {
        let Some(mi) = v.node.mesh else { return Ok(()) };
        let m = doc
            .root
            .meshes
            .get(mi.value())
            .ok_or_else(|| format!("node {}: mesh {} does not exist", v.index, mi.value()))?;
        for p in &m.primitives {
            let Some(g) = doc.primitive(p)? else { continue };
            let colours = doc.colors(p)?;
            if let Some(c) = &colours {
                if c.len() != g.positions.len() {
                    return Err(format!(
                        "node {}: COLOR_0 has {} elements for {} positions",
                        v.index,
                        c.len(),
                        g.positions.len()
                    ));
                }
                coloured = true;
            }
            let base = raw.vertices.len();
            if base + g.positions.len() > u32::MAX as usize {
                return Err("more than 2^32 vertices".into());
            }
            for &q in &g.positions {
                let [x, y, z]: [f32; 3] = v.world.transform_point(&q.into()).into();
                let w = match opts.up {
                    UpAxis::Y => [x * s, -z * s, y * s],
                    UpAxis::Z => [x * s, y * s, z * s],
                };
                if !w.iter().all(|c| c.is_finite()) {
                    return Err("non-finite vertex position".into());
                }
                raw.vertices.push(w);
            }
            for t in &g.triangles {
                let idx = t.map(|i| i + base as u32);
                let p = idx.map(|i| raw.vertices[i as usize]);
                if degenerate(p[0], p[1], p[2]) || !faces.insert(face_key(p)) {
                    continue;
                }
                let colour = colours
                    .as_ref()
                    .and_then(|c| c.get(t[0] as usize))
                    .map(|&rgb| [key(rgb.map(srgb_byte)), key(rgb.map(byte))]);
                raw.triangles.push(RawTri { idx, colour });
            }
        }
        Ok(())
    })
    .map_err(gerr)?;
    if !coloured {
        return Err(AssetError::NotSemanticMesh {
            what: what.to_string(),
        });
    }
    if raw.triangles.is_empty() {
        return Err(AssetError::Empty {
            what: what.to_string(),
        });
    }
    Ok(raw)
}

/// What an annotated object's name makes of its triangles.
#[derive(Clone, Copy)]
enum Kind {
    Object(ObjectClass),
    Structure(ObjectClass),
    Unclassified,
}

fn label(
    raw: Raw,
    objects: &[SemanticObject],
    mapping: &CategoryMapping,
    glb: &Path,
    txt: &Path,
) -> Result<(Scene, Hm3dStats), AssetError> {
    let what = glb.display().to_string();
    // Colour → the first object listing it.
    let mut by_colour: HashMap<u32, usize> = HashMap::with_capacity(objects.len());
    for (k, o) in objects.iter().enumerate() {
        by_colour.entry(key(o.color)).or_insert(k);
    }
    let matches = |e: usize| {
        raw.triangles
            .iter()
            .filter(|t| t.colour.is_some_and(|c| by_colour.contains_key(&c[e])))
            .count()
    };
    let (srgb, stored) = (matches(0), matches(1));
    let (encoding, e) = match stored > srgb {
        true => (Hm3dColourEncoding::AsStored, 1),
        false => (Hm3dColourEncoding::LinearToSrgb, 0),
    };
    if srgb.max(stored) == 0 {
        let colours: HashSet<u32> = raw
            .triangles
            .iter()
            .filter_map(|t| t.colour.map(|c| c[e]))
            .collect();
        return Err(AssetError::NoSemanticMatch {
            what,
            txt: txt.to_path_buf(),
            colours: colours.len(),
            annotated: objects.len(),
        });
    }
    // Object index of every triangle, and triangles per object.
    let owner: Vec<Option<usize>> = raw
        .triangles
        .iter()
        .map(|t| t.colour.and_then(|c| by_colour.get(&c[e]).copied()))
        .collect();
    let mut count = vec![0usize; objects.len()];
    for &k in owner.iter().flatten() {
        count[k] += 1;
    }
    let kinds: Vec<Kind> = objects
        .iter()
        .map(|o| match mapping.classify(&o.name) {
            None | Some(ObjectClass::None) => Kind::Unclassified,
            Some(c) if is_structure(c) => Kind::Structure(c),
            Some(c) => Kind::Object(c),
        })
        .collect();
    // Instances: objects of an object class with triangles, in the txt's id order.
    let mut order: Vec<usize> = (0..objects.len())
        .filter(|&k| count[k] > 0 && matches!(kinds[k], Kind::Object(_)))
        .collect();
    order.sort_by_key(|&k| objects[k].id);
    if order.len() > usize::from(u16::MAX) {
        return Err(AssetError::Gltf {
            what,
            reason: format!("{} annotated objects make more than 65535 instances", order.len()),
        });
    }
    let mut slot = vec![None; objects.len()];
    let mut instances = Vec::with_capacity(order.len());
    for &k in &order {
        let Kind::Object(class) = kinds[k] else { continue };
        slot[k] = Some(instances.len());
        instances.push(Instance {
            id: (instances.len() + 1) as u16,
            class,
            min: [f32::MAX; 3],
            max: [f32::MIN; 3],
            room: None,
        });
    }
    let mut mesh = SceneMesh {
        vertices: raw.vertices,
        triangles: Vec::with_capacity(raw.triangles.len()),
        materials: Vec::new(),
    };
    let mut materials = [None::<u16>; ObjectClass::COUNT];
    let mut unmatched = 0;
    for (t, k) in raw.triangles.iter().zip(&owner) {
        let (class, inst) = match k.map(|k| (kinds[k], slot[k])) {
            None => {
                unmatched += 1;
                (ObjectClass::None, None)
            }
            Some((Kind::Object(c), s)) => (c, s),
            Some((Kind::Structure(c), _)) => (c, None),
            Some((Kind::Unclassified, _)) => (ObjectClass::None, None),
        };
        let material = match materials[class as usize] {
            Some(m) => m,
            None => {
                let m = mesh.add_material(grey(class));
                materials[class as usize] = Some(m);
                m
            }
        };
        let mut instance = 0;
        if let Some(n) = inst {
            let i = &mut instances[n];
            instance = i.id;
            for v in t.idx.map(|v| mesh.vertices[v as usize]) {
                for ((lo, hi), c) in i.min.iter_mut().zip(i.max.iter_mut()).zip(v) {
                    *lo = lo.min(c);
                    *hi = hi.max(c);
                }
            }
        }
        mesh.triangles.push(Tri {
            idx: t.idx,
            instance,
            class: class as u8,
            material,
        });
    }
    let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
    for t in &mesh.triangles {
        for &i in &t.idx {
            let v = mesh.vertices[i as usize];
            for a in 0..2 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(MIN_EXTENT_M..=MAX_EXTENT_M).contains(&extent) {
        return Err(AssetError::Extent {
            what,
            extent_m: extent,
        });
    }
    let stats = Hm3dStats {
        objects: count.iter().filter(|&&c| c > 0).count(),
        instances: instances.len(),
        unmatched_triangles: unmatched,
        triangles: mesh.triangles.len(),
        annotated: objects.len(),
        encoding,
    };
    let name = glb
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = name
        .strip_suffix(".semantic.glb")
        .or_else(|| name.strip_suffix(".glb"))
        .unwrap_or(&name)
        .to_string();
    let scene = Scene {
        name,
        seed: 0,
        mesh,
        instances,
        rooms: Vec::new(),
        bounds_min: lo,
        bounds_max: hi,
    };
    Ok((scene, stats))
}

/// A neutral grey for a class (lighter or darker per class, so that classes stay apart).
fn grey(class: ObjectClass) -> Material {
    let g = 112 + (class as u8).wrapping_mul(37) % 96;
    Material {
        albedo: [g, g, g],
        noise: 0.2,
    }
}

fn key(c: [u8; 3]) -> u32 {
    u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2])
}

/// `round(v * 255)` of `v` clamped to 0..1 (NaN → 0).
fn byte(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The sRGB byte of a linear value (the sRGB transfer function, as Magnum's `Color3::toSrgb`).
fn srgb_byte(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    byte(s)
}
