//! Tests of frames, headings, category names and of our episodes written as a habitat-lab
//! dataset and read back.

use super::tests::{angle_close, close, temp_dir};
use super::*;
use crate::episodes::EpisodeSpec;
use crate::scene::{Instance, Scene};
use std::f32::consts::{FRAC_PI_2, PI};
use th_types::{Category, ObjectClass};

#[test]
fn category_names_map_both_ways() {
    for (name, c) in [
        ("chair", Category::Chair),
        ("bed", Category::Bed),
        ("plant", Category::Plant),
        ("toilet", Category::Toilet),
        ("tv_monitor", Category::TvMonitor),
        ("sofa", Category::Sofa),
        ("couch", Category::Sofa),
        ("potted plant", Category::Plant),
        ("potted_plant", Category::Plant),
        ("tv", Category::TvMonitor),
        ("dining-table", Category::Table),
        ("table", Category::Table),
        ("cabinet", Category::Cabinet),
        ("sink", Category::Sink),
        ("bathtub", Category::Bathtub),
        ("chest_of_drawers", Category::ChestOfDrawers),
        ("shelving", Category::Shelf),
    ] {
        assert_eq!(category_from_habitat(name), Some(c), "{name}");
    }
    for name in ["lamp", "", "cushion", "towel"] {
        assert_eq!(category_from_habitat(name), None, "{name}");
    }
    for c in Category::ALL {
        assert_eq!(category_from_habitat(habitat_category_name(c)), Some(c));
    }
    assert_eq!(habitat_category_name(Category::TvMonitor), "tv_monitor");
    assert_eq!(habitat_category_name(Category::Sofa), "sofa");
}

