//! HM3D semantic annotation tests on hand-made files.
//!
//! The format follows habitat-sim (facebookresearch/habitat-sim, main as of 2026-05):
//! `src/esp/scene/HM3DSemanticScene.cpp` (`SemanticScene::loadHM3DHouse` checks the header
//! `HM3D Semantic Annotations`, `buildHM3DHouse` reads `id,HEXCOLOR,"name",region` with the colour
//! as hex RGB and maps colour → id and region); `src/esp/assets/GenericSemanticMeshData.cpp`
//! (`buildSemanticMeshData`: vertex colours are required, each vertex takes the object whose
//! colour it carries, other colours are "unknown"); `src/esp/assets/BaseMesh.cpp`
//! (`convertMeshColors`: with `convertToSRGB`, colours are turned from linear to sRGB bytes,
//! otherwise packed as they are) and `src/esp/assets/ResourceManager.cpp`
//! (`flattenImportedMeshAndBuildSemantic`: node transforms applied, `convertToSRGB` for every
//! file that is not a `.ply`).

use super::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use th_types::ObjectClass;

/// How the fixture stores COLOR_0.
#[derive(Clone, Copy, PartialEq)]
enum Fmt {
    F32Vec4,
    F32Vec3,
    U8Vec4,
    U16Vec3,
    /// The colours are the txt's bytes converted to linear, stored as float VEC4.
    LinearF32Vec4,
    Missing,
}

const FLOOR: [u8; 3] = [0x2A, 0x7F, 0x3C];
const CHAIR: [u8; 3] = [0xC8, 0x1E, 0x64];
const BED: [u8; 3] = [0x1F, 0x4B, 0xD2];
const ORNAMENT: [u8; 3] = [0x8C, 0x8C, 0x14];
const UNKNOWN: [u8; 3] = [0x01, 0x02, 0x03];

/// Objects listed out of id order; the tv has no triangles.
const TXT: &str = "HM3D Semantic Annotations\n\
7,C81E64,\"chair\",2\n\
3,1F4BD2,\"bed\",1\n\
1,2A7F3C,\"floor\",0\n\
\n\
4,8C8C14,\"ornament\",1\n\
9,0A0B0C,\"tv\",1\n";

/// One node: translation, positions (glTF frame), triangle indices, one colour for all vertices.
struct Part {
    translation: [f32; 3],
    positions: Vec<[f32; 3]>,
    indices: Vec<u32>,
    colour: [u8; 3],
}

fn part(positions: Vec<[f32; 3]>, indices: Vec<u32>, colour: [u8; 3]) -> Part {
    Part {
        translation: [0.0; 3],
        positions,
        indices,
        colour,
    }
}

fn box_part(lo: [f32; 3], hi: [f32; 3], colour: [u8; 3]) -> Part {
    let p = (0..8)
        .map(|i| [0, 1, 2].map(|a| if i >> a & 1 == 0 { lo[a] } else { hi[a] }))
        .collect();
    let f = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let i = f
        .iter()
        .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
        .collect();
    part(p, i, colour)
}

/// Floor quad 6 m × 6 m, chair box, an "ornament" triangle, a triangle of an unknown colour, and
/// a bed box in a translated node.
fn room() -> Vec<Part> {
    let floor = part(
        vec![[0.0, 0.0, 0.0], [6.0, 0.0, 0.0], [6.0, 0.0, 6.0], [0.0, 0.0, 6.0]],
        vec![0, 2, 1, 0, 3, 2],
        FLOOR,
    );
    let chair = box_part([1.0, 0.0, 1.0], [1.5, 1.0, 1.5], CHAIR);
    let ornament = part(
        vec![[2.0, 1.0, 5.0], [2.2, 1.0, 5.0], [2.0, 1.3, 5.0]],
        vec![0, 1, 2],
        ORNAMENT,
    );
    let unknown = part(
        vec![[4.0, 0.5, 4.0], [4.5, 0.5, 4.0], [4.0, 1.0, 4.0]],
        vec![0, 1, 2],
        UNKNOWN,
    );
    let mut bed = box_part([0.0, 0.0, 0.0], [2.0, 0.6, 2.0], BED);
    bed.translation = [3.0, 0.0, 2.0];
    vec![floor, chair, ornament, unknown, bed]
}

