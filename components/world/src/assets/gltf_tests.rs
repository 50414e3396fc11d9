//! glTF loader tests on small scenes built here: options, mapping words and ignores, structure,
//! node listing, and robustness against malformed input.

use super::tests::gltf_json;
use super::*;
use serde_json::{json, Value};
use th_types::ObjectClass;

/// A tiny glTF writer for tests: GLB with one buffer, y-up like any glTF.
#[derive(Default)]
pub(super) struct G {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    pub nodes: Vec<Value>,
    pub materials: Vec<Value>,
    pub extra: serde_json::Map<String, Value>,
}

impl G {
    fn view(&mut self, bytes: &[u8]) -> usize {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len()}));
        self.views.len() - 1
    }

    pub fn positions(&mut self, p: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = p.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes);
        self.accessors
            .push(json!({"bufferView": v, "componentType": 5126, "count": p.len(), "type": "VEC3"}));
        self.accessors.len() - 1
    }

    pub fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|c| c.to_le_bytes()).collect();
        let v = self.view(&bytes);
        self.accessors
            .push(json!({"bufferView": v, "componentType": 5125, "count": i.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    pub fn mesh(&mut self, primitives: Value) -> usize {
        self.meshes.push(json!({ "primitives": primitives }));
        self.meshes.len() - 1
    }

    /// A mesh of one indexed triangle-list primitive.
    pub fn tri_mesh(&mut self, p: &[[f32; 3]], i: &[u32], material: Option<usize>) -> usize {
        let (pa, ia) = (self.positions(p), self.indices(i));
        let mut prim = json!({"attributes": {"POSITION": pa}, "indices": ia});
        if let Some(m) = material {
            prim["material"] = json!(m);
        }
        self.mesh(json!([prim]))
    }

    /// A box `[lo, hi]` (glTF frame) as a mesh.
    pub fn box_mesh(&mut self, lo: [f32; 3], hi: [f32; 3]) -> usize {
        let p: Vec<[f32; 3]> = (0..8)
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
        let i: Vec<u32> = f
            .iter()
            .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
            .collect();
        self.tri_mesh(&p, &i, None)
    }

    /// A `size` × `size` m floor quad at glTF height 0.
    pub fn floor_mesh(&mut self, size: f32) -> usize {
        let p = [
            [0.0, 0.0, 0.0],
            [size, 0.0, 0.0],
            [size, 0.0, size],
            [0.0, 0.0, size],
        ];
        self.tri_mesh(&p, &[0, 2, 1, 0, 3, 2], None)
    }

    pub fn node(&mut self, n: Value) -> usize {
        self.nodes.push(n);
        self.nodes.len() - 1
    }

    pub fn glb(&self, roots: &[usize]) -> Vec<u8> {
        let mut doc = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": roots}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "buffers": [{"byteLength": self.bin.len()}],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        if !self.materials.is_empty() {
            doc["materials"] = json!(self.materials);
        }
        for (k, v) in &self.extra {
            doc[k] = v.clone();
        }
        export::glb(&doc, &self.bin)
    }
}

fn load(bytes: &[u8], mapping: &CategoryMapping) -> Result<crate::scene::Scene, AssetError> {
    load_gltf_slice(bytes, None, "t", mapping, &LoadOptions::default())
}

fn builtin() -> CategoryMapping {
    CategoryMapping::builtin().expect("config/scene_mapping.toml parses")
}

/// A room: floor, a "Walls" group with an unnamed wall box, a door leaf (with a child) in the
/// doorway, its frame, a chair whose leg is named like it, a wardrobe with a "Door" part.
fn room() -> (Vec<u8>, [usize; 4]) {
    let mut g = G::default();
    let floor = g.floor_mesh(4.0);
    let wall = g.box_mesh([0.0, 0.0, 0.0], [4.0, 2.5, 0.1]);
    let leaf = g.box_mesh([1.0, 0.0, 0.0], [1.9, 2.0, 0.05]);
    let small = g.box_mesh([0.0, 0.0, 0.0], [0.4, 0.4, 0.4]);
    let n_floor = g.node(json!({"name": "Floor", "mesh": floor}));
    let n_wall_box = g.node(json!({"mesh": wall}));
    let n_walls = g.node(json!({"name": "Walls", "children": [n_wall_box]}));
    let n_knob = g.node(json!({"name": "Knob", "mesh": small}));
    let n_door = g.node(json!({"name": "Door_01", "mesh": leaf, "children": [n_knob]}));
    let n_frame = g.node(json!({"name": "Door_Frame", "mesh": small, "translation": [1, 2, 0]}));
    let n_leg = g.node(json!({"name": "chair_leg", "mesh": small, "translation": [0.5, 0, 0]}));
    let n_chair =
        g.node(json!({"name": "OfficeChair", "mesh": small, "translation": [2, 0, 2], "children": [n_leg]}));
    let n_wdoor = g.node(json!({"name": "Door", "mesh": small, "translation": [3, 0, 3]}));
    let n_ward = g.node(json!({"name": "Wardrobe", "children": [n_wdoor]}));
    let roots = [n_floor, n_walls, n_door, n_frame, n_chair, n_ward];
    (g.glb(&roots), [n_door, n_frame, n_chair, n_ward])
}

#[test]
fn ignores_structure_and_objects_from_the_builtin_mapping() {
    let (bytes, _) = room();
    let s = load(&bytes, &builtin()).expect("loads");
    let got: Vec<(u16, ObjectClass)> = s.instances.iter().map(|i| (i.id, i.class)).collect();
    assert_eq!(
        got,
        [(1, ObjectClass::Chair), (2, ObjectClass::Cabinet)],
        "structure makes no instance"
    );
    let count = |c: ObjectClass, id: u16| {
        s.mesh
            .triangles
            .iter()
            .filter(|t| t.class == c as u8 && t.instance == id)
            .count()
    };
    assert_eq!(count(ObjectClass::Floor, 0), 2);
    assert_eq!(
        count(ObjectClass::Wall, 0),
        12,
        "the unnamed box inherits the Walls group"
    );
    assert_eq!(count(ObjectClass::DoorFrame, 0), 12);
    assert_eq!(count(ObjectClass::Chair, 1), 24, "the leg is part of the chair");
    assert_eq!(count(ObjectClass::Cabinet, 2), 12, "the wardrobe keeps its door");
    assert_eq!(
        s.mesh.triangles.len(),
        2 + 12 + 12 + 24 + 12,
        "door leaf and knob left out"
    );
    let chair = &s.instances[0];
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(
        close(chair.min, [2.0, -2.4, 0.0]) && close(chair.max, [2.9, -2.0, 0.4]),
        "{chair:?}"
    );
}

#[test]
fn list_nodes_reports_every_node_with_its_verdict() {
    let (bytes, _) = room();
    let r = list_nodes(&bytes, None, "room", &builtin()).expect("lists");
    let rows: Vec<(&str, usize, String, Option<&str>)> = r
        .iter()
        .map(|n| {
            (
                n.path.as_str(),
                n.triangles,
                n.verdict.to_string(),
                n.rule.as_deref(),
            )
        })
        .collect();
    use NodeVerdict as V;
    assert_eq!(r[0].verdict, V::Structure(ObjectClass::Floor));
    assert_eq!(r[2].verdict, V::Inherited(ObjectClass::Wall));
    assert_eq!(r[4].verdict, V::Ignored);
    assert_eq!(r[7].verdict, V::Inherited(ObjectClass::Chair));
    assert_eq!(r[8].verdict, V::Object(ObjectClass::Cabinet));
    assert_eq!(
        rows,
        [
            ("Floor", 2, "structure".into(), Some("floor")),
            ("Walls", 0, "structure".into(), Some("walls")),
            ("Walls/#1", 12, "part".into(), Some("walls")),
            ("Door_01", 12, "ignored".into(), Some("door")),
            ("Door_01/Knob", 12, "ignored".into(), Some("door")),
            ("Door_Frame", 12, "structure".into(), Some("door frame")),
            ("OfficeChair", 12, "object".into(), Some("chair")),
            ("OfficeChair/chair_leg", 12, "part".into(), Some("chair")),
            ("Wardrobe", 0, "object".into(), Some("wardrobe")),
            ("Wardrobe/Door", 12, "part".into(), Some("wardrobe")),
        ]
    );
    let mut g = G::default();
    let m = g.floor_mesh(2.0);
    let n = g.node(json!({"name": "Thing", "mesh": m}));
    let r = list_nodes(&g.glb(&[n]), None, "x", &builtin()).expect("lists");
    assert_eq!(
        (r[0].verdict, r[0].rule.as_deref(), r[0].verdict.class()),
        (V::Unmapped, None, None)
    );
}

#[test]
fn scale_and_up_axis_options() {
    let mut g = G::default();
    let f = g.floor_mesh(4000.0); // millimetres
    let n = g.node(json!({"name": "floor", "mesh": f}));
    let mm = g.glb(&[n]);
    let m = builtin();
    let e = load(&mm, &m).expect_err("4 km wide");
    assert!(
        matches!(e, AssetError::Extent { .. }) && e.to_string().contains("scene_scale"),
        "{e}"
    );
    let opts = LoadOptions {
        scale: 0.001,
        ..LoadOptions::default()
    };
    let s = load_gltf_slice(&mm, None, "mm", &m, &opts).expect("millimetres");
    assert!((s.bounds_max[0] - 4.0).abs() < 1e-4 && (s.bounds_min[1] + 4.0).abs() < 1e-4);
    for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let o = LoadOptions { scale: bad, ..opts };
        let e = load_gltf_slice(&mm, None, "mm", &m, &o).expect_err("bad scale");
        assert!(matches!(e, AssetError::Options { .. }), "{e}");
    }
    // A z-up file: the floor lies in the file's xy plane at z = 2.
    let mut g = G::default();
    let p = [[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [3.0, 3.0, 2.0], [0.0, 3.0, 2.0]];
    let f = g.tri_mesh(&p, &[0, 1, 2, 0, 2, 3], None);
    let n = g.node(json!({"name": "floor", "mesh": f}));
    let zup = g.glb(&[n]);
    let e = load(&zup, &m).expect_err("read as y-up the floor is a wall");
    assert!(matches!(e, AssetError::NoFloor { .. }), "{e}");
    let o = LoadOptions {
        up: UpAxis::Z,
        scale: 1.0,
    };
    let s = load_gltf_slice(&zup, None, "z", &m, &o).expect("z-up");
    assert!(s.mesh.vertices.iter().all(|v| v[2] == 2.0) && s.bounds_max == [3.0, 3.0]);
    assert_eq!(serde_json::to_string(&UpAxis::Z).expect("json"), "\"z\"");
    assert_eq!(serde_json::from_str::<UpAxis>("\"y\"").expect("json"), UpAxis::Y);
    // Under a metre across: also implausible.
    let mut g = G::default();
    let f = g.floor_mesh(0.9);
    let n = g.node(json!({"name": "floor", "mesh": f}));
    assert!(matches!(load(&g.glb(&[n]), &m), Err(AssetError::Extent { .. })));
}

#[test]
fn degenerate_and_doubled_faces_and_bad_materials() {
    let mut g = G::default();
    let p = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 0.0, 2.0],
        [0.0, 0.0, 2.0],
        [1.0, 0.0, 1.0],
        [0.0, 0.0, 0.0], // a second copy of vertex 0
    ];
    // Two floor triangles; the first again with other vertices and reversed winding; a triangle
    // with a repeated corner; a collinear one.
    let idx = [0, 2, 1, 0, 3, 2, 5, 1, 2, 0, 0, 3, 0, 4, 2];
    let f = g.tri_mesh(&p, &idx, Some(7)); // material 7 does not exist
    g.materials
        .push(json!({"pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.0, 0.0, 1.0]}}));
    let n = g.node(json!({"name": "floor", "mesh": f}));
    let s = load(&g.glb(&[n]), &builtin()).expect("loads");
    assert_eq!(s.mesh.triangles.len(), 2);
    assert!(s.mesh.triangles.iter().all(|t| t.material == 0));
    assert_eq!(s.mesh.materials[0].albedo, [160, 160, 160]);
    assert_eq!(s.mesh.materials[1].albedo, [255, 0, 0]);
}

#[test]
fn thousands_of_small_mapped_parts_make_thousands_of_instances() {
    let mut g = G::default();
    let f = g.floor_mesh(60.0);
    let b = g.box_mesh([0.0, 0.0, 0.0], [0.5, 0.8, 0.5]);
    let mut roots = vec![g.node(json!({"name": "floor", "mesh": f}))];
    for i in 0..3000 {
        let t = [(i % 60) as f32, 0.0, (i / 60) as f32];
        roots.push(g.node(json!({"name": format!("Chair.{i:04}"), "mesh": b, "translation": t})));
    }
    let s = load(&g.glb(&roots), &builtin()).expect("loads");
    assert_eq!(s.instances.len(), 3000);
    assert!(s
        .instances
        .iter()
        .enumerate()
        .all(|(k, i)| i.id as usize == k + 1 && i.class == ObjectClass::Chair));
    assert_eq!(s.mesh.triangles.len(), 2 + 3000 * 12);
}

#[test]
fn non_triangle_primitives_are_skipped_and_strips_fans_read() {
    let mut g = G::default();
    let f = g.floor_mesh(4.0);
    let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let pa = g.positions(&p);
    let m = g.mesh(json!([
        {"attributes": {"POSITION": pa}, "mode": 0},
        {"attributes": {"POSITION": pa}, "mode": 1},
        {"attributes": {"POSITION": pa}, "mode": 3},
        {"attributes": {"POSITION": pa}, "mode": 5},
        {"attributes": {"POSITION": pa}, "mode": 6},
        {"attributes": {"NORMAL": pa}}
    ]));
    let a = g.node(json!({"name": "floor", "mesh": f}));
    let b = g.node(json!({"name": "Thing", "mesh": m, "translation": [1, 0, 1]}));
    let s = load(&g.glb(&[a, b]), &builtin()).expect("loads");
    // Strip 0-1-2, 2-1-3; fan 0-1-2 (a doubled face of the strip's first), 0-2-3.
    assert_eq!(
        s.mesh.triangles.len(),
        2 + 2 + 2 - 1,
        "the fan's first face doubles the strip's"
    );
}

#[test]
fn unknown_required_extensions_are_named() {
    let mut g = G::default();
    let f = g.floor_mesh(4.0);
    let n = g.node(json!({"name": "floor", "mesh": f}));
    g.extra.insert(
        "extensionsRequired".into(),
        json!(["KHR_materials_unlit", "KHR_draco_mesh_compression"]),
    );
    g.extra.insert(
        "extensionsUsed".into(),
        json!(["KHR_materials_unlit", "KHR_draco_mesh_compression"]),
    );
    let e = load(&g.glb(&[n]), &builtin()).expect_err("draco");
    assert!(
        matches!(&e, AssetError::Extension { extension, .. } if extension == "KHR_draco_mesh_compression"),
        "{e}"
    );
    assert!(e.to_string().contains("KHR_draco_mesh_compression"), "{e}");
    g.extra.insert(
        "extensionsRequired".into(),
        json!(["KHR_materials_unlit", "KHR_texture_transform"]),
    );
    load(&g.glb(&[n]), &builtin()).expect("appearance-only extensions are harmless");
}

#[test]
fn cycles_shared_and_deep_hierarchies_are_errors() {
    let mut g = G::default();
    let f = g.floor_mesh(4.0);
    g.node(json!({"name": "floor", "mesh": f, "children": [1]}));
    g.node(json!({"name": "a", "children": [0]}));
    let e = load(&g.glb(&[0]), &builtin()).expect_err("cycle");
    assert!(
        matches!(e, AssetError::Gltf { .. }) && e.to_string().contains("cycle"),
        "{e}"
    );
    g.nodes[1] = json!({"name": "a", "children": [2, 2]});
    g.node(json!({"name": "b"}));
    assert!(load(&g.glb(&[0]), &builtin()).is_err(), "a node with two parents");
    let mut g = G::default();
    let f = g.floor_mesh(4.0);
    for i in 0..100 {
        g.node(json!({"name": format!("n{i}"), "mesh": f, "children": [i + 1]}));
    }
    g.node(json!({"name": "leaf"}));
    let e = load(&g.glb(&[0]), &builtin()).expect_err("deep");
    assert!(e.to_string().contains("deeper than 64"), "{e}");
}

/// Tampered variants of a valid scene: each loads or fails with an error, never panics.
#[test]
fn malformed_files_are_errors_not_panics() {
    let m = builtin();
    let json = gltf_json(0.0);
    let edits: &[(&str, &str)] = &[
        ("\"indices\": 2", "\"indices\": 9"),
        ("\"indices\": 2", "\"indices\": 0"),
        ("\"mesh\": 0", "\"mesh\": 5"),
        ("\"children\": [2]", "\"children\": [7]"),
        ("\"count\": 4", "\"count\": 4000000000000"),
        ("\"count\": 4", "\"count\": 0"),
        ("\"count\": 6", "\"count\": 9"),
        ("\"componentType\": 5123", "\"componentType\": 5126"),
        (
            "\"componentType\": 5126, \"count\": 4",
            "\"componentType\": 5121, \"count\": 4",
        ),
        ("\"type\": \"VEC3\"", "\"type\": \"VEC2\""),
        ("\"byteOffset\": 84", "\"byteOffset\": 4294967295"),
        ("\"bufferView\": 0", "\"bufferView\": 99"),
        ("\"scene\": 0", "\"scene\": 3"),
        ("\"nodes\": [0, 1]", "\"nodes\": [0, 1, 1]"),
        ("\"byteLength\": 48}", "\"byteLength\": 48, \"byteStride\": 4}"),
    ];
    for (from, to) in edits {
        assert!(json.contains(from), "{from}");
        let r = load(json.replacen(from, to, 1).as_bytes(), &m);
        assert!(
            matches!(r, Err(AssetError::Gltf { .. })),
            "{to}: {:?}",
            r.map(|s| s.mesh.triangles.len())
        );
    }
    let r = load(
        json.replacen("\"material\": 0", "\"material\": 65536", 1)
            .as_bytes(),
        &m,
    );
    assert_eq!(
        r.expect("a missing material is the default").mesh.triangles[0].material,
        0
    );
    let e = load(
        json.replacen("\"indices\": 2", "\"indices\": 0", 1).as_bytes(),
        &m,
    )
    .expect_err("float indices");
    assert!(matches!(e, AssetError::Gltf { .. }), "{e}");
    // Truncated and bit-flipped GLBs.
    let mut g = G::default();
    let f = g.floor_mesh(4.0);
    let c = g.box_mesh([0.0; 3], [0.5; 3]);
    let a = g.node(json!({"name": "floor", "mesh": f}));
    let b = g.node(json!({"name": "chair", "mesh": c}));
    let glb = g.glb(&[a, b]);
    load(&glb, &m).expect("the original loads");
    for cut in (0..glb.len()).step_by(7) {
        let _ = load(&glb[..cut], &m);
        let _ = list_nodes(&glb[..cut], None, "cut", &m);
    }
    for k in (0..glb.len()).step_by(5) {
        let mut x = glb.clone();
        x[k] ^= 0xA5;
        let _ = load(&x, &m);
    }
}

#[test]
fn data_uri_base64_vectors_padding_and_whitespace() {
    use super::gltf_read::decode_base64;
    // RFC 4648 §10 test vectors, padded and unpadded.
    for (enc, dec) in [
        ("", ""),
        ("Zg==", "f"),
        ("Zm8=", "fo"),
        ("Zm9v", "foo"),
        ("Zm9vYg==", "foob"),
        ("Zm9vYmE=", "fooba"),
        ("Zm9vYmFy", "foobar"),
    ] {
        assert_eq!(decode_base64(enc).as_deref(), Some(dec.as_bytes()), "{enc}");
        let bare = enc.trim_end_matches('=');
        assert_eq!(decode_base64(bare).as_deref(), Some(dec.as_bytes()), "{bare}");
    }
    assert_eq!(decode_base64("aGVs\r\n bG8=\t").as_deref(), Some(&b"hello"[..]));
    assert_eq!(decode_base64("AAEC").as_deref(), Some(&[0u8, 1, 2][..]));
    // Non-zero bits after the last byte ("Zh" instead of "Zg") are accepted.
    assert_eq!(decode_base64("Zh").as_deref(), Some(&b"f"[..]));
    assert_eq!(decode_base64("-_-_").as_deref(), decode_base64("+/+/").as_deref());
    assert_eq!(decode_base64("a*b"), None);
    assert_eq!(decode_base64("Zg=a"), None);
}
