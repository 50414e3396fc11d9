//! Panic-free reading of glTF 2.0 JSON/GLB: the document, its buffers, accessors, primitives and
//! node transforms. Every index of the file is looked up with `get`, every byte range checked,
//! so a malformed file is an error, never a panic.

use super::AssetError;
use base64::alphabet::STANDARD;
use base64::engine::{DecodePaddingMode, GeneralPurpose, GeneralPurposeConfig};
use base64::Engine as _;
use gltf::json;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;
use nalgebra::{Affine3, Matrix4, Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// A node's transform, local or composed down the hierarchy (`parent * child` multiplies the
/// full 4x4 matrices). Affine: glTF requires `matrix` to decompose into TRS, so a point is mapped
/// by the upper 3x4 block ([`Affine3::transform_point`]) and never divided by the last row.
pub(super) type NodeTransform = Affine3<f32>;

/// Required extensions that only change appearance (which this loader reduces to the base
/// colour factor anyway): a file requiring them still loads.
const HARMLESS_EXTENSIONS: &[&str] = &[
    "KHR_texture_transform",
    "KHR_texture_basisu",
    "EXT_texture_webp",
    "EXT_texture_avif",
    "MSFT_texture_dds",
    "KHR_lights_punctual",
];

/// Most elements one accessor may declare (guards allocations on hostile counts; accessors with
/// a buffer view are bounded by its bytes as well).
const MAX_ELEMENTS: usize = 1 << 26;
/// Most elements of an accessor without a buffer view (all zeros).
const MAX_ZERO_ELEMENTS: usize = 1 << 20;

/// A parsed glTF document with its buffers loaded.
pub(super) struct Doc {
    pub root: json::Root,
    pub buffers: Vec<Vec<u8>>,
}

/// Parses glTF JSON or GLB bytes and loads the buffers (`base_dir` resolves relative URIs).
pub(super) fn open(bytes: &[u8], base_dir: Option<&Path>, what: &str) -> Result<Doc, AssetError> {
    let gerr = |reason: String| AssetError::Gltf {
        what: what.to_string(),
        reason,
    };
    let (json_bytes, blob) = if bytes.starts_with(b"glTF") {
        split_glb(bytes).map_err(gerr)?
    } else {
        (bytes, None)
    };
    let root: json::Root = json::deserialize::from_slice(json_bytes).map_err(|e| gerr(e.to_string()))?;
    if let Some(ext) = root
        .extensions_required
        .iter()
        .find(|e| !(HARMLESS_EXTENSIONS.contains(&e.as_str()) || e.starts_with("KHR_materials_")))
    {
        return Err(AssetError::Extension {
            what: what.to_string(),
            extension: ext.clone(),
        });
    }
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, b) in root.buffers.iter().enumerate() {
        let data = match &b.uri {
            None => blob
                .map(<[u8]>::to_vec)
                .ok_or_else(|| gerr(format!("buffer {i} has no uri and there is no GLB binary chunk")))?,
            Some(uri) => load_uri(uri, base_dir).map_err(gerr)?,
        };
        if (data.len() as u64) < b.byte_length.0 {
            return Err(gerr(format!(
                "buffer {i} is {} bytes, declared {}",
                data.len(),
                b.byte_length.0
            )));
        }
        buffers.push(data);
    }
    Ok(Doc { root, buffers })
}

/// The JSON and BIN chunks of a GLB.
fn split_glb(b: &[u8]) -> Result<(&[u8], Option<&[u8]>), String> {
    let u32_at = |o: usize| -> Option<u32> {
        b.get(o..o + 4)
            .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    };
    let version = u32_at(4).ok_or("GLB header truncated")?;
    if version != 2 {
        return Err(format!("GLB version {version}, expected 2"));
    }
    let total = (u32_at(8).ok_or("GLB header truncated")? as usize).min(b.len());
    let (mut at, mut json, mut bin) = (12usize, None, None);
    while at + 8 <= total {
        let (len, ty) = (
            u32_at(at).ok_or("GLB chunk truncated")? as usize,
            u32_at(at + 4).ok_or("GLB chunk truncated")?,
        );
        let data = b
            .get(at + 8..(at + 8).saturating_add(len))
            .filter(|_| (at + 8).saturating_add(len) <= total)
            .ok_or_else(|| format!("GLB chunk at byte {at} runs past the end of the file"))?;
        match ty {
            0x4E4F_534A if json.is_none() => json = Some(data),
            0x004E_4942 if bin.is_none() => bin = Some(data),
            _ => {}
        }
        at = at + 8 + len.div_ceil(4) * 4;
    }
    Ok((json.ok_or("GLB has no JSON chunk")?, bin))
}

