//! Asset loader tests on hand-made files (no downloads), plus the Sweet Home 3D catalog when installed.

use super::*;
use crate::render::{CameraPose, Frame, RenderOptions, Renderer};
use std::path::{Path, PathBuf};
use th_types::{CameraIntrinsics, ObjectClass};

const MAPPING: &str = r#"
[[rule]]
pattern = "chair*"
class = "chair"
[[rule]]
pattern = "sofa"
class = "sofa"
"#;

#[test]
fn mapping_parses_and_matches() {
    let m = CategoryMapping::from_toml_str(MAPPING).expect("valid mapping");
    assert_eq!(m.classify("Chair_01"), Some(ObjectClass::Chair));
    assert_eq!(m.classify("armchair"), None, "glob is anchored");
    assert_eq!(
        m.classify("big_SOFA.003"),
        Some(ObjectClass::Sofa),
        "a plain pattern matches a whole word"
    );
    assert_eq!(m.classify("table"), None);
    assert_eq!(m.classify("sofabed"), None, "not a substring");
    assert!(mapping::pattern_matches("a?c*", "abcdef"));
    assert!(!mapping::pattern_matches("a?c", "abcd"));
}

#[test]
fn malformed_mappings_are_typed_errors() {
    for bad in [
        "[[rule]]\npattern = \"x\"\nclass = \"spaceship\"",
        "[[rule]]\npattern = \"x\"\nclass = \"chair\"\ncolour = 1",
        "[[rule]]\npattern = \"\"\nclass = \"chair\"",
        "[[rule]\npattern = ",
        "[[rule]]\nclass = \"chair\"",
    ] {
        let e = CategoryMapping::from_toml_str(bad).expect_err(bad);
        assert!(matches!(e, AssetError::Mapping { .. }), "{bad}: {e}");
    }
}

#[test]
fn furniture_names_map_to_classes() {
    for (name, want) in [
        ("Chair", Some(ObjectClass::Chair)),
        ("Armchair", Some(ObjectClass::Armchair)),
        ("Wheelchair", None),
        ("Toilets unit", Some(ObjectClass::Toilet)),
        ("Toilet paper dispenser", None),
        ("Wall flat TV", Some(ObjectClass::Tv)),
        ("TV stand", None),
        ("Corner sofa", Some(ObjectClass::Sofa)),
        ("Futon couch", Some(ObjectClass::Sofa)),
        ("Bed", Some(ObjectClass::Bed)),
        ("Bedside table", Some(ObjectClass::Table)),
        ("Spider plant", Some(ObjectClass::PottedPlant)),
        ("Plant box", None),
        ("Stapler", None),
    ] {
        assert_eq!(default_furniture_class(name), want, "{name}");
    }
}

/// Padded standard base64, as glTF exporters write `data:` URIs.
pub(super) fn b64(bytes: &[u8]) -> String {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

/// A glTF with a 4 m × 4 m floor quad at glTF height `floor_y` and a node "Chair_01"
/// (translated by (1, 0, 2)) whose child holds one triangle.
pub(super) fn gltf_json(floor_y: f32) -> String {
    let mut buf = Vec::new();
    for v in [
        [0.0f32, 0.0, 0.0],
        [4.0, 0.0, 0.0],
        [4.0, 0.0, 4.0],
        [0.0, 0.0, 4.0],
    ] {
        v.iter().for_each(|c| buf.extend_from_slice(&c.to_le_bytes()));
    }
    for v in [[0.0f32, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        v.iter().for_each(|c| buf.extend_from_slice(&c.to_le_bytes()));
    }
    for i in [0u16, 2, 1, 0, 3, 2] {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 1]}}],
  "nodes": [
    {{"name": "floor", "mesh": 0, "translation": [0, {floor_y}, 0]}},
    {{"name": "Chair_01", "translation": [1, 0, 2], "children": [2]}},
    {{"name": "seat", "mesh": 1}}
  ],
  "meshes": [
    {{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 2, "material": 0}}]}},
    {{"primitives": [{{"attributes": {{"POSITION": 1}}}}]}}
  ],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 0.1, 1.0]}}}}],
  "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{data}"}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 36}},
    {{"buffer": 0, "byteOffset": 84, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [4, 0, 4]}},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [0.5, 1, 0]}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
}}"#,
        len = buf.len(),
        data = b64(&buf)
    )
}

