//! `scene_to_glb` → `load_gltf_slice` round trip on a procedural house, and the GLB container.

use super::*;
use crate::procgen::{generate_scene, Preset};
use crate::scene::Scene;
use std::collections::HashMap;
use th_types::ObjectClass;

type Key = [[u32; 3]; 3];

fn key(s: &Scene, t: &crate::mesh::Tri) -> Key {
    let mut k = t
        .idx
        .map(|i| s.mesh.vertices[i as usize].map(|c| (c + 0.0).to_bits()));
    k.sort_unstable();
    k
}

fn inst_class(s: &Scene, id: u16) -> ObjectClass {
    s.instance(id).map_or(ObjectClass::None, |i| i.class)
}

#[test]
fn procedural_house_round_trips_through_glb() {
    let orig = generate_scene(Preset::Hm3dV2, 3).expect("procgen");
    let glb = scene_to_glb(&orig);
    let m = CategoryMapping::builtin().expect("builtin");
    let back = load_gltf_slice(&glb, None, "rt", &m, &LoadOptions::default()).expect("loads back");

    // Faces: the original's unique faces (procedural boxes touching face to face double some).
    let mut faces: HashMap<Key, usize> = HashMap::new();
    for (k, t) in orig.mesh.triangles.iter().enumerate() {
        faces.entry(key(&orig, t)).or_insert(k);
    }
    eprintln!(
        "{} triangles, {} unique, {} loaded",
        orig.mesh.triangles.len(),
        faces.len(),
        back.mesh.triangles.len()
    );
    assert_eq!(back.mesh.triangles.len(), faces.len());
    for t in &back.mesh.triangles {
        let o = &orig.mesh.triangles[*faces.get(&key(&back, t)).expect("same positions")];
        assert_eq!(t.class, o.class, "triangle class");
        let (oc, bc) = (inst_class(&orig, o.instance), inst_class(&back, t.instance));
        if nodes::is_structure(oc) {
            // Structure classes make no instance on loading (procedural steps do have one).
            assert_eq!((t.instance, o.class), (0, oc as u8));
        } else {
            assert_eq!(bc, oc, "instance class");
        }
        let (a, b) = (
            back.mesh.materials[t.material as usize].albedo,
            orig.mesh.materials[o.material as usize].albedo,
        );
        assert!(a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 1), "{a:?} vs {b:?}");
    }
    // Instances: same classes and boxes (ids may be renumbered).
    let mut left: Vec<&crate::scene::Instance> = back.instances.iter().collect();
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-4);
    let objects: Vec<_> = orig
        .instances
        .iter()
        .filter(|i| !nodes::is_structure(i.class))
        .collect();
    for i in &objects {
        let k = left
            .iter()
            .position(|j| j.class == i.class && close(j.min, i.min) && close(j.max, i.max))
            .unwrap_or_else(|| panic!("no loaded instance like {i:?}"));
        left.swap_remove(k);
    }
    assert!(left.is_empty(), "extra instances {left:?}");
    assert!(objects.len() > 10);
    assert!(back
        .bounds_min
        .iter()
        .zip(orig.bounds_min)
        .all(|(a, b)| (a - b).abs() <= 0.5));
}

#[test]
fn glb_container_and_names() {
    let orig = generate_scene(Preset::Hm3dV2, 3).expect("procgen");
    let glb = scene_to_glb(&orig);
    let u32_at = |o: usize| u32::from_le_bytes([glb[o], glb[o + 1], glb[o + 2], glb[o + 3]]) as usize;
    assert_eq!(&glb[..4], b"glTF");
    assert_eq!((u32_at(4), u32_at(8)), (2, glb.len()));
    let jl = u32_at(12);
    assert_eq!((jl % 4, &glb[16..20]), (0, &b"JSON"[..]));
    let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + jl]).expect("json chunk");
    let bl = u32_at(20 + jl);
    assert_eq!(
        (bl % 4, &glb[24 + jl..28 + jl], 28 + jl + bl),
        (0, &b"BIN\0"[..], glb.len())
    );
    assert_eq!(json["asset"]["generator"], "trihelper");
    assert_eq!(
        json["materials"].as_array().map(Vec::len),
        Some(orig.mesh.materials.len())
    );
    let names: Vec<&str> = json["nodes"]
        .as_array()
        .expect("nodes")
        .iter()
        .filter_map(|n| n["name"].as_str())
        .collect();
    for s in ["wall", "floor", "ceiling", "door_frame"] {
        assert!(names.contains(&s), "{s} in {names:?}");
    }
    for i in &orig.instances {
        let n = format!("{}_{}", i.class.name(), i.id);
        assert!(names.contains(&n.as_str()), "{n}");
    }
    // Through a file.
    let path = std::env::temp_dir().join(format!("th-world-rt-{}.glb", std::process::id()));
    write_glb(&path, &orig).expect("write");
    let m = CategoryMapping::builtin().expect("builtin");
    let back = load_gltf(&path, &m, &LoadOptions::default()).expect("load file");
    assert_eq!(back.name, format!("th-world-rt-{}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    assert!(write_glb(std::path::Path::new("/nonexistent/dir/x.glb"), &orig).is_err());
}