/// Lenient standard base64: padding optional, non-zero trailing bits accepted.
const DATA_URI_BASE64: GeneralPurpose = GeneralPurpose::new(
    &STANDARD,
    GeneralPurposeConfig::new()
        .with_decode_padding_mode(DecodePaddingMode::Indifferent)
        .with_decode_allow_trailing_bits(true),
);

/// Decodes the base64 payload of a `data:` URI: standard alphabet (RFC 4648 §4), padding
/// optional, ASCII whitespace ignored, and the URL-safe `-`/`_` read as `+`/`/`; `None` when it
/// is not base64.
pub(super) fn decode_base64(s: &str) -> Option<Vec<u8>> {
    let symbols: Vec<u8> = s
        .bytes()
        .filter(|b| !b.is_ascii_whitespace())
        .map(|b| match b {
            b'-' => b'+',
            b'_' => b'/',
            b => b,
        })
        .collect();
    DATA_URI_BASE64.decode(symbols).ok()
}

fn load_uri(uri: &str, base_dir: Option<&Path>) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, data) = rest
            .split_once(";base64,")
            .ok_or("only base64 data URIs are supported")?;
        return decode_base64(data).ok_or_else(|| "invalid base64 in a data URI".to_string());
    }
    let dir = base_dir.ok_or("external buffer without a base directory")?;
    if uri.contains("..") || uri.starts_with('/') {
        return Err(format!("buffer URI {uri} leaves the scene's folder"));
    }
    let path = dir.join(uri.replace("%20", " "));
    std::fs::read(&path).map_err(|e| format!("buffer {}: {e}", path.display()))
}

/// Local transform of a node: `matrix` (column-major), or `T * R * S` from translation, rotation
/// (`[x, y, z, w]`, normalised: files store rounded coefficients; a zero quaternion is the
/// identity) and scale, each defaulting to the identity.
pub(super) fn node_matrix(n: &json::Node) -> NodeTransform {
    if let Some(m) = n.matrix {
        return Affine3::from_matrix_unchecked(Matrix4::from_column_slice(&m));
    }
    let [x, y, z, w] = n.rotation.map_or([0.0, 0.0, 0.0, 1.0], |r| r.0);
    let r =
        UnitQuaternion::try_new(Quaternion::new(w, x, y, z), 0.0).unwrap_or_else(UnitQuaternion::identity);
    let s = Vector3::from(n.scale.unwrap_or([1.0; 3]));
    let t = Vector3::from(n.translation.unwrap_or([0.0; 3]));
    // R * S scales R's columns; T * (R * S) sets the translation column.
    Affine3::from_matrix_unchecked(
        r.to_homogeneous()
            .prepend_nonuniform_scaling(&s)
            .append_translation(&t),
    )
}

/// One triangle-like primitive: positions (file frame) and vertex-index triples.
pub(super) struct Geometry {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub material: Option<usize>,
}