fn srgb_to_linear(s: f32) -> f32 {
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// The glTF document (without `buffers`) and its binary data.
fn document(parts: &[Part], fmt: Fmt) -> (Value, Vec<u8>) {
    let mut bin: Vec<u8> = Vec::new();
    let (mut views, mut accessors, mut meshes, mut nodes) = (vec![], vec![], vec![], vec![]);
    let mut add = |bin: &mut Vec<u8>, bytes: Vec<u8>, ct: u32, count: usize, ty: &str, norm: bool| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(&bytes);
        let mut a = json!({"bufferView": views.len() - 1, "componentType": ct, "count": count, "type": ty});
        if norm {
            a["normalized"] = json!(true);
        }
        accessors.push(a);
        accessors.len() - 1
    };
    for (n, p) in parts.iter().enumerate() {
        let f32s = |v: &[f32]| v.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<u8>>();
        let pos: Vec<f32> = p.positions.iter().flatten().copied().collect();
        let pa = add(&mut bin, f32s(&pos), 5126, p.positions.len(), "VEC3", false);
        let ia = add(
            &mut bin,
            p.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
            5125,
            p.indices.len(),
            "SCALAR",
            false,
        );
        let nv = p.positions.len();
        let c = p.colour;
        let unit = c.map(|b| f32::from(b) / 255.0);
        let colour = match fmt {
            Fmt::F32Vec4 => Some((
                f32s(&[unit[0], unit[1], unit[2], 1.0].repeat(nv)),
                5126,
                "VEC4",
                false,
            )),
            Fmt::LinearF32Vec4 => {
                let l = unit.map(srgb_to_linear);
                Some((f32s(&[l[0], l[1], l[2], 1.0].repeat(nv)), 5126, "VEC4", false))
            }
            Fmt::F32Vec3 => Some((f32s(&unit.repeat(nv)), 5126, "VEC3", false)),
            Fmt::U8Vec4 => Some(([c[0], c[1], c[2], 255].repeat(nv), 5121, "VEC4", true)),
            Fmt::U16Vec3 => {
                let v: Vec<u8> = c
                    .iter()
                    .flat_map(|&b| (u16::from(b) * 257).to_le_bytes())
                    .collect();
                Some((v.repeat(nv), 5123, "VEC3", true))
            }
            Fmt::Missing => None,
        };
        let mut attributes = json!({"POSITION": pa});
        if let Some((bytes, ct, ty, norm)) = colour {
            attributes["COLOR_0"] = json!(add(&mut bin, bytes, ct, nv, ty, norm));
        }
        meshes.push(json!({"primitives": [{"attributes": attributes, "indices": ia}]}));
        nodes.push(json!({"name": format!("part_{n}"), "mesh": n, "translation": p.translation}));
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": (0..parts.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "bufferViews": views,
        "accessors": accessors,
    });
    (doc, bin)
}

/// glTF JSON with the buffer as a `data:` URI.
fn gltf_json(parts: &[Part], fmt: Fmt) -> String {
    let (mut doc, bin) = document(parts, fmt);
    doc["buffers"] = json!([{
        "byteLength": bin.len(),
        "uri": format!("data:application/octet-stream;base64,{}", super::tests::b64(&bin)),
    }]);
    doc.to_string()
}

/// The same as a binary GLB.
fn glb(parts: &[Part], fmt: Fmt) -> Vec<u8> {
    let (mut doc, bin) = document(parts, fmt);
    doc["buffers"] = json!([{"byteLength": bin.len()}]);
    export::glb(&doc, &bin)
}