#[test]
fn gltf_scene_loads_with_transforms_instances_and_z_up() {
    let mapping = CategoryMapping::from_toml_str(MAPPING).expect("mapping");
    let scene = load_gltf_slice(
        gltf_json(0.0).as_bytes(),
        None,
        "test",
        &mapping,
        &LoadOptions::default(),
    )
    .expect("loads");
    assert_eq!(scene.mesh.triangles.len(), 3);
    assert_eq!(scene.instances.len(), 1);
    let chair = &scene.instances[0];
    assert_eq!((chair.id, chair.class), (1, ObjectClass::Chair));
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(
        close(chair.min, [1.0, -2.0, 0.0]) && close(chair.max, [1.5, -2.0, 1.0]),
        "{chair:?}"
    );
    assert!(has_floor(&scene.mesh));
    assert!((scene.bounds_min[1] + 4.0).abs() < 1e-5 && (scene.bounds_max[0] - 4.0).abs() < 1e-5);
    // The floor is unmapped structure; the seat belongs to the chair node.
    let labels: Vec<(u16, u8)> = scene
        .mesh
        .triangles
        .iter()
        .map(|t| (t.instance, t.class))
        .collect();
    assert_eq!(labels, vec![(0, 0), (0, 0), (1, ObjectClass::Chair as u8)]);
    // Rendered, the chair's triangle is where the transforms put it.
    let opts = RenderOptions {
        cull_back_faces: false,
        ..RenderOptions::default()
    };
    let mut r = Renderer::with_options(&scene.mesh, opts);
    let intr = CameraIntrinsics {
        width: 64,
        height: 48,
        ..CameraIntrinsics::default()
    };
    let mut f = Frame::new(&intr);
    let cam = CameraPose {
        position: [1.2, 0.0, 0.5],
        yaw: -std::f32::consts::FRAC_PI_2,
        tilt_deg: 0.0,
    };
    r.render(&cam, &intr, f.output()).expect("render");
    let c = f.idx(32, 24);
    assert_eq!((f.instance[c], f.class[c]), (1, ObjectClass::Chair as u8));
    assert!((f.depth[c] - 2.0).abs() < 0.05, "{}", f.depth[c]);
}

