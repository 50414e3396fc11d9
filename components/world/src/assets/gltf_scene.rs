//! glTF 2.0 → [`Scene`]: triangles of every mesh node with the node transforms applied, scaled by
//! [`LoadOptions::scale`] and turned z-up ([`UpAxis::Y`], glTF's own convention:
//! `(x, y, z)` → `(x, -z, y)`, a proper rotation, so windings keep their sense; [`UpAxis::Z`]:
//! as they are). Nodes are mapped by a [`CategoryMapping`] as described in the `nodes` module:
//! one instance per node matched to an object class (its descendants belong to it), structure
//! classes label triangles without an instance, ignored subtrees are left out. Materials give
//! their base-colour factor as albedo; a missing material index falls back to a grey default.
//!
//! Clean-up: degenerate (zero-area) triangles are dropped and exactly doubled faces (same three
//! positions, any order or winding) kept once, the first one. Points and lines are skipped.
//!
//! Sanity checks: the horizontal extent must lie within 1 m .. 2 km ([`AssetError::Extent`]) and
//! at least 0.5 m² of triangles must face up (|normal z| > 0.9) at any height
//! ([`AssetError::NoFloor`]); where the floors are is the floor finder's business. When the
//! mapping's `[[ignore]]` entries removed every triangle the error names them and the nodes they
//! matched ([`AssetError::AllIgnored`]); past [`super::IGNORED_WARN_FRACTION`] of them
//! [`load_gltf_with_report`]'s report has a warning that does ([`IgnoreReport::warning`], which
//! loading a building logs and keeps among the world's notes), and a failed check says it first
//! ([`AssetError::MostlyIgnored`]).
//!
//! Buffers: the GLB binary chunk, `data:` URIs (base64), or files next to the `.gltf`. Render such
//! scenes with `RenderOptions { cull_back_faces: false, .. }` unless their winding is known.

use super::gltf_read;
use super::nodes::{walk, NodeVerdict, Owner};
use super::{AssetError, CategoryMapping, IgnoreReport};
use crate::mesh::{Material, SceneMesh, Tri};
use crate::scene::{Instance, Scene};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use th_types::ObjectClass;

/// Upward-facing area (m²) a scene must have ([`has_floor`]: near z = 0; the loader: anywhere).
const MIN_FLOOR_AREA_M2: f32 = 0.5;
/// How far from z = 0 floor triangles may lie for [`has_floor`], metres.
const FLOOR_TOLERANCE_M: f32 = 0.05;
/// Plausible horizontal extent of a scene, metres.
const MIN_EXTENT_M: f32 = 1.0;
const MAX_EXTENT_M: f32 = 2000.0;

/// Which axis of the file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpAxis {
    /// glTF's convention (the spec's): y up, mapped `(x, y, z)` → `(x, -z, y)`.
    #[default]
    Y,
    /// Already z up (some converters from CAD or BIM tools write this): taken as is.
    Z,
}

/// How to read a glTF scene into the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadOptions {
    /// Multiplies every position: 1.0 for metres, 0.001 for a model in millimetres. Finite, > 0.
    pub scale: f32,
    pub up: UpAxis,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            scale: 1.0,
            up: UpAxis::Y,
        }
    }
}

/// Loads a `.gltf` or `.glb` file (adjacent buffer files are looked up next to it).
pub fn load_gltf(path: &Path, mapping: &CategoryMapping, opts: &LoadOptions) -> Result<Scene, AssetError> {
    load_gltf_with_report(path, mapping, opts).map(|(scene, _)| scene)
}

