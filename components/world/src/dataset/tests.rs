//! Reading habitat-lab files: the published schema, the `content/` split, bad input, and HM3D
//! semantic tables.

use super::*;
use std::f32::consts::PI;
use std::io::Write;

/// A two-episode HM3D-style file. It follows the published schema: the top-level keys read by
/// habitat-lab/habitat/datasets/object_nav/object_nav_dataset.py `ObjectNavDatasetV1.from_json`
/// (line 90: `episodes`, `goals_by_category`, `category_to_task_category_id`,
/// `category_to_scene_annotation_category_id`), episodes as `ObjectGoalNavEpisode`
/// (habitat-lab/habitat/tasks/nav/object_nav_task.py:34, on `NavigationEpisode` in
/// habitat-lab/habitat/tasks/nav/nav.py:81 and `Episode` in habitat-lab/habitat/core/dataset.py:58),
/// goals as `ObjectGoal` (object_nav_task.py:71) with `ObjectViewLocation` view points
/// (object_nav_task.py:48), keyed by `goals_key` (object_nav_task.py:42). Numeric `episode_id` and
/// `object_id` occur in published files.
const FIXTURE: &str = r#"{
  "episodes": [
    {"episode_id": 0, "scene_id": "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb",
     "start_position": [-0.5, 0.12, 2.0], "start_rotation": [0, 0.7071068, 0, 0.7071068],
     "info": {"geodesic_distance": 6.5, "euclidean_distance": 4.25, "closest_goal_object_id": 233},
     "goals": [], "start_room": null, "shortest_paths": null, "object_category": "chair"},
    {"episode_id": "ep-1", "scene_id": "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb",
     "start_position": [3.0, 0.12, -1.0], "start_rotation": [0, 0, 0, 1],
     "info": {"geodesic_distance": 3.0}, "goals": [], "object_category": "tv_monitor"}
  ],
  "goals_by_category": {
    "TEEsavR23oF.basis.glb_chair": [
      {"position": [1.0, 0.5, -1.0], "radius": null, "object_id": 233, "object_name": "chair_233",
       "object_name_id": null, "object_category": "chair", "room_id": null, "room_name": null,
       "view_points": [
         {"agent_state": {"position": [1.5, 0.12, -1.0], "rotation": [0, 0, 0, 1]}, "iou": 0.4},
         {"agent_state": {"position": [0.5, 0.12, -1.0], "rotation": [0, 0, 0, 1]}, "iou": 0.1}]},
      {"position": [4.0, 0.5, 2.0], "object_id": 240, "object_category": "chair", "view_points": []}],
    "TEEsavR23oF.basis.glb_tv_monitor": [
      {"position": [2.0, 1.2, 0.0], "object_id": 12, "object_name": "tv_12", "object_category": "tv_monitor",
       "view_points": [{"agent_state": {"position": [2.0, 0.12, 1.0], "rotation": [0, 0, 0, 1]}, "iou": 0.7}]}]
  },
  "category_to_task_category_id": {"chair": 0, "bed": 1, "plant": 2, "toilet": 3, "tv_monitor": 4, "sofa": 5},
  "category_to_scene_annotation_category_id": {"chair": 0, "bed": 1, "plant": 2, "toilet": 3, "tv_monitor": 4, "sofa": 5}
}"#;

fn gz(bytes: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(bytes).unwrap();
    enc.finish().unwrap()
}

pub(super) fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("th-world-dataset-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub(super) fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-5
}

/// Angle difference wrapped to (−π, π].
pub(super) fn angle_close(a: f32, b: f32) -> bool {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d) < 1e-5
}

