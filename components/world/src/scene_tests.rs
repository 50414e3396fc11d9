//! Worlds on loaded scenes: a procedural house exported as glTF and its episodes in habitat's
//! format read back give the same episodes and metrics; a two-storey building with a garden
//! gives episodes on both storeys, inside the house.

use crate::assets::{scene_to_glb, write_glb};
use crate::config::WorldConfig;
use crate::dataset::{episodes_to_dataset, write_dataset};
use crate::env::EmbeddedWorld;
use crate::mesh::{Material, SceneMesh};
use crate::scene::{Instance, Scene};
use std::path::PathBuf;
use th_types::{Action, Environment, ObjectClass, Observation, Oracle};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th-world-scenes-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn small() -> WorldConfig {
    WorldConfig {
        preset: "hm3d-v2".into(),
        seed: 5,
        episodes: 4,
        episodes_per_scene: 4,
        width: 80,
        height: 60,
        viewpoint_stride_cells: 4,
        ..WorldConfig::default()
    }
}

/// Steps both worlds through the same actions and returns each one's metrics.
fn play(w: &mut EmbeddedWorld, i: usize) -> (th_types::EpisodeMetrics, Vec<f32>) {
    let mut obs = Observation::new_boxed();
    w.reset(i, &mut obs).expect("reset");
    let mut depth = Vec::new();
    let plan = [
        Action::MoveForward,
        Action::TurnLeft,
        Action::MoveForward,
        Action::MoveForward,
        Action::TurnRight,
        Action::MoveForward,
        Action::LookDown,
        Action::MoveForward,
        Action::Stop,
    ];
    for a in plan {
        let info = w.step(a, &mut obs).expect("step");
        depth.push(obs.depth_slice().iter().sum::<f32>());
        if info.done {
            break;
        }
    }
    (w.metrics(), depth)
}