/// A fresh folder under the temp dir, unique to this process and test.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th_hm3d_{}_{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Writes `<dir>/SCN.semantic.glb` and `<dir>/SCN.semantic.txt`.
fn write_pair(dir: &Path, glb_bytes: &[u8], txt: &str) -> (PathBuf, PathBuf) {
    let (g, t) = (dir.join("SCN.semantic.glb"), dir.join("SCN.semantic.txt"));
    std::fs::write(&g, glb_bytes).expect("write glb");
    std::fs::write(&t, txt).expect("write txt");
    (g, t)
}

fn builtin() -> CategoryMapping {
    CategoryMapping::builtin().expect("config/scene_mapping.toml parses")
}

fn load(tag: &str, glb_bytes: &[u8], txt: &str) -> Result<(crate::scene::Scene, Hm3dStats), AssetError> {
    let dir = temp_dir(tag);
    let (g, t) = write_pair(&dir, glb_bytes, txt);
    let r = load_hm3d_semantic(&g, &t, &builtin(), &LoadOptions::default());
    let _ = std::fs::remove_dir_all(&dir);
    r
}

fn close(a: [f32; 3], b: [f32; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
}

/// The labelled room as every colour format must give it.
fn check_room(scene: &crate::scene::Scene, stats: &Hm3dStats, what: &str) {
    // 2 floor + 12 chair + 1 ornament + 1 unknown + 12 bed.
    assert_eq!(stats.triangles, 28, "{what}");
    assert_eq!(scene.mesh.triangles.len(), 28, "{what}");
    assert_eq!(stats.unmatched_triangles, 1, "{what}");
    assert_eq!(
        (stats.annotated, stats.objects, stats.instances),
        (5, 4, 2),
        "{what}"
    );
    // Ids follow the txt's ids (bed 3 before chair 7), not its line order; the tv has no triangles.
    assert_eq!(scene.instances.len(), 2, "{what}");
    let (bed, chair) = (&scene.instances[0], &scene.instances[1]);
    assert_eq!(
        (bed.id, bed.class, chair.id, chair.class),
        (1, ObjectClass::Bed, 2, ObjectClass::Chair),
        "{what}"
    );
    // glTF (x, y, z) → world (x, -z, y); the bed's node is translated by (3, 0, 2).
    assert!(
        close(chair.min, [1.0, -1.5, 0.0]) && close(chair.max, [1.5, -1.0, 1.0]),
        "{what}: {chair:?}"
    );
    assert!(
        close(bed.min, [3.0, -4.0, 0.0]) && close(bed.max, [5.0, -2.0, 0.6]),
        "{what}: {bed:?}"
    );
    let labels: Vec<(u16, u8)> = scene
        .mesh
        .triangles
        .iter()
        .map(|t| (t.instance, t.class))
        .collect();
    let mut want = vec![(0, ObjectClass::Floor as u8); 2];
    want.extend([(2, ObjectClass::Chair as u8); 12]);
    want.push((0, ObjectClass::None as u8)); // "ornament": no rule
    want.push((0, ObjectClass::None as u8)); // unknown colour
    want.extend([(1, ObjectClass::Bed as u8); 12]);
    assert_eq!(labels, want, "{what}");
    // One neutral grey material per class used, every triangle's index valid.
    assert_eq!(scene.mesh.materials.len(), 4, "{what}");
    assert!(scene
        .mesh
        .materials
        .iter()
        .all(|m| m.albedo[0] == m.albedo[1] && m.albedo[1] == m.albedo[2]));
    for t in &scene.mesh.triangles {
        let m = scene.mesh.materials[t.material as usize];
        let same = scene
            .mesh
            .triangles
            .iter()
            .filter(|u| u.class == t.class)
            .all(|u| u.material == t.material);
        assert!(same, "{what}: class {} has one material ({m:?})", t.class);
    }
    assert!(close(
        [scene.bounds_min[0], scene.bounds_min[1], 0.0],
        [0.0, -6.0, 0.0]
    ));
    assert!(close(
        [scene.bounds_max[0], scene.bounds_max[1], 0.0],
        [6.0, 0.0, 0.0]
    ));
    assert_eq!(scene.name, "SCN", "{what}");
}

#[test]
fn semantic_mesh_labels_instances_structure_and_unmatched() {
    let (scene, stats) = load("room", gltf_json(&room(), Fmt::F32Vec4).as_bytes(), TXT).expect("loads");
    check_room(&scene, &stats, "float VEC4");
    assert_eq!(stats.encoding, Hm3dColourEncoding::AsStored);
}

#[test]
fn colour_formats_float_normalized_and_linear() {
    for (fmt, what, enc) in [
        (Fmt::F32Vec4, "float VEC4", Hm3dColourEncoding::AsStored),
        (Fmt::F32Vec3, "float VEC3", Hm3dColourEncoding::AsStored),
        (Fmt::U8Vec4, "normalized u8 VEC4", Hm3dColourEncoding::AsStored),
        (Fmt::U16Vec3, "normalized u16 VEC3", Hm3dColourEncoding::AsStored),
        // habitat-sim's reading of glTF semantic meshes: linear colours, sRGB bytes in the txt.
        (
            Fmt::LinearF32Vec4,
            "linear float VEC4",
            Hm3dColourEncoding::LinearToSrgb,
        ),
    ] {
        let (scene, stats) = load("fmt", gltf_json(&room(), fmt).as_bytes(), TXT).expect(what);
        check_room(&scene, &stats, what);
        assert_eq!(stats.encoding, enc, "{what}");
    }
    // A binary GLB reads the same.
    let (scene, stats) = load("bin", &glb(&room(), Fmt::U8Vec4), TXT).expect("glb");
    check_room(&scene, &stats, "GLB u8");
}

#[test]
fn scale_and_up_axis_apply() {
    let dir = temp_dir("opts");
    let (g, t) = write_pair(&dir, gltf_json(&room(), Fmt::U8Vec4).as_bytes(), TXT);
    let opts = LoadOptions {
        scale: 2.0,
        up: UpAxis::Z,
    };
    let (scene, _) = load_hm3d_semantic(&g, &t, &builtin(), &opts).expect("loads");
    let chair = &scene.instances[1];
    assert!(
        close(chair.min, [2.0, 0.0, 2.0]) && close(chair.max, [3.0, 2.0, 3.0]),
        "{chair:?}"
    );
    let bad = LoadOptions {
        scale: 0.0,
        ..LoadOptions::default()
    };
    let e = load_hm3d_semantic(&g, &t, &builtin(), &bad).expect_err("scale 0");
    assert!(matches!(e, AssetError::Options { .. }), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn companions_next_to_basis_or_plain_glb() {
    let dir = temp_dir("companions");
    for f in [
        "AbC.basis.glb",
        "AbC.semantic.glb",
        "AbC.semantic.txt",
        "XyZ.glb",
        "XyZ.semantic.glb",
    ] {
        std::fs::write(dir.join(f), b"x").expect("write");
    }
    std::fs::write(dir.join("XyZ.semantic.txt"), b"x").expect("write");
    let want = |s: &str| {
        Some((
            dir.join(format!("{s}.semantic.glb")),
            dir.join(format!("{s}.semantic.txt")),
        ))
    };
    assert_eq!(hm3d_semantic_companions(&dir.join("AbC.basis.glb")), want("AbC"));
    assert_eq!(
        hm3d_semantic_companions(&dir.join("AbC.glb")),
        want("AbC"),
        "either naming"
    );
    assert_eq!(hm3d_semantic_companions(&dir.join("XyZ.glb")), want("XyZ"));
    assert_eq!(
        hm3d_semantic_companions(&dir.join("AbC.semantic.glb")),
        want("AbC")
    );
    std::fs::remove_file(dir.join("XyZ.semantic.txt")).expect("rm");
    assert_eq!(hm3d_semantic_companions(&dir.join("XyZ.glb")), None, "no txt");
    assert_eq!(hm3d_semantic_companions(&dir.join("Other.basis.glb")), None);
    assert_eq!(hm3d_semantic_companions(&dir.join("AbC.gltf")), None);
    assert_eq!(hm3d_semantic_companions(Path::new("")), None);
    assert_eq!(hm3d_semantic_companions(&dir.join(".glb")), None);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mesh_without_vertex_colours_is_not_semantic() {
    let e = load("nocolour", gltf_json(&room(), Fmt::Missing).as_bytes(), TXT).expect_err("no COLOR_0");
    assert!(matches!(e, AssetError::NotSemanticMesh { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("SCN.semantic.glb") && msg.contains("not an HM3D semantic mesh"),
        "{msg}"
    );
}

#[test]
fn malformed_or_unmatched_annotations_are_errors() {
    let bytes = gltf_json(&room(), Fmt::U8Vec4);
    let bad_line = "HM3D Semantic Annotations\n1,2A7F3C,\"floor\",0\n2,C81E64,chair\n";
    let e = load("badline", bytes.as_bytes(), bad_line).expect_err("malformed");
    assert!(matches!(e, AssetError::Hm3dAnnotation { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("SCN.semantic.txt") && msg.contains("line 3"),
        "{msg}"
    );
    for (txt, what) in [
        ("not a header\n1,2A7F3C,\"floor\",0\n", "header"),
        ("HM3D Semantic Annotations\n1,2A7F3Z,\"floor\",0\n", "colour"),
        ("HM3D Semantic Annotations\n1,2A7F3C,\"floor,0\n", "quote"),
    ] {
        let e = load("badtxt", bytes.as_bytes(), txt).expect_err(what);
        assert!(matches!(e, AssetError::Hm3dAnnotation { .. }), "{what}: {e}");
    }
    // Colours that no triangle carries.
    let other = "HM3D Semantic Annotations\n1,FFFFFE,\"floor\",0\n";
    let e = load("nomatch", bytes.as_bytes(), other).expect_err("no match");
    assert!(
        matches!(
            e,
            AssetError::NoSemanticMatch {
                colours: 5,
                annotated: 1,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("SCN.semantic.txt"), "{e}");
    let e = load("empty", bytes.as_bytes(), "HM3D Semantic Annotations\n").expect_err("no objects");
    assert!(matches!(e, AssetError::NoSemanticMatch { .. }), "{e}");
    // A txt that is not text.
    let dir = temp_dir("binary");
    let (g, t) = write_pair(&dir, bytes.as_bytes(), "");
    std::fs::write(&t, [0xFFu8, 0xFE, 0x00, 0x80]).expect("write");
    let e = load_hm3d_semantic(&g, &t, &builtin(), &LoadOptions::default()).expect_err("binary");
    assert!(matches!(e, AssetError::Hm3dAnnotation { .. }), "{e}");
    // Missing files.
    let e =
        load_hm3d_semantic(&g, &dir.join("none.txt"), &builtin(), &LoadOptions::default()).expect_err("txt");
    assert!(matches!(e, AssetError::Io { .. }), "{e}");
    std::fs::write(&t, TXT).expect("write");
    let e =
        load_hm3d_semantic(&dir.join("none.glb"), &t, &builtin(), &LoadOptions::default()).expect_err("glb");
    assert!(matches!(e, AssetError::Io { .. }), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_meshes_are_errors_not_panics() {
    let good = gltf_json(&room(), Fmt::U8Vec4);
    let mut cases: Vec<Vec<u8>> = vec![
        Vec::new(),
        b"glTF".to_vec(),
        b"{".to_vec(),
        good.as_bytes()[..good.len() / 2].to_vec(),
        glb(&room(), Fmt::U8Vec4)[..200].to_vec(),
    ];
    // COLOR_0 with fewer elements than positions, pointing nowhere, or of the wrong type.
    let (doc, _) = document(&room(), Fmt::U8Vec4);
    let colour_accessor = doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"]
        .as_u64()
        .expect("COLOR_0");
    for patch in [
        json!({"count": 1}),
        json!({"type": "VEC2"}),
        json!({"type": "SCALAR"}),
        json!({"componentType": 5125}),
        json!({"bufferView": 999}),
        json!({"count": 1_000_000_000u64}),
    ] {
        let mut v: Value = serde_json::from_str(&good).expect("json");
        for (k, x) in patch.as_object().expect("object") {
            v["accessors"][colour_accessor as usize][k] = x.clone();
        }
        cases.push(v.to_string().into_bytes());
    }
    let mut v: Value = serde_json::from_str(&good).expect("json");
    v["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(4242);
    cases.push(v.to_string().into_bytes());
    for (i, c) in cases.iter().enumerate() {
        let r = load("malformed", c, TXT);
        assert!(r.is_err(), "case {i} loads");
    }
    // Degenerate and doubled faces are dropped before labelling.
    let mut parts = room();
    parts.push(part(vec![[0.0, 1.0, 0.0]; 3], vec![0, 1, 2], CHAIR));
    parts.push(part(
        vec![[0.0, 0.0, 0.0], [6.0, 0.0, 6.0], [6.0, 0.0, 0.0]],
        vec![0, 1, 2],
        UNKNOWN,
    ));
    let (scene, stats) = load("dups", gltf_json(&parts, Fmt::U8Vec4).as_bytes(), TXT).expect("loads");
    check_room(&scene, &stats, "with degenerate and doubled faces");
}

/// HM3D's raw names for the six ObjectNav goal categories (habitat-lab's HM3D ObjectNav:
/// chair, bed, plant, toilet, tv_monitor, sofa) classify with the built-in mapping.
#[test]
fn builtin_mapping_classifies_hm3d_goal_names() {
    let m = builtin();
    for (name, want) in [
        ("chair", ObjectClass::Chair),
        ("office chair", ObjectClass::Chair),
        ("bed", ObjectClass::Bed),
        ("plant", ObjectClass::PottedPlant),
        ("potted plant", ObjectClass::PottedPlant),
        ("toilet", ObjectClass::Toilet),
        ("tv", ObjectClass::Tv),
        ("tv monitor", ObjectClass::Tv),
        ("tv_monitor", ObjectClass::Tv),
        ("television", ObjectClass::Tv),
        ("sofa", ObjectClass::Sofa),
        ("couch", ObjectClass::Sofa),
        ("floor", ObjectClass::Floor),
        ("wall", ObjectClass::Wall),
        ("ceiling", ObjectClass::Ceiling),
    ] {
        assert_eq!(m.classify(name), Some(want), "{name}");
    }
    for name in ["toilet paper", "tv stand", "bedside table", "chair rail"] {
        let c = m.classify(name);
        assert!(
            !matches!(
                c,
                Some(ObjectClass::Toilet | ObjectClass::Tv | ObjectClass::Bed | ObjectClass::Chair)
            ),
            "{name}: {c:?}"
        );
    }
}

#[test]
fn a_scene_with_hm3d_companions_takes_its_instances_from_the_annotation() {
    let dir = temp_dir("building");
    write_pair(&dir, gltf_json(&room(), Fmt::F32Vec4).as_bytes(), TXT);
    // The render mesh: the same room, but its node names say nothing (as in HM3D's basis.glb).
    let scene_file = dir.join("SCN.basis.glb");
    std::fs::write(&scene_file, glb(&room(), Fmt::F32Vec4)).expect("write basis.glb");
    let cfg = crate::config::WorldConfig {
        scene: scene_file.display().to_string(),
        // The fixture room has no ceiling.
        require_cover: false,
        floor_min_area_m2: 2.0,
        ..crate::config::WorldConfig::default()
    };
    let b = crate::scene_files::load_building(&scene_file, &builtin(), &cfg).expect("building");
    let classes: Vec<ObjectClass> = b.scenes[0].instances.iter().map(|i| i.class).collect();
    assert_eq!(
        classes,
        [ObjectClass::Bed, ObjectClass::Chair],
        "{:?}",
        b.scenes[0].instances
    );
    let _ = std::fs::remove_dir_all(&dir);
}