#[test]
fn fixture_parses_plain_and_gzipped() {
    let plain = parse_dataset(FIXTURE.as_bytes(), "fixture.json").unwrap();
    let zipped = parse_dataset(&gz(FIXTURE.as_bytes()), "fixture.json.gz").unwrap();
    assert_eq!(plain, zipped);
    assert!(plain.skipped.is_empty(), "{:?}", plain.skipped);
    assert_eq!(plain.episodes.len(), 2);
    let e = &plain.episodes[0];
    assert_eq!(e.episode_id, "0");
    assert_eq!(e.start_position, [-0.5, 0.12, 2.0]);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    assert!(e
        .start_rotation
        .iter()
        .zip([0.0, s, 0.0, s])
        .all(|(&a, b)| close(a, b)));
    assert_eq!(e.geodesic_distance, Some(6.5));
    assert_eq!(e.euclidean_distance, Some(4.25));
    assert_eq!(plain.episodes[1].episode_id, "ep-1");
    assert_eq!(plain.episodes[1].euclidean_distance, None);
    assert_eq!(plain.category_to_task_category_id["tv_monitor"], 4);

    let chairs = plain.goals_for(e).unwrap();
    assert_eq!(chairs.len(), 2);
    assert_eq!(chairs[0].object_id.as_deref(), Some("233"));
    assert_eq!(chairs[0].view_points, vec![[1.5, 0.12, -1.0], [0.5, 0.12, -1.0]]);
    assert!(chairs[1].view_points.is_empty());
    let tv = plain.goals_for(&plain.episodes[1]).unwrap();
    assert_eq!(tv[0].position, [2.0, 1.2, 0.0]);
    let other = DatasetEpisode {
        object_category: "bed".into(),
        ..e.clone()
    };
    assert!(plain.goals_for(&other).is_none());
    assert_eq!(goals_key("a/b/x.glb", "sofa"), "x.glb_sofa");
    assert_eq!(goals_key("x.glb", "sofa"), "x.glb_sofa");
}

