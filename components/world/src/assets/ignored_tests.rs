//! `[[ignore]]` entries that remove all or most of a scene: the error and the warning name the
//! pattern, the node it matched and the triangles it removed, and point to `--list-nodes`.

use super::gltf_tests::G;
use super::*;
use serde_json::json;

/// The built-in mapping plus an ignore entry for `pattern`.
fn builtin_ignoring(pattern: &str) -> CategoryMapping {
    let mut m = CategoryMapping::builtin().expect("config/scene_mapping.toml parses");
    m.ignore.push(IgnoreRule {
        pattern: pattern.into(),
        except: Vec::new(),
    });
    m
}

/// An IFC export's hierarchy: the whole building under its site node (site → building →
/// storey → a slab, four walls, a chair and a table). The site node's index and the triangles
/// under it.
fn ifc_site(g: &mut G) -> (usize, usize) {
    let slab = g.floor_mesh(8.0);
    let slab = g.node(json!({"name": "IfcSlab Floor", "mesh": slab}));
    let mut parts = vec![slab];
    for (k, (lo, hi)) in [
        ([0.0, 0.0, 0.0], [8.0, 2.5, 0.1]),
        ([0.0, 0.0, 7.9], [8.0, 2.5, 8.0]),
        ([0.0, 0.0, 0.0], [0.1, 2.5, 8.0]),
        ([7.9, 0.0, 0.0], [8.0, 2.5, 8.0]),
    ]
    .into_iter()
    .enumerate()
    {
        let wall = g.box_mesh(lo, hi);
        parts.push(g.node(json!({"name": format!("IfcWall Basic Wall {k}"), "mesh": wall})));
    }
    let chair = g.box_mesh([2.0, 0.0, 2.0], [2.5, 0.9, 2.5]);
    parts.push(g.node(json!({"name": "IfcFurnishingElement Chair", "mesh": chair})));
    let table = g.box_mesh([4.0, 0.0, 4.0], [5.5, 0.75, 5.0]);
    parts.push(g.node(json!({"name": "IfcFurnishingElement Table", "mesh": table})));
    let storey = g.node(json!({"name": "IfcBuildingStorey Level 0", "children": parts}));
    let building = g.node(json!({"name": "IfcBuilding", "children": [storey]}));
    let site = g.node(json!({"name": "IfcSite Default Site", "children": [building]}));
    (site, 2 + 6 * 12)
}

fn load(bytes: &[u8], mapping: &CategoryMapping) -> Result<(crate::scene::Scene, IgnoreReport), AssetError> {
    load_gltf_slice_with_report(bytes, None, "site", mapping, &LoadOptions::default())
}

#[test]
fn an_ignore_rule_matching_the_site_node_is_named_with_the_node_and_its_triangles() {
    let mut g = G::default();
    let (site, tris) = ifc_site(&mut g);
    let bytes = g.glb(&[site]);
    // The file itself is a good building.
    let (scene, report) = load(&bytes, &CategoryMapping::builtin().expect("builtin")).expect("loads");
    assert_eq!(
        (scene.mesh.triangles.len(), report.dropped(), report.kept),
        (tris, 0, tris)
    );
    let e = load_gltf_slice(
        &bytes,
        None,
        "site",
        &builtin_ignoring("IfcSite*"),
        &LoadOptions::default(),
    )
    .expect_err("everything is ignored");
    let text = e.to_string();
    for want in [
        "IfcSite*",
        "\"IfcSite Default Site\"",
        &format!("removed all of its {tris} triangles"),
        "--list-nodes",
    ] {
        assert!(text.contains(want), "the error should name {want}: {text}");
    }
    assert!(
        !text.contains("TRIANGLES primitives"),
        "not the empty-file hint: {text}"
    );
}