#[test]
fn gltf_without_floor_or_malformed_is_an_error() {
    let mapping = CategoryMapping::from_toml_str(MAPPING).expect("mapping");
    let (y, z) = (
        LoadOptions::default(),
        LoadOptions {
            up: UpAxis::Z,
            ..LoadOptions::default()
        },
    );
    // A floor at any height is fine; read as z-up the y-up floor stands on its side.
    let raised =
        load_gltf_slice(gltf_json(1.0).as_bytes(), None, "raised", &mapping, &y).expect("raised floor");
    assert!(!has_floor(&raised.mesh) && raised.mesh.vertices.iter().any(|v| v[2] == 1.0));
    let e = load_gltf_slice(gltf_json(0.0).as_bytes(), None, "sideways", &mapping, &z).expect_err("no floor");
    assert!(matches!(e, AssetError::NoFloor { .. }), "{e}");
    assert!(
        e.to_string().contains("scene_up") && e.to_string().contains("scene_scale = 0.001"),
        "{e}"
    );
    let e = load_gltf_slice(b"{ not json", None, "junk", &mapping, &y).expect_err("junk");
    assert!(matches!(e, AssetError::Gltf { .. }), "{e}");
    let e = load_gltf(Path::new("/nonexistent/x.gltf"), &mapping, &y).expect_err("missing file");
    assert!(matches!(e, AssetError::Io { .. }), "{e}");
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th-world-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn obj_folder_loads_into_unit_boxes_and_places_into_an_aabb() {
    let dir = temp_dir("obj");
    let cube = "mtllib c.mtl\nv 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nv 0 0 3\nv 2 0 3\nv 2 1 3\nv 0 1 3\n\
                usemtl red\nf 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";
    std::fs::write(dir.join("office_chair.obj"), cube).expect("write");
    std::fs::write(dir.join("c.mtl"), "newmtl red\nKd 1 0 0\n").expect("write");
    std::fs::write(dir.join("mystery.obj"), cube).expect("write");
    let cat = FurnitureCatalog::load_dir(&dir).expect("loads");
    assert_eq!(cat.len(), 1);
    let chair = &cat.get(ObjectClass::Chair)[0];
    assert_eq!(chair.triangles.len(), 12);
    // OBJ y-up (2 × 1 × 3) → z-up: width 2, depth 3, height 1.
    assert_eq!(chair.size_m, [2.0, 3.0, 1.0]);
    assert!(chair
        .vertices
        .iter()
        .all(|v| v.iter().all(|c| (0.0..=1.0).contains(c))));
    assert!(chair.colors.contains(&[255, 0, 0]));
    let mut mesh = crate::mesh::SceneMesh::default();
    chair.place(&mut mesh, [1.0, 2.0, 0.0], [1.5, 2.4, 0.9], 7, 0.2);
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), v| {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
            (lo, hi)
        });
    assert_eq!((lo, hi), ([1.0, 2.0, 0.0], [1.5, 2.4, 0.9]));
    assert!(mesh
        .triangles
        .iter()
        .all(|t| t.instance == 7 && t.class == ObjectClass::Chair as u8));
    std::fs::write(dir.join("broken_chair.obj"), "v 0 0 0\nf 1 2 9\n").expect("write");
    let e = FurnitureCatalog::load_dir(&dir).expect_err("broken obj");
    assert!(matches!(e, AssetError::Obj { .. }), "{e}");
    assert!(matches!(
        FurnitureCatalog::load_dir(&dir.join("nope")),
        Err(AssetError::Io { .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn properties_parse_items_and_escapes() {
    let p = "# c\nid=x\nname#1=Caf\\u00e9 chair\nmodel#1=/a/b.obj\nwidth#1=40\nname#2=Long \\\n  name\n";
    let items = sh3d::parse_properties(p);
    assert_eq!(items[&1]["name"], "Café chair");
    assert_eq!(items[&1]["model"], "/a/b.obj");
    assert_eq!(items[&2]["name"], "Long name");
    assert!(FurnitureCatalog::load_sweethome3d(&temp_dir("empty")).is_err());
}

#[test]
fn sweethome3d_catalog_has_the_goal_categories() {
    let dir = Path::new(DEFAULT_SH3D_DIR);
    if !th_extras::need(th_extras::FURNITURE, dir.is_dir(), th_extras::test_name!()) {
        return;
    }
    let cat = FurnitureCatalog::load_sweethome3d(dir).expect("catalog loads");
    for class in [
        ObjectClass::Chair,
        ObjectClass::Bed,
        ObjectClass::Toilet,
        ObjectClass::Sofa,
        ObjectClass::PottedPlant,
        ObjectClass::Tv,
    ] {
        let list = cat.get(class);
        eprintln!(
            "{class:?}: {:?}",
            list.iter()
                .map(|m| (&m.name, m.triangles.len()))
                .collect::<Vec<_>>()
        );
        assert!(!list.is_empty(), "no {class:?} in the catalog");
        for m in list {
            assert!(
                m.size_m.iter().all(|s| *s > 0.01 && *s <= 3.5),
                "{} size {:?}",
                m.name,
                m.size_m
            );
        }
    }
}