#[test]
fn content_folder_is_merged_in_name_order() {
    let dir = temp_dir("content");
    let top = r#"{"episodes": [], "category_to_task_category_id": {"chair": 0, "bed": 1},
                  "category_to_scene_annotation_category_id": {"chair": 3, "bed": 11}}"#;
    std::fs::write(dir.join("val.json.gz"), gz(top.as_bytes())).unwrap();
    std::fs::create_dir(dir.join("content")).unwrap();
    let scene = |name: &str, cat: &str, n: usize| {
        let eps: Vec<String> = (0..n)
            .map(|i| {
                format!(
                    r#"{{"episode_id": "{i}", "scene_id": "hm3d/val/{name}/{name}.basis.glb", "object_category": "{cat}",
                        "start_position": [{i}, 0, 0], "start_rotation": [0, 0, 0, 1], "goals": []}}"#
                )
            })
            .collect();
        format!(
            r#"{{"episodes": [{}], "goals_by_category": {{"{name}.basis.glb_{cat}": [{{"position": [1, 0, 1],
                "object_id": 7, "object_category": "{cat}", "view_points": [{{"agent_state": {{"position": [1, 0, 2]}}, "iou": 1}}]}}]}},
                "category_to_task_category_id": {{"chair": 0, "bed": 1}}}}"#,
            eps.join(",")
        )
    };
    // Written out of order: the reader sorts by name (as habitat-lab's `_get_scenes_from_folder`).
    std::fs::write(
        dir.join("content/wcojb4TFT35.json.gz"),
        gz(scene("wcojb4TFT35", "bed", 1).as_bytes()),
    )
    .unwrap();
    std::fs::write(
        dir.join("content/TEEsavR23oF.json.gz"),
        gz(scene("TEEsavR23oF", "chair", 2).as_bytes()),
    )
    .unwrap();
    std::fs::write(dir.join("content/notes.txt"), "not a scene file").unwrap();

    let d = read_dataset(&dir.join("val.json.gz")).unwrap();
    let scenes: Vec<&str> = d.episodes.iter().map(|e| e.scene_id.as_str()).collect();
    assert_eq!(
        scenes,
        [
            "hm3d/val/TEEsavR23oF/TEEsavR23oF.basis.glb",
            "hm3d/val/TEEsavR23oF/TEEsavR23oF.basis.glb",
            "hm3d/val/wcojb4TFT35/wcojb4TFT35.basis.glb"
        ]
    );
    assert_eq!(d.goals_by_category.len(), 2);
    for e in &d.episodes {
        assert_eq!(d.goals_for(e).unwrap()[0].view_points, vec![[1.0, 0.0, 2.0]]);
    }
    assert_eq!(d.category_to_task_category_id.len(), 2);
    assert!(d.skipped.is_empty());
    // The content file alone reads too.
    assert_eq!(
        read_dataset(&dir.join("content/TEEsavR23oF.json.gz"))
            .unwrap()
            .episodes
            .len(),
        2
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn files_that_are_not_datasets_are_errors() {
    let e = parse_dataset(b"hello", "x.json").unwrap_err();
    assert!(matches!(e, DatasetError::Json { .. }), "{e}");
    assert!(
        e.to_string().contains("x.json") && e.to_string().contains("episodes"),
        "{e}"
    );
    let e = parse_dataset(&[0x1f, 0x8b, 1, 2, 3, 4], "x.json.gz").unwrap_err();
    assert!(matches!(e, DatasetError::Gzip { .. }), "{e}");
    let e = parse_dataset(&gz(b"{\"episodes\": [1, "), "y.json.gz").unwrap_err();
    assert!(matches!(e, DatasetError::Json { .. }), "{e}");
    let e = parse_dataset(b"{\"goals_by_category\": {}}", "z.json").unwrap_err();
    assert!(matches!(e, DatasetError::Schema { .. }), "{e}");
    assert!(e.to_string().contains("no `episodes`"), "{e}");
    let e = parse_dataset(b"[1, 2]", "list.json").unwrap_err();
    assert!(matches!(e, DatasetError::Schema { .. }), "{e}");
    assert!(matches!(
        parse_dataset(b"", "empty").unwrap_err(),
        DatasetError::Json { .. }
    ));

    let dir = temp_dir("bad");
    let path = dir.join("plain.json.gz");
    std::fs::write(&path, FIXTURE).unwrap();
    assert!(matches!(
        read_dataset(&path).unwrap_err(),
        DatasetError::Gzip { .. }
    ));
    let e = read_dataset(&dir.join("missing.json.gz")).unwrap_err();
    assert!(
        matches!(e, DatasetError::Io { .. }) && e.to_string().contains("missing.json.gz"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_episodes_are_skipped_with_a_reason() {
    // Python's json.dump writes NaN / Infinity literals; a NaN inside a string stays text.
    let ep = |id: &str, pos: &str, rot: &str, cat: &str| {
        format!(
            r#"{{"episode_id": "{id}", "scene_id": "s/a.glb", "start_position": {pos}, "start_rotation": {rot},
                "object_category": "{cat}", "info": {{"geodesic_distance": Infinity}}}}"#
        )
    };
    let text = format!(
        r#"{{"episodes": [{}, {}, {}, {}, {}, {}, 42, {}],
             "goals_by_category": {{"a.glb_chair": [{{"position": [0, 0, 0], "object_name": "NaN", "view_points": []}}],
                                   "a.glb_bed": [{{"position": [0, 0, 0], "view_points": []}}],
                                   "a.glb_lamp": [{{"position": [0, 0, 0]}}]}},
             "category_to_task_category_id": {{"chair": 0}}}}"#,
        ep("good", "[1, 0, 2]", "[0, 0, 0, 1]", "chair"),
        ep("nan", "[NaN, 0, 2]", "[0, 0, 0, 1]", "chair"),
        ep("lamp", "[1, 0, 2]", "[0, 0, 0, 1]", "lamp"),
        ep("zero-q", "[1, 0, 2]", "[0, 0, 0, 0]", "chair"),
        ep("short", "[1, 0]", "[0, 0, 0, 1]", "chair"),
        ep("no-goals", "[1, 0, 2]", "[0, 0, 0, 1]", "toilet"),
        r#"{"episode_id": 9, "scene_id": "", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1], "object_category": "chair"}"#,
    );
    let d = parse_dataset(text.as_bytes(), "mixed.json").unwrap();
    assert_eq!(d.episodes.len(), 1);
    assert_eq!(d.episodes[0].episode_id, "good");
    assert_eq!(d.episodes[0].geodesic_distance, None);
    let why: Vec<(usize, Option<&str>, &str)> = d
        .skipped
        .iter()
        .map(|s| (s.index, s.episode_id.as_deref(), s.reason.as_str()))
        .collect();
    assert_eq!(why.len(), 7, "{why:?}");
    let expect = [
        (1, Some("nan"), "start_position"),
        (2, Some("lamp"), "no th_types::Category"),
        (3, Some("zero-q"), "not a unit quaternion"),
        (4, Some("short"), "start_position"),
        (5, Some("no-goals"), "no goals under \"a.glb_toilet\""),
        (6, None, "not an episode object"),
        (7, Some("9"), "scene_id"),
    ];
    for ((i, id, reason), (ei, eid, frag)) in why.iter().zip(expect) {
        assert_eq!((*i, *id), (ei, eid));
        assert!(reason.contains(frag), "{reason:?} lacks {frag:?}");
    }
    // An invalid goal makes the episodes that need it skipped, not the file fail.
    let text = r#"{"episodes": [{"episode_id": 1, "scene_id": "a.glb", "start_position": [0, 0, 0],
        "start_rotation": [0, 0, 0, 1], "object_category": "sofa"}],
        "goals_by_category": {"a.glb_sofa": [{"position": [0, null, 0]}]}}"#;
    let d = parse_dataset(text.as_bytes(), "bad-goal.json").unwrap();
    assert!(d.episodes.is_empty());
    assert!(
        d.skipped[0]
            .reason
            .contains("goals_by_category[\"a.glb_sofa\"][0]"),
        "{:?}",
        d.skipped
    );
}