#[test]
fn exported_house_and_episodes_round_trip_to_the_same_episodes_and_metrics() {
    let dir = temp_dir("roundtrip");
    let cfg = small();
    let mut procedural = EmbeddedWorld::new(&cfg).expect("procedural world");
    let scene = procedural.scenes()[0].scene.clone();
    let specs: Vec<_> = procedural
        .episode_specs()
        .iter()
        .filter(|e| e.scene_index == 0)
        .cloned()
        .collect();
    assert!(!specs.is_empty());
    write_glb(&dir.join("house.glb"), &scene).expect("glb");
    let data = episodes_to_dataset(&specs, &[&scene], &["house.glb".to_string()]);
    write_dataset(&dir.join("episodes.json.gz"), &data).expect("dataset");
    let loaded_cfg = WorldConfig {
        dataset: dir.join("episodes.json.gz").display().to_string(),
        scene_dir: dir.display().to_string(),
        ..cfg.clone()
    };
    let mut loaded = EmbeddedWorld::new(&loaded_cfg).expect("dataset world");
    assert_eq!(loaded.num_episodes(), specs.len());
    for (i, (a, b)) in specs.iter().zip(loaded.episode_specs()).enumerate() {
        assert_eq!(a.id, b.id, "episode {i}");
        assert_eq!(a.category, b.category, "episode {i}");
        assert_eq!(a.start, b.start, "episode {i}");
        assert!(
            (a.start_yaw - b.start_yaw).abs() < 1e-5,
            "episode {i}: {} vs {}",
            a.start_yaw,
            b.start_yaw
        );
        assert_eq!(a.d0, b.d0, "episode {i}");
        assert_eq!(a.viewpoints, b.viewpoints, "episode {i}");
        assert_eq!(a.goal_instances, b.goal_instances, "episode {i}");
    }
    for i in 0..specs.len() {
        let (ma, da) = play(&mut procedural, i);
        let (mb, db) = play(&mut loaded, i);
        assert_eq!(ma.success, mb.success, "episode {i}");
        assert!(
            (ma.spl - mb.spl).abs() < 1e-4 && (ma.dtg - mb.dtg).abs() < 1e-3,
            "episode {i}: {ma:?} vs {mb:?}"
        );
        for (x, y) in da.iter().zip(&db) {
            assert!(
                (x - y).abs() <= 1e-3 * x.abs().max(1.0),
                "episode {i}: depth sums {x} vs {y}"
            );
        }
    }
    // The message id of an episode is its id's key, wherever it sits in the list.
    for (i, spec) in specs.iter().enumerate() {
        let mut obs = Observation::new_boxed();
        let info = loaded.reset(i, &mut obs).expect("reset");
        assert_eq!(info.episode, crate::env::episode_key(&spec.id));
        assert_eq!(obs.episode, info.episode);
    }
    // Bad episodes are skipped and counted, the rest kept.
    let mut bad = data.clone();
    let mut off = bad.episodes[0].clone();
    off.episode_id = "off-the-map".into();
    off.start_position = [500.0, 0.0, 500.0];
    let mut unknown = bad.episodes[0].clone();
    unknown.episode_id = "unknown-category".into();
    unknown.object_category = "spaceship".into();
    bad.episodes.insert(0, off);
    bad.episodes.push(unknown);
    write_dataset(&dir.join("bad.json.gz"), &bad).expect("dataset");
    let w = EmbeddedWorld::new(&WorldConfig {
        dataset: dir.join("bad.json.gz").display().to_string(),
        ..loaded_cfg.clone()
    })
    .expect("bad episodes are not fatal");
    assert_eq!(w.num_episodes(), specs.len());
    let notes = w.notes().join("\n");
    assert!(
        notes.contains("off-the-map") && notes.contains("off the navigable area"),
        "{notes}"
    );
    assert!(
        notes.contains("spaceship") && notes.contains("2 dataset episode(s) skipped"),
        "{notes}"
    );
    assert_eq!(loaded.scene_files().len(), 1);
    assert_eq!(loaded.scene_files()[0].sha256.len(), 64);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 10 m x 8 m two-storey house (3 m storeys, a roof) in a garden, two rooms per storey, a
/// chair, a bed and a toilet on each storey.
fn two_storey_house() -> Scene {
    let mut m = SceneMesh::default();
    let mat = m.add_material(Material {
        albedo: [150, 140, 130],
        noise: 0.0,
    });
    let (w, f, c) = (ObjectClass::Wall, ObjectClass::Floor, ObjectClass::Ceiling);
    m.add_box([-15.0, -15.0, -0.2], [25.0, 23.0, 0.0], 0, f, mat);
    let mut instances = Vec::new();
    let mut id = 1u16;
    for (storey, z) in [0.0f32, 3.0].into_iter().enumerate() {
        m.add_box([0.0, 0.0, z], [10.0, 8.0, z + 0.05], 0, f, mat);
        m.add_box([0.0, 0.0, z + 2.8], [10.0, 8.0, z + 3.0], 0, c, mat);
        let (lo, hi) = (z + 0.05, z + 2.8);
        m.add_box([0.0, 0.0, lo], [0.1, 8.0, hi], 0, w, mat);
        m.add_box([9.9, 0.0, lo], [10.0, 8.0, hi], 0, w, mat);
        if storey == 0 {
            // The front door (no lintel): the garden and the house connect.
            m.add_box([0.0, 0.0, lo], [2.0, 0.1, hi], 0, w, mat);
            m.add_box([3.0, 0.0, lo], [10.0, 0.1, hi], 0, w, mat);
        } else {
            m.add_box([0.0, 0.0, lo], [10.0, 0.1, hi], 0, w, mat);
        }
        m.add_box([0.0, 7.9, lo], [10.0, 8.0, hi], 0, w, mat);
        // An inner wall at x = 5 with a 1 m door opening.
        m.add_box([4.95, 0.0, lo], [5.05, 3.5, hi], 0, w, mat);
        m.add_box([4.95, 4.5, lo], [5.05, 8.0, hi], 0, w, mat);
        for (class, min, max) in [
            (ObjectClass::Chair, [1.0, 1.0, lo], [1.5, 1.5, lo + 0.9]),
            (ObjectClass::Bed, [7.0, 5.0, lo], [9.0, 7.0, lo + 0.5]),
            (ObjectClass::Toilet, [8.5, 1.0, lo], [9.0, 1.6, lo + 0.8]),
        ] {
            m.add_box(min, max, id, class, mat);
            instances.push(Instance {
                id,
                class,
                min,
                max,
                room: None,
            });
            id += 1;
        }
    }
    // The roof: a slab over the whole house.
    m.add_box([0.0, 0.0, 6.0], [10.0, 8.0, 6.2], 0, c, mat);
    Scene {
        name: "two_storey".into(),
        seed: 0,
        mesh: m,
        instances,
        rooms: Vec::new(),
        bounds_min: [-15.0, -15.0],
        bounds_max: [25.0, 23.0],
    }
}

#[test]
fn a_two_storey_building_gives_episodes_on_each_storey_inside_the_house() {
    let dir = temp_dir("storeys");
    let file = dir.join("house.glb");
    std::fs::write(&file, scene_to_glb(&two_storey_house())).expect("write");
    let cfg = WorldConfig {
        scene: file.display().to_string(),
        episodes: 12,
        episodes_per_scene: 3,
        ..small()
    };
    let w = EmbeddedWorld::new(&cfg).expect("world on the glTF building");
    assert_eq!(w.scenes().len(), 2, "one scene per storey");
    assert_eq!(w.scene_files()[0].floors_z.len(), 2, "{:?}", w.scene_files());
    let mut per_storey = [0usize; 2];
    for e in w.episode_specs() {
        per_storey[e.scene_index] += 1;
        // Inside the house, not in the garden.
        assert!(
            (0.0..10.0).contains(&e.start[0]) && (0.0..8.0).contains(&e.start[1]),
            "{e:?}"
        );
        // The goal instances are the storey's own (3 per storey, ids 1..=3 below, 4..=6 above).
        let own = if e.scene_index == 0 { 1..=3 } else { 4..=6 };
        assert!(e.goal_instances.iter().all(|i| own.contains(i)), "{e:?}");
    }
    assert!(per_storey.iter().all(|&n| n > 0), "{per_storey:?}");
    // Ids are unique.
    let mut ids: Vec<&str> = w.episode_specs().iter().map(|e| e.id.as_str()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), w.num_episodes());
    // One storey only.
    let upper = EmbeddedWorld::new(&WorldConfig {
        floor: 1,
        ..cfg.clone()
    })
    .expect("floor 1");
    assert_eq!(upper.scenes().len(), 1);
    assert!(upper.scenes()[0].scene.name.ends_with("#floor1"));
    let e = EmbeddedWorld::new(&WorldConfig {
        floor: 2,
        ..cfg.clone()
    })
    .err()
    .expect("no floor 2");
    assert!(e.to_string().contains("2 storey"), "{e}");
    // Without the roof rule the garden joins the house through the front door, and starts lie
    // outside.
    let open = EmbeddedWorld::new(&WorldConfig {
        require_cover: false,
        floor: 0,
        ..cfg.clone()
    })
    .expect("world");
    assert!(open
        .episode_specs()
        .iter()
        .any(|e| e.start[0] < 0.0 || e.start[0] > 10.0 || e.start[1] < 0.0 || e.start[1] > 8.0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn loaded_scene_bad_input_is_a_clear_error() {
    let dir = temp_dir("bad");
    let junk = dir.join("junk.glb");
    std::fs::write(&junk, b"not a gltf").expect("write");
    let with = |scene: String| WorldConfig { scene, ..small() };
    let e = EmbeddedWorld::new(&with(junk.display().to_string()))
        .err()
        .expect("junk");
    assert!(e.to_string().contains("junk.glb"), "{e}");
    let e = EmbeddedWorld::new(&with(dir.join("missing.glb").display().to_string()))
        .err()
        .expect("missing");
    assert!(e.to_string().contains("missing.glb"), "{e}");
    // A building without any goal category.
    let mut bare = two_storey_house();
    bare.instances.clear();
    for t in &mut bare.mesh.triangles {
        t.instance = 0;
        if t.class >= ObjectClass::Chair as u8 {
            t.class = ObjectClass::Shelf as u8;
        }
    }
    std::fs::write(dir.join("bare.glb"), scene_to_glb(&bare)).expect("write");
    let e = EmbeddedWorld::new(&with(dir.join("bare.glb").display().to_string()))
        .err()
        .expect("bare");
    assert!(e.to_string().contains("goal categor"), "{e}");
    // A dataset whose scene file is missing names the file and the fix.
    let data = episodes_to_dataset(&[], &[], &[]);
    write_dataset(&dir.join("empty.json.gz"), &data).expect("write");
    let e = EmbeddedWorld::new(&WorldConfig {
        dataset: dir.join("empty.json.gz").display().to_string(),
        ..small()
    })
    .err()
    .expect("empty dataset");
    assert!(e.to_string().contains("empty.json.gz"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A building whose mapping ignores most of it (a rule matching a node that holds most of the
/// triangles: here 250 boxes of clutter in the garden): the world loads, and its notes carry the
/// warning that names the rule, the node and the triangles removed.
#[test]
fn a_mapping_that_ignores_most_of_a_building_leaves_a_note_naming_the_rule() {
    let dir = temp_dir("ignored");
    let mut house = two_storey_house();
    let kept = house.mesh.triangles.len();
    let id = house.instances.len() as u16 + 1;
    for k in 0..250 {
        let (x, y) = (20.0 + (k % 25) as f32 * 0.2, -14.0 + (k / 25) as f32 * 0.2);
        house
            .mesh
            .add_box([x, y, 0.0], [x + 0.1, y + 0.1, 0.1], id, ObjectClass::Vase, 0);
    }
    house.instances.push(Instance {
        id,
        class: ObjectClass::Vase,
        min: [20.0, -14.0, 0.0],
        max: [25.0, -12.0, 0.1],
        room: None,
    });
    let (file, mapping) = (dir.join("house.glb"), dir.join("mapping.toml"));
    std::fs::write(&file, scene_to_glb(&house)).expect("write");
    let builtin = include_str!("../../../config/scene_mapping.toml");
    std::fs::write(&mapping, format!("{builtin}\n[[ignore]]\npattern = \"vase_*\"\n")).expect("write");
    let w = EmbeddedWorld::new(&WorldConfig {
        scene: file.display().to_string(),
        mapping: mapping.display().to_string(),
        episodes: 2,
        episodes_per_scene: 1,
        ..small()
    })
    .expect("the house remains");
    let notes = w.notes().join("\n");
    for want in [
        "house.glb",
        "\"vase_*\"",
        &format!("\"vase_{id}\""),
        &format!("removed 3000 of its {} triangles", kept + 3000),
        "--list-nodes",
    ] {
        assert!(notes.contains(want), "the notes should name {want}: {notes}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