#[test]
fn most_of_a_scene_ignored_loads_with_a_warning_and_a_little_without() {
    // The site node matched, a terrain quad beside it kept: 74 of 76 triangles removed.
    let mut g = G::default();
    let (site, tris) = ifc_site(&mut g);
    let terrain = g.floor_mesh(20.0);
    let terrain = g.node(json!({"name": "Terrain", "mesh": terrain, "translation": [-6.0, -0.5, -6.0]}));
    let bytes = g.glb(&[site, terrain]);
    let (scene, report) = load(&bytes, &builtin_ignoring("IfcSite*")).expect("the terrain remains");
    assert_eq!(scene.mesh.triangles.len(), 2);
    assert_eq!((report.dropped(), report.kept), (tris, 2));
    let w = report
        .warning("site.glb")
        .expect("more than 90 % removed: a warning");
    for want in [
        "site.glb",
        "IfcSite*",
        "\"IfcSite Default Site\"",
        &format!("removed {tris} of its {} triangles", tris + 2),
        "--list-nodes",
    ] {
        assert!(w.contains(want), "the warning should name {want}: {w}");
    }
    // Walls ignored (48 of 76 triangles): no warning; the report still lists each wall.
    let (_, report) = load(&bytes, &builtin_ignoring("IfcWall*")).expect("loads");
    assert_eq!(report.dropped(), 4 * 12);
    assert_eq!(report.warning("site.glb"), None);
    let s = report.summary();
    assert!(
        s.contains("IfcWall Basic Wall 0") && s.contains("1 more node(s) (12 triangles)"),
        "{s}"
    );
}

#[test]
fn ignored_nodes_are_counted_not_decoded() {
    // An ignored node whose mesh names a missing accessor and one naming a missing mesh: the
    // load neither fails on them nor counts them.
    let mut g = G::default();
    let floor = g.floor_mesh(4.0);
    let floor = g.node(json!({"name": "Floor", "mesh": floor}));
    let broken = g.mesh(json!([{"attributes": {"POSITION": 99}, "indices": 98}]));
    let a = g.node(json!({"name": "Door_A", "mesh": broken}));
    let b = g.node(json!({"name": "Door_B", "mesh": 42}));
    let bytes = g.glb(&[floor, a, b]);
    let (scene, report) = load(&bytes, &CategoryMapping::builtin().expect("builtin")).expect("loads");
    assert_eq!(scene.mesh.triangles.len(), 2);
    let nodes: Vec<(&str, usize)> = report
        .ignored
        .iter()
        .map(|n| (n.node.as_str(), n.triangles))
        .collect();
    assert_eq!(nodes, [("Door_A", 0), ("Door_B", 0)]);
}

#[test]
fn a_failed_check_on_a_mostly_ignored_scene_names_the_ignore_rule_first() {
    // The site ignored, a 0.6 m terrain patch kept: the extent check fails, and the error says
    // that the ignore entry removed most of the scene before the hint on the scale.
    let mut g = G::default();
    let (site, tris) = ifc_site(&mut g);
    let patch = g.floor_mesh(0.6);
    let patch = g.node(json!({"name": "Terrain", "mesh": patch}));
    let bytes = g.glb(&[site, patch]);
    let e = load(&bytes, &builtin_ignoring("IfcSite*")).expect_err("0.6 m across");
    assert!(
        matches!(&e, AssetError::MostlyIgnored { cause, .. } if matches!(**cause, AssetError::Extent { .. })),
        "{e}"
    );
    let text = e.to_string();
    for want in [
        "IfcSite*",
        &format!("removed {tris} of its {} triangles", tris + 2),
        "scene_scale",
    ] {
        assert!(text.contains(want), "the error should name {want}: {text}");
    }
    // Without the ignore entry the same check fails on its own.
    let mut g = G::default();
    let patch = g.floor_mesh(0.6);
    let patch = g.node(json!({"name": "Terrain", "mesh": patch}));
    let e = load(&g.glb(&[patch]), &builtin_ignoring("IfcSite*")).expect_err("0.6 m across");
    assert!(matches!(e, AssetError::Extent { .. }), "{e}");
}