#[test]
fn goals_inline_in_episodes_are_deduplicated() {
    // Older files keep goals in each episode; habitat-lab's `ObjectNavDatasetV1.dedup_goals`
    // (object_nav_dataset.py:39) takes each key's goals from its first episode and the category
    // from `goals[0].object_category`.
    let text = r#"{"episodes": [
        {"episode_id": 1, "scene_id": "m/x.glb", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
         "goals": [{"position": [1, 0, 1], "object_id": "x_3", "object_category": "bed", "view_points": []}]},
        {"episode_id": 2, "scene_id": "m/x.glb", "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
         "object_category": "bed", "goals": [{"position": [9, 9, 9], "object_category": "bed"}]}]}"#;
    let d = parse_dataset(text.as_bytes(), "inline.json").unwrap();
    assert_eq!(d.episodes.len(), 2, "{:?}", d.skipped);
    assert_eq!(d.episodes[0].object_category, "bed");
    let g = d.goals_for(&d.episodes[1]).unwrap();
    assert_eq!(
        (g.len(), g[0].position, g[0].object_id.as_deref()),
        (1, [1.0, 0.0, 1.0], Some("x_3"))
    );
}

#[test]
fn semantic_txt() {
    let text = "HM3D Semantic Annotations\n1,5F517D,\"wall\",0\r\n2,a500b5,\"kitchen cabinet, lower\",3\n\n\
                3,0x000001,\"say \"\"hi\"\"\",-1\n";
    let objs = parse_semantic_txt(text, "x.semantic.txt").unwrap();
    assert_eq!(objs.len(), 3);
    assert_eq!(
        objs[0],
        SemanticObject {
            id: 1,
            color: [0x5f, 0x51, 0x7d],
            name: "wall".into(),
            region: 0
        }
    );
    assert_eq!(
        (objs[1].name.as_str(), objs[1].color, objs[1].region),
        ("kitchen cabinet, lower", [0xa5, 0, 0xb5], 3)
    );
    assert_eq!((objs[2].name.as_str(), objs[2].region), ("say \"hi\"", -1));

    let line_of = |text: &str| match parse_semantic_txt(text, "y.semantic.txt").unwrap_err() {
        DatasetError::Semantic { line, .. } => line,
        e => panic!("{e}"),
    };
    assert_eq!(
        line_of("HM3D Semantic Annotations\n1,5F517D,\"wall\",0\n4,ZZZZZZ,\"chair\",1\n"),
        3
    );
    assert_eq!(line_of("HM3D Semantic Annotations\n1,5F517D,sofa, big,0\n"), 2);
    assert_eq!(line_of("HM3D Semantic Annotations\n1,5F517D,\"open,0\n"), 2);
    assert_eq!(line_of("HM3D Semantic Annotations\n-1,5F517D,\"x\",0\n"), 2);
    assert_eq!(line_of("1,5F517D,\"wall\",0\n"), 1);
    assert_eq!(line_of(""), 1);
    let e = parse_semantic_txt("HM3D Semantic Annotations\n1,5F517D,\"x\"\n", "z.semantic.txt").unwrap_err();
    assert!(e.to_string().contains("z.semantic.txt line 2"), "{e}");
}