impl Doc {
    /// The triangles a primitive declares, from its accessors' counts alone (nothing decoded,
    /// never an error: a primitive that names no valid accessor counts 0). For what an ignored
    /// node would have contributed.
    pub fn declared_triangles(&self, p: &json::mesh::Primitive) -> usize {
        let count = |a: usize| self.root.accessors.get(a).map_or(0, |a| a.count.0);
        let Some(pos) = p.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            return 0;
        };
        let n = p
            .indices
            .as_ref()
            .map_or(count(pos.value()), |i| count(i.value()));
        let n = usize::try_from(n).unwrap_or(usize::MAX);
        match p.mode {
            Checked::Valid(Mode::Triangles) => n / 3,
            Checked::Valid(Mode::TriangleStrip | Mode::TriangleFan) => n.saturating_sub(2),
            _ => 0,
        }
    }

    /// The geometry of a primitive, or `None` when it is not made of triangles (points, lines)
    /// or has no positions.
    pub fn primitive(&self, p: &json::mesh::Primitive) -> Result<Option<Geometry>, String> {
        let mode = match p.mode {
            Checked::Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => m,
            _ => return Ok(None),
        };
        let Some(pos) = p.attributes.get(&Checked::Valid(Semantic::Positions)) else {
            return Ok(None);
        };
        let positions = self.read(pos.value(), Type::Vec3, |b, ct| match ct {
            ComponentType::F32 => Some([f32_at(b, 0), f32_at(b, 4), f32_at(b, 8)]),
            _ => None,
        })?;
        let n = positions.len() as u64;
        let idx: Vec<u32> = match &p.indices {
            Some(a) => self.read(a.value(), Type::Scalar, |b, ct| match ct {
                ComponentType::U8 => Some(u32::from(b[0])),
                ComponentType::U16 => Some(u32::from(u16::from_le_bytes([b[0], b[1]]))),
                ComponentType::U32 => Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                _ => None,
            })?,
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(&bad) = idx.iter().find(|&&i| u64::from(i) >= n) {
            return Err(format!("index {bad} out of range ({n} vertices)"));
        }
        let triangles = match mode {
            Mode::TriangleStrip => (2..idx.len())
                .map(|i| match i % 2 {
                    0 => [idx[i - 2], idx[i - 1], idx[i]],
                    _ => [idx[i - 1], idx[i - 2], idx[i]],
                })
                .collect(),
            Mode::TriangleFan => (2..idx.len()).map(|i| [idx[0], idx[i - 1], idx[i]]).collect(),
            _ => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        };
        Ok(Some(Geometry {
            positions,
            triangles,
            material: p.material.map(|m| m.value()),
        }))
    }

    /// The `COLOR_0` of a primitive as RGB in 0..1 per vertex (alpha dropped), or `None` when it
    /// has none. glTF allows VEC3 or VEC4 of float, normalized unsigned byte or unsigned short.
    pub fn colors(&self, p: &json::mesh::Primitive) -> Result<Option<Vec<[f32; 3]>>, String> {
        let Some(c) = p.attributes.get(&Checked::Valid(Semantic::Colors(0))) else {
            return Ok(None);
        };
        let ai = c.value();
        let ty = match self.root.accessors.get(ai).map(|a| a.type_) {
            Some(Checked::Valid(t @ (Type::Vec3 | Type::Vec4))) => t,
            Some(_) => return Err(format!("COLOR_0 accessor {ai} is neither VEC3 nor VEC4")),
            None => return Err(format!("accessor {ai} does not exist")),
        };
        let colors = self.read(ai, ty, |b, ct| {
            let at = |k: usize| match ct {
                ComponentType::F32 => Some(f32_at(b, 4 * k)),
                ComponentType::U8 => Some(f32::from(b[k]) / 255.0),
                ComponentType::U16 => Some(f32::from(u16::from_le_bytes([b[2 * k], b[2 * k + 1]])) / 65535.0),
                _ => None,
            };
            Some([at(0)?, at(1)?, at(2)?])
        })?;
        Ok(Some(colors))
    }

    /// Reads accessor `ai` of type `ty`; `decode` turns one element's bytes into a value, or
    /// `None` for a component type this reader does not take.
    fn read<T: Copy>(
        &self,
        ai: usize,
        ty: Type,
        decode: impl Fn(&[u8], ComponentType) -> Option<T>,
    ) -> Result<Vec<T>, String> {
        let a = self
            .root
            .accessors
            .get(ai)
            .ok_or_else(|| format!("accessor {ai} does not exist"))?;
        let Checked::Valid(json::accessor::GenericComponentType(ct)) = a.component_type else {
            return Err(format!("accessor {ai} has an unknown component type"));
        };
        if a.type_ != Checked::Valid(ty) {
            return Err(format!("accessor {ai} is not {ty:?}"));
        }
        let comps = ty.multiplicity();
        let size = comps * ct.size();
        let zero = vec![0u8; size];
        let first =
            decode(&zero, ct).ok_or_else(|| format!("accessor {ai}: {ct:?} {ty:?} is not supported"))?;
        let count = usize::try_from(a.count.0)
            .ok()
            .filter(|&c| c <= MAX_ELEMENTS)
            .ok_or_else(|| format!("accessor {ai} declares {} elements", a.count.0))?;
        let mut out = match &a.buffer_view {
            None if count > MAX_ZERO_ELEMENTS => {
                return Err(format!("accessor {ai} declares {count} elements without data"));
            }
            None => vec![first; count],
            Some(v) => {
                let offset = a.byte_offset.map_or(0, |o| o.0);
                let (data, stride) = self.view(v.value(), offset, count, size)?;
                (0..count)
                    .map(|i| decode(&data[i * stride..i * stride + size], ct).unwrap_or(first))
                    .collect()
            }
        };
        if let Some(sp) = &a.sparse {
            let n = usize::try_from(sp.count.0).unwrap_or(usize::MAX).min(count);
            let Checked::Valid(json::accessor::IndexComponentType(it)) = sp.indices.component_type else {
                return Err(format!("accessor {ai}: unknown sparse index type"));
            };
            let isz = it.size();
            let (ib, istride) =
                self.view(sp.indices.buffer_view.value(), sp.indices.byte_offset.0, n, isz)?;
            let (vb, vstride) = self.view(sp.values.buffer_view.value(), sp.values.byte_offset.0, n, size)?;
            for k in 0..n {
                let b = &ib[k * istride..k * istride + isz];
                let i = match it {
                    ComponentType::U8 => usize::from(b[0]),
                    ComponentType::U16 => usize::from(u16::from_le_bytes([b[0], b[1]])),
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                };
                let slot = out
                    .get_mut(i)
                    .ok_or_else(|| format!("accessor {ai}: sparse index {i} out of range"))?;
                *slot = decode(&vb[k * vstride..k * vstride + size], ct).unwrap_or(first);
            }
        }
        Ok(out)
    }

    /// The bytes of `count` elements of `size` bytes at `offset` in buffer view `vi`, and the
    /// stride; every element lies inside the view and its buffer.
    fn view(&self, vi: usize, offset: u64, count: usize, size: usize) -> Result<(&[u8], usize), String> {
        let v = self
            .root
            .buffer_views
            .get(vi)
            .ok_or_else(|| format!("buffer view {vi} does not exist"))?;
        let buf = self
            .buffers
            .get(v.buffer.value())
            .ok_or_else(|| format!("buffer view {vi}: buffer {} does not exist", v.buffer.value()))?;
        let stride = v.byte_stride.map_or(size, |s| s.0);
        if stride < size {
            return Err(format!("buffer view {vi}: stride {stride} < element size {size}"));
        }
        let start = v.byte_offset.map_or(0, |o| o.0);
        let range = |s: u64, l: u64| -> Option<std::ops::Range<usize>> {
            let e = s.checked_add(l)?;
            Some(usize::try_from(s).ok()?..usize::try_from(e).ok()?)
        };
        let view = range(start, v.byte_length.0)
            .and_then(|r| buf.get(r))
            .ok_or_else(|| format!("buffer view {vi} runs past the end of its buffer"))?;
        let need = match count {
            0 => Some(0),
            c => (c as u64 - 1)
                .checked_mul(stride as u64)
                .and_then(|x| x.checked_add(size as u64)),
        };
        let data = need
            .and_then(|n| range(offset, n))
            .and_then(|r| view.get(r))
            .ok_or_else(|| format!("buffer view {vi}: {count} elements at offset {offset} exceed it"))?;
        Ok((data, stride))
    }
}

fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}
