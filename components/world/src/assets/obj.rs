//! OBJ (+ MTL diffuse colours) → a triangle list, via `tobj`.

use std::io::BufReader;
use std::path::Path;

/// Geometry of one OBJ file in its own frame (y up as OBJ exporters write it).
#[derive(Debug, Clone, Default)]
pub(crate) struct RawMesh {
    pub vertices: Vec<[f32; 3]>,
    /// Vertex indices and a material index into `colors`.
    pub triangles: Vec<([u32; 3], u16)>,
    /// Diffuse colours (sRGB) of the materials; index 0 is the default grey.
    pub colors: Vec<[u8; 3]>,
}

/// Parses OBJ bytes; `mtl` returns the bytes of a referenced material library (or `None`).
pub(crate) fn parse(obj: &[u8], mtl: impl Fn(&Path) -> Option<Vec<u8>>) -> Result<RawMesh, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, materials) = tobj::load_obj_buf(&mut BufReader::new(obj), &opts, |p| match mtl(p) {
        Some(bytes) => tobj::load_mtl_buf(&mut BufReader::new(bytes.as_slice())),
        None => Err(tobj::LoadError::OpenFileFailed),
    })
    .map_err(|e| e.to_string())?;
    let materials = materials.unwrap_or_default();
    let mut out = RawMesh {
        colors: vec![[170, 170, 170]],
        ..RawMesh::default()
    };
    for m in &materials {
        let d = m.diffuse.unwrap_or([0.67, 0.67, 0.67]);
        let s = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        out.colors.push([s(d[0]), s(d[1]), s(d[2])]);
    }
    for model in &models {
        let mesh = &model.mesh;
        let base = out.vertices.len() as u32;
        let n = (mesh.positions.len() / 3) as u32;
        for p in mesh.positions.chunks_exact(3) {
            if !p.iter().all(|v| v.is_finite()) {
                return Err("non-finite vertex".into());
            }
            out.vertices.push([p[0], p[1], p[2]]);
        }
        let mat = mesh
            .material_id
            .map(|i| (i + 1).min(out.colors.len() - 1) as u16)
            .unwrap_or(0);
        for t in mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err("face index out of range".into());
            }
            out.triangles.push(([base + t[0], base + t[1], base + t[2]], mat));
        }
    }
    if out.triangles.is_empty() {
        return Err("no faces".into());
    }
    Ok(out)
}