#[test]
fn frames_and_yaw() {
    for p in [[1.0, 2.0, 3.0], [-0.5, 0.0, 7.25], [0.0, -3.0, 0.1]] {
        assert_eq!(world_to_habitat(habitat_to_world(p)), p);
        assert_eq!(habitat_to_world(world_to_habitat(p)), p);
    }
    // habitat up (+y) is world up (+z); habitat forward (−z) is world +y.
    assert_eq!(habitat_to_world([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
    assert_eq!(habitat_to_world([0.0, 0.0, -1.0]), [0.0, 1.0, 0.0]);

    // Identity: the agent looks along habitat −z = world +y, yaw π/2.
    assert!(angle_close(
        yaw_from_rotation([0.0, 0.0, 0.0, 1.0]).unwrap(),
        FRAC_PI_2
    ));
    // +90° about habitat +y: q = [x, y, z, w] = [0, sin 45°, 0, cos 45°]. Rotating the forward
    // vector (0, 0, −1) by θ = 90° about +y (x' = x cos θ + z sin θ, z' = −x sin θ + z cos θ)
    // gives (−1, 0, 0): habitat −x, which is world −x, yaw π = θ + π/2.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    assert!(angle_close(yaw_from_rotation([0.0, s, 0.0, s]).unwrap(), PI));
    // −90° about +y faces habitat +x = world +x: yaw 0.
    assert!(angle_close(yaw_from_rotation([0.0, -s, 0.0, s]).unwrap(), 0.0));
    // 180°: habitat +z = world −y, yaw −π/2.
    assert!(angle_close(
        yaw_from_rotation([0.0, 1.0, 0.0, 0.0]).unwrap(),
        -FRAC_PI_2
    ));
    // The quaternion and its negation are the same rotation.
    assert!(angle_close(yaw_from_rotation([0.0, -s, 0.0, -s]).unwrap(), PI));
    for yaw in [0.0, 0.3, FRAC_PI_2, 2.0, PI, -PI, -2.5, -0.01, 6.0, -7.0] {
        let q = rotation_from_yaw(yaw);
        assert!(close(q.iter().map(|c| c * c).sum::<f32>(), 1.0));
        assert!(angle_close(yaw_from_rotation(q).unwrap(), yaw), "{yaw}");
    }
    let id = rotation_from_yaw(FRAC_PI_2);
    assert!(
        id.iter().zip([0.0, 0.0, 0.0, 1.0]).all(|(&a, b)| close(a, b)),
        "{id:?}"
    );
    for bad in [
        [0.0; 4],
        [0.0, 0.0, 0.0, 2.0],
        [f32::NAN, 0.0, 0.0, 1.0],
        [0.0, 0.0, f32::INFINITY, 1.0],
    ] {
        assert!(yaw_from_rotation(bad).is_err(), "{bad:?}");
    }
    // Pitched straight down (90° about x): no heading.
    assert!(yaw_from_rotation([s, 0.0, 0.0, s]).is_err());
}

fn round_trip_scene() -> Scene {
    let inst = |id: u16, class: ObjectClass, min: [f32; 3], max: [f32; 3]| Instance {
        id,
        class,
        min,
        max,
        room: None,
    };
    Scene {
        name: "house-1".into(),
        instances: vec![
            inst(3, ObjectClass::Chair, [1.0, 1.0, 0.0], [1.5, 1.5, 0.9]),
            inst(4, ObjectClass::Armchair, [5.0, 2.0, 0.0], [6.0, 3.0, 0.8]),
            inst(9, ObjectClass::Tv, [2.0, 6.0, 0.8], [3.0, 6.1, 1.4]),
        ],
        ..Scene::default()
    }
}

fn spec(
    id: &str,
    category: Category,
    start: [f32; 2],
    yaw: f32,
    goals: Vec<u16>,
    vps: Vec<[f32; 2]>,
) -> EpisodeSpec {
    EpisodeSpec {
        id: id.into(),
        scene_index: 0,
        scene_seed: 1,
        category,
        start,
        start_yaw: yaw,
        d0: 4.5 + start[0],
        euclidean: 3.25 + start[1],
        goal_instances: goals,
        viewpoints: vps,
    }
}

#[test]
fn procedural_episodes_round_trip_through_a_gz_file() {
    let scene = round_trip_scene();
    let chair_vps = vec![[0.5, 1.25], [1.25, 2.0], [4.5, 2.5], [6.5, 2.5]];
    let specs = vec![
        spec(
            "hm3d-v1-1-0",
            Category::Chair,
            [0.25, -1.5],
            2.0,
            vec![3, 4],
            chair_vps.clone(),
        ),
        spec(
            "hm3d-v1-1-1",
            Category::TvMonitor,
            [4.0, 4.0],
            -2.75,
            vec![9],
            vec![[2.5, 5.0]],
        ),
        spec(
            "hm3d-v1-1-2",
            Category::Chair,
            [3.0, 0.5],
            0.0,
            vec![3, 4],
            chair_vps.clone(),
        ),
        // Skipped: no instance 77 in the scene; no scene 5.
        spec("bad-goal", Category::Bed, [0.0, 0.0], 0.0, vec![77], vec![]),
        EpisodeSpec {
            scene_index: 5,
            ..spec("bad-scene", Category::Chair, [0.0, 0.0], 0.0, vec![3], vec![])
        },
    ];
    let scene_ids = vec!["procgen/hm3d-v1/house-1.glb".to_string()];
    let d = episodes_to_dataset(&specs, &[&scene], &scene_ids);
    assert_eq!(d.episodes.len(), 3);
    let skipped: Vec<(usize, &str)> = d.skipped.iter().map(|s| (s.index, s.reason.as_str())).collect();
    assert_eq!(skipped.len(), 2);
    assert!(skipped[0].0 == 3 && skipped[0].1.contains("[77]"), "{skipped:?}");
    assert!(
        skipped[1].0 == 4 && skipped[1].1.contains("scene_index 5"),
        "{skipped:?}"
    );
    for c in Category::GOALS {
        assert_eq!(
            d.category_to_task_category_id[habitat_category_name(c)],
            u32::from(c.id())
        );
    }

    let dir = temp_dir("roundtrip");
    let path = dir.join("val.json.gz");
    write_dataset(&path, &d).unwrap();
    let back = read_dataset(&path).unwrap();
    assert_eq!(back.episodes, d.episodes);
    assert_eq!(back.goals_by_category, d.goals_by_category);
    assert_eq!(back.category_to_task_category_id, d.category_to_task_category_id);
    assert!(back.skipped.is_empty());
    for (e, s) in back.episodes.iter().zip(&specs) {
        assert_eq!(e.episode_id, s.id);
        assert_eq!(e.scene_id, scene_ids[0]);
        let w = habitat_to_world(e.start_position);
        assert!(
            close(w[0], s.start[0]) && close(w[1], s.start[1]) && close(w[2], 0.0),
            "{w:?}"
        );
        assert!(angle_close(
            yaw_from_rotation(e.start_rotation).unwrap(),
            s.start_yaw
        ));
        assert_eq!(category_from_habitat(&e.object_category), Some(s.category));
        assert!(
            close(e.geodesic_distance.unwrap(), s.d0) && close(e.euclidean_distance.unwrap(), s.euclidean)
        );
        let goals = back.goals_for(e).unwrap();
        let mut ids: Vec<u16> = goals
            .iter()
            .map(|g| g.object_id.as_ref().unwrap().parse().unwrap())
            .collect();
        ids.sort_unstable();
        assert_eq!(ids, s.goal_instances);
        for g in goals {
            let inst = scene
                .instance(g.object_id.as_ref().unwrap().parse().unwrap())
                .unwrap();
            let c = habitat_to_world(g.position);
            for ((c, lo), hi) in c.iter().zip(inst.min).zip(inst.max) {
                assert!(close(*c, 0.5 * (lo + hi)));
            }
        }
        let mut vps: Vec<[f32; 2]> = goals
            .iter()
            .flat_map(|g| &g.view_points)
            .map(|&p| {
                let w = habitat_to_world(p);
                assert!(close(w[2], 0.0));
                [w[0], w[1]]
            })
            .collect();
        vps.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut want = s.viewpoints.clone();
        want.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(vps.len(), want.len());
        for (a, b) in vps.iter().zip(&want) {
            assert!(close(a[0], b[0]) && close(a[1], b[1]), "{a:?} vs {b:?}");
        }
    }
    // Each viewpoint went to the nearer chair.
    let chairs = back.goals_for(&back.episodes[0]).unwrap();
    assert_eq!((chairs[0].view_points.len(), chairs[1].view_points.len()), (2, 2));

    // The file has every key habitat-lab's loader needs.
    let raw = std::fs::read(&path).unwrap();
    let mut text = String::new();
    std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(&raw[..]), &mut text).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let ep = &v["episodes"][0];
    for key in [
        "episode_id",
        "scene_id",
        "start_position",
        "start_rotation",
        "info",
        "object_category",
    ] {
        assert!(!ep[key].is_null(), "{key}");
    }
    assert_eq!(ep["goals"], serde_json::json!([]));
    assert!(ep.get("shortest_paths").unwrap().is_null() && ep.get("start_room").unwrap().is_null());
    let goal = &v["goals_by_category"]["house-1.glb_chair"][0];
    for key in [
        "position",
        "radius",
        "object_id",
        "object_name",
        "object_category",
        "room_id",
        "room_name",
    ] {
        assert!(goal.get(key).is_some(), "{key}");
    }
    assert_eq!(goal["object_id"], serde_json::json!(3));
    let vp = &goal["view_points"][0];
    assert!(vp["agent_state"]["position"].is_array() && vp["agent_state"]["rotation"].is_array());
    assert_eq!(vp["iou"], serde_json::json!(1.0));
    assert_eq!(
        v["category_to_scene_annotation_category_id"],
        v["category_to_task_category_id"]
    );

    // Plain JSON when the name does not end in .gz.
    let plain = dir.join("val.json");
    write_dataset(&plain, &d).unwrap();
    assert_eq!(std::fs::read(&plain).unwrap()[0], b'{');
    assert_eq!(read_dataset(&plain).unwrap().episodes, d.episodes);
    std::fs::remove_dir_all(&dir).unwrap();
}