/// [`load_gltf`], and what the mapping's ignore entries removed.
pub fn load_gltf_with_report(
    path: &Path,
    mapping: &CategoryMapping,
    opts: &LoadOptions,
) -> Result<(Scene, IgnoreReport), AssetError> {
    let bytes = std::fs::read(path).map_err(|source| AssetError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    load_gltf_slice_with_report(&bytes, path.parent(), &name, mapping, opts)
}

/// Loads glTF JSON or GLB bytes; `base_dir` resolves relative buffer URIs (`None`: only
/// embedded buffers are allowed).
pub fn load_gltf_slice(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    mapping: &CategoryMapping,
    opts: &LoadOptions,
) -> Result<Scene, AssetError> {
    load_gltf_slice_with_report(bytes, base_dir, name, mapping, opts).map(|(scene, _)| scene)
}

/// [`load_gltf_slice`], and what the mapping's ignore entries removed.
pub fn load_gltf_slice_with_report(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    mapping: &CategoryMapping,
    opts: &LoadOptions,
) -> Result<(Scene, IgnoreReport), AssetError> {
    if !(opts.scale.is_finite() && opts.scale > 0.0) {
        return Err(AssetError::Options {
            reason: format!("scale {}", opts.scale),
        });
    }
    let gerr = |reason: String| AssetError::Gltf {
        what: name.to_string(),
        reason,
    };
    let doc = gltf_read::open(bytes, base_dir, name)?;
    let mut mesh = SceneMesh::default();
    let default_mat = mesh.add_material(Material {
        albedo: [160, 160, 160],
        noise: 0.2,
    });
    let mut mats = Vec::with_capacity(doc.root.materials.len());
    for m in &doc.root.materials {
        let c = m.pbr_metallic_roughness.base_color_factor.0;
        // Linear base colour → sRGB (gamma 2.2 approximation).
        let s = |v: f32| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
        mats.push(mesh.add_material(Material {
            albedo: [s(c[0]), s(c[1]), s(c[2])],
            noise: 0.2,
        }));
    }
    let mut b = Builder {
        mesh,
        instances: Vec::new(),
        slots: HashMap::new(),
        faces: HashSet::new(),
        scale: opts.scale,
        up: opts.up,
    };
    let mut report = IgnoreReport::default();
    walk(&doc, mapping, false, |v| {
        let mesh = v.node.mesh.and_then(|m| doc.root.meshes.get(m.value()));
        if let (NodeVerdict::Ignored, Owner::Ignored { pattern, node }) = (v.verdict, v.owner) {
            // Counted, not decoded: an ignored node's data may be anything.
            let tris = mesh.map_or(0, |m| {
                m.primitives.iter().map(|p| doc.declared_triangles(p)).sum()
            });
            report.add(*node, pattern, tris, || {
                v.node
                    .name
                    .clone()
                    .or_else(|| mesh.and_then(|m| m.name.clone()))
                    .unwrap_or_else(|| format!("#{}", v.index))
            });
            return Ok(());
        }
        let label = match *v.owner {
            Owner::Object(class, _, seq) => (class, Some(seq)),
            Owner::Structure(class, _) => (class, None),
            Owner::Free | Owner::Ignored { .. } => (ObjectClass::None, None),
        };
        let Some(mi) = v.node.mesh else { return Ok(()) };
        let m = mesh.ok_or_else(|| format!("node {}: mesh {} does not exist", v.index, mi.value()))?;
        for p in &m.primitives {
            let Some(g) = doc.primitive(p)? else { continue };
            report.kept += g.triangles.len();
            let mat = g
                .material
                .and_then(|i| mats.get(i).copied())
                .unwrap_or(default_mat);
            b.add(&g, &v.world, label, mat)?;
        }
        Ok(())
    })
    .map_err(gerr)?;
    let Builder { mesh, instances, .. } = b;
    if mesh.triangles.is_empty() && report.kept == 0 && report.dropped() > 0 {
        return Err(AssetError::AllIgnored {
            what: name.to_string(),
            triangles: report.dropped(),
            nodes: report.summary(),
        });
    }
    if mesh.triangles.is_empty() {
        return Err(AssetError::Empty {
            what: name.to_string(),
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
    let area = upward_area(&mesh, None);
    let failed = if !(MIN_EXTENT_M..=MAX_EXTENT_M).contains(&extent) {
        Some(AssetError::Extent {
            what: name.to_string(),
            extent_m: extent,
        })
    } else if area < MIN_FLOOR_AREA_M2 {
        Some(AssetError::NoFloor {
            what: name.to_string(),
            area_m2: area,
            min_m2: MIN_FLOOR_AREA_M2,
        })
    } else {
        None
    };
    if let Some(cause) = failed {
        // With most of the scene ignored, the ignore entries are the likelier reason.
        return Err(match report.warning(name) {
            Some(warning) => AssetError::MostlyIgnored {
                warning,
                cause: Box::new(cause),
            },
            None => cause,
        });
    }
    let scene = Scene {
        name: name.to_string(),
        seed: 0,
        mesh,
        instances,
        rooms: Vec::new(),
        bounds_min: lo,
        bounds_max: hi,
    };
    Ok((scene, report))
}

/// True when the mesh has at least 0.5 m² of upward-facing triangles within 5 cm of z = 0:
/// a cheap check that there is a floor to stand on at the origin's height (navigability itself
/// is the navgrid's job). The glTF loader no longer requires it.
pub fn has_floor(mesh: &SceneMesh) -> bool {
    upward_area(mesh, Some(FLOOR_TOLERANCE_M)) >= MIN_FLOOR_AREA_M2
}

/// Area (m²) of the triangles whose normal is within ~25° of vertical (either winding: floors are
/// often single quads of unknown orientation), all of them or only those within `near_zero` of
/// z = 0.
fn upward_area(mesh: &SceneMesh, near_zero: Option<f32>) -> f32 {
    let mut area = 0.0f32;
    for t in &mesh.triangles {
        let v = t.idx.map(|i| mesh.vertices.get(i as usize).copied());
        let [Some(a), Some(b), Some(c)] = v else { continue };
        if near_zero.is_some_and(|tol| [a, b, c].iter().any(|p| p[2].abs() > tol)) {
            continue;
        }
        let n = cross(sub(b, a), sub(c, a));
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if len > 0.0 && n[2].abs() / len > 0.9 {
            area += 0.5 * len;
        }
    }
    area
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(u: [f32; 3], w: [f32; 3]) -> [f32; 3] {
    [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ]
}

/// True when the triangle has (numerically) no area: coincident or collinear corners.
pub(super) fn degenerate(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> bool {
    let d = |p: [f32; 3], q: [f32; 3]| [0, 1, 2].map(|k| f64::from(p[k]) - f64::from(q[k]));
    let (u, w) = (d(b, a), d(c, a));
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    let len2 = |v: [f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    // |u × w| = |u| |w| sin θ: below 1e-7 the corners are collinear up to f32 rounding.
    len2(n) <= 1e-14 * len2(u) * len2(w)
}

/// Order-independent key of a face: its three positions' bits, sorted.
pub(super) fn face_key(p: [[f32; 3]; 3]) -> [[u32; 3]; 3] {
    // +0.0 for -0.0, so that mirrored exports compare equal.
    let mut k = p.map(|v| v.map(|c| (c + 0.0).to_bits()));
    k.sort_unstable();
    k
}

struct Builder {
    mesh: SceneMesh,
    instances: Vec<Instance>,
    /// Visit number of the node that started an instance → index into `instances`.
    slots: HashMap<usize, usize>,
    faces: HashSet<[[u32; 3]; 3]>,
    scale: f32,
    up: UpAxis,
}

impl Builder {
    /// The index into `instances` of the instance started by node visit `seq`, created on first
    /// use (so mapped nodes without geometry make no instance, and ids have no gaps).
    fn instance(&mut self, seq: usize, class: ObjectClass) -> Result<usize, String> {
        if let Some(&k) = self.slots.get(&seq) {
            return Ok(k);
        }
        let id = u16::try_from(self.instances.len() + 1).map_err(|_| "more than 65535 instances")?;
        self.instances.push(Instance {
            id,
            class,
            min: [f32::MAX; 3],
            max: [f32::MIN; 3],
            room: None,
        });
        self.slots.insert(seq, self.instances.len() - 1);
        Ok(self.instances.len() - 1)
    }

    fn add(
        &mut self,
        g: &gltf_read::Geometry,
        m: &gltf_read::NodeTransform,
        (class, object): (ObjectClass, Option<usize>),
        mat: u16,
    ) -> Result<(), String> {
        let base = self.mesh.vertices.len();
        if base + g.positions.len() > u32::MAX as usize {
            return Err("more than 2^32 vertices".into());
        }
        let s = self.scale;
        for &p in &g.positions {
            let [x, y, z]: [f32; 3] = m.transform_point(&p.into()).into();
            let v = match self.up {
                UpAxis::Y => [x * s, -z * s, y * s],
                UpAxis::Z => [x * s, y * s, z * s],
            };
            if !v.iter().all(|c| c.is_finite()) {
                return Err("non-finite vertex position".into());
            }
            self.mesh.vertices.push(v);
        }
        for t in &g.triangles {
            let tri = t.map(|i| i + base as u32);
            let p = tri.map(|i| self.mesh.vertices[i as usize]);
            if degenerate(p[0], p[1], p[2]) || !self.faces.insert(face_key(p)) {
                continue;
            }
            let mut id = 0;
            if let Some(seq) = object {
                let k = self.instance(seq, class)?;
                let inst = &mut self.instances[k];
                id = inst.id;
                for v in p {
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
