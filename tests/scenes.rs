//! Real scenes from the command line: a procedural house exported as glTF with its episodes in
//! habitat's dataset format, then run from those files with `--scene` / `--dataset` through the
//! sequential and the multi-process runtime; `--list-nodes` and the pictures; bad files; a
//! mapping that ignores most or all of a building.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs trihelper with `args` and then the paths of `extra`, each preceded by its flag.
fn trihelper(args: &[&str], extra: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(exe());
    c.current_dir(env!("CARGO_MANIFEST_DIR")).args(args);
    for (flag, p) in extra {
        c.arg(flag).arg(p);
    }
    c.stdin(Stdio::null()).output().expect("start trihelper")
}

fn ok(o: &Output, what: &str) -> String {
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.status.success(), "{what} failed: {text}");
    assert!(!text.contains("panicked"), "{what} panicked: {text}");
    text
}

/// An episode line as the environment and the agent decide it: the whole line without its
/// wall-clock fields (`lines` drops them), its place in the list (`index`) and the number the
/// world gives its scene (`scene_seed`: the preset's seed for a procedural house, a hash of the
/// file for a loaded one), after checking that the outcome keys are there and not null.
fn outcome(v: &serde_json::Value) -> serde_json::Value {
    for key in ["id", "success", "spl", "dtg", "steps", "trajectory", "actions"] {
        assert!(
            v.get(key).is_some_and(|x| !x.is_null()),
            "episode line without {key}: {v}"
        );
    }
    assert!(!v["actions"].as_str().unwrap_or_default().is_empty(), "{v}");
    let mut v = v.clone();
    if let Some(o) = v.as_object_mut() {
        o.remove("index");
        o.remove("scene_seed");
    }
    v
}

const EVAL: [&str; 8] = [
    "eval",
    "--quiet",
    "--transport",
    "sequential",
    "--mode",
    "lockstep",
    "--set",
    "world.max_steps=60",
];

#[test]
fn an_exported_house_runs_from_its_gltf_and_its_habitat_episodes() {
    let dir = tmpdir("scenes");
    let glb = dir.join("house.glb");
    let eps = dir.join("episodes.json.gz");
    let export = ["scene", "--preset", "hm3d-v2", "--seed", "7", "--episodes", "3"];
    ok(&trihelper(&export, &[("--export-gltf", &glb)]), "export glTF");
    let o = trihelper(&export, &[("--export-gltf", &glb), ("--export-episodes", &eps)]);
    ok(&o, "export episodes");
    assert!(glb.is_file() && eps.is_file());

    // What the built-in mapping made of the exported node names.
    let o = trihelper(&["scene", "--list-nodes"], &[("--scene", &glb)]);
    let listing = ok(&o, "list nodes");
    assert!(
        listing
            .lines()
            .any(|l| l.contains("chair_") || l.contains("bed_") || l.contains("toilet_")),
        "{listing}"
    );

    // The procedural episodes and the same episodes read back from habitat's format.
    let procedural = dir.join("procedural");
    let o = trihelper(
        &[&EVAL[..], &["--episodes", "3", "--seed", "7"]].concat(),
        &[("--out", &procedural)],
    );
    ok(&o, "procedural eval");
    let from_dataset = dir.join("dataset");
    let o = trihelper(
        &[&EVAL[..], &["--episodes", "3"]].concat(),
        &[
            ("--out", &from_dataset),
            ("--dataset", &eps),
            ("--scene-dir", &dir),
        ],
    );
    ok(&o, "dataset eval");
    let a: Vec<serde_json::Value> = lines(&procedural).iter().map(outcome).collect();
    let b: Vec<serde_json::Value> = lines(&from_dataset).iter().map(outcome).collect();
    assert_eq!(a.len(), 3);
    assert_eq!(a, b, "the same episodes give the same outcomes");
    let s = summary(&from_dataset);
    let roles: Vec<&str> = s["scenes"]
        .as_array()
        .expect("summary names its files")
        .iter()
        .filter_map(|r| r["role"].as_str())
        .collect();
    assert_eq!(roles, ["dataset"]);

    // Per-episode randomness follows the episode id, not its place in the list: the same
    // episodes in reverse order give the same outcome per episode.
    let plain = dir.join("episodes.json");
    ok(
        &trihelper(&export, &[("--export-gltf", &glb), ("--export-episodes", &plain)]),
        "export plain JSON",
    );
    let mut data: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plain).expect("read")).expect("json");
    data["episodes"].as_array_mut().expect("episodes").reverse();
    let reversed = dir.join("reversed.json");
    std::fs::write(&reversed, data.to_string()).expect("write");
    let from_reversed = dir.join("reversed");
    let o = trihelper(
        &[&EVAL[..], &["--episodes", "3"]].concat(),
        &[
            ("--out", &from_reversed),
            ("--dataset", &reversed),
            ("--scene-dir", &dir),
        ],
    );
    ok(&o, "reversed dataset eval");
    let mut c: Vec<serde_json::Value> = lines(&from_reversed).iter().map(outcome).collect();
    c.reverse();
    assert_eq!(a, c, "an episode's outcome does not depend on its position");

    // Episodes generated on the glTF file, by the multi-process runtime.
    let on_scene = dir.join("scene");
    let o = trihelper(
        &[
            "eval",
            "--quiet",
            "--transport",
            "ipc",
            "--mode",
            "lockstep",
            "--episodes",
            "2",
            "--set",
            "world.max_steps=30",
        ],
        &[("--out", &on_scene), ("--scene", &glb)],
    );
    ok(&o, "eval on the glTF scene");
    assert_eq!(lines(&on_scene).len(), 2);
    let s = summary(&on_scene);
    let sha = s["scenes"][0]["sha256"].as_str().expect("scene hash");
    assert_eq!(sha.len(), 64);
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(on_scene.join("run.json")).expect("run.json"))
            .expect("json");
    assert_eq!(run["scenes"][0]["sha256"].as_str(), Some(sha));

    // Pictures of the loaded scene.
    let png = dir.join("png");
    let o = trihelper(
        &["scene", "--width", "160", "--height", "120"],
        &[("--scene", &glb), ("--png", &png)],
    );
    ok(&o, "scene pictures");
    assert!(png.join("topdown.png").is_file() && png.join("rgb.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_scene_and_dataset_files_are_clear_errors() {
    let dir = tmpdir("scenes-bad");
    let junk = dir.join("junk.glb");
    std::fs::write(&junk, b"this is not glTF").expect("write");
    let check = |o: Output, needle: &str| {
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!o.status.success(), "should fail: {text}");
        assert!(!text.contains("panicked"), "panicked: {text}");
        assert!(text.contains(needle), "the error should name {needle}: {text}");
    };
    let out = dir.join("out");
    check(
        trihelper(
            &[&EVAL[..], &["--episodes", "1"]].concat(),
            &[("--out", &out), ("--scene", &junk)],
        ),
        "junk.glb",
    );
    let gz = dir.join("broken.json.gz");
    std::fs::write(&gz, b"\x1f\x8bnot really gzip").expect("write");
    check(
        trihelper(
            &[&EVAL[..], &["--episodes", "1"]].concat(),
            &[("--out", &out), ("--dataset", &gz)],
        ),
        "broken.json.gz",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A two-room house (8 m x 6 m, a roof, a chair and a bed) on a ground slab, with 250 boxes of
/// clutter in the garden as one `vase` instance: 3000 of its 3144 triangles.
fn cluttered_house() -> th_world::Scene {
    use th_types::ObjectClass as O;
    let mut m = th_world::SceneMesh::default();
    let mat = m.add_material(th_world::Material {
        albedo: [150, 140, 130],
        noise: 0.0,
    });
    m.add_box([-10.0, -10.0, -0.2], [18.0, 16.0, 0.0], 0, O::Floor, mat);
    m.add_box([0.0, 0.0, 0.0], [8.0, 6.0, 0.05], 0, O::Floor, mat);
    m.add_box([0.0, 0.0, 2.8], [8.0, 6.0, 3.0], 0, O::Ceiling, mat);
    // Outer walls with a front door, an inner wall with a doorway: two rooms.
    for (lo, hi) in [
        ([0.0, 0.0], [0.1, 6.0]),
        ([7.9, 0.0], [8.0, 6.0]),
        ([0.0, 0.0], [1.0, 0.1]),
        ([2.0, 0.0], [8.0, 0.1]),
        ([0.0, 5.9], [8.0, 6.0]),
        ([3.95, 0.0], [4.05, 2.5]),
        ([3.95, 3.5], [4.05, 6.0]),
    ] {
        m.add_box([lo[0], lo[1], 0.05], [hi[0], hi[1], 2.8], 0, O::Wall, mat);
    }
    let mut instances = Vec::new();
    for (id, class, min, max) in [
        (1, O::Chair, [1.0, 1.0, 0.05], [1.5, 1.5, 0.95]),
        (2, O::Bed, [5.0, 3.5, 0.05], [7.0, 5.5, 0.55]),
        (3, O::Vase, [12.0, -8.0, 0.0], [17.0, -6.0, 0.1]),
    ] {
        instances.push(th_world::Instance {
            id,
            class,
            min,
            max,
            room: None,
        });
        if class != O::Vase {
            m.add_box(min, max, id, class, mat);
        }
    }
    for k in 0..250 {
        let (x, y) = (12.0 + (k % 25) as f32 * 0.2, -8.0 + (k / 25) as f32 * 0.2);
        m.add_box([x, y, 0.0], [x + 0.1, y + 0.1, 0.1], 3, O::Vase, mat);
    }
    th_world::Scene {
        name: "cluttered".into(),
        seed: 0,
        mesh: m,
        instances,
        rooms: Vec::new(),
        bounds_min: [-10.0, -10.0],
        bounds_max: [18.0, 16.0],
    }
}

/// The user of `scene` and `eval --scene` sees the warning when the mapping's ignore rules remove
/// most of a building (on stderr, from the stage process too), and an error naming the rules when
/// they remove all of it: the rule, the node it matched and the triangles removed, not "the
/// scene has no triangles".
#[test]
fn a_mapping_that_ignores_most_or_all_of_a_building_says_which_rule_and_node() {
    let dir = tmpdir("scenes-ignored");
    let glb = dir.join("house.glb");
    th_world::assets::write_glb(&glb, &cluttered_house()).expect("write glb");
    let builtin =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scene_mapping.toml"))
            .expect("read the built-in mapping");
    let mapping = |name: &str, pattern: &str| {
        let p = dir.join(name);
        std::fs::write(&p, format!("{builtin}\n[[ignore]]\npattern = \"{pattern}\"\n")).expect("write");
        p
    };
    let most = mapping("most.toml", "vase_*");
    let warning = [
        "\"vase_*\"",
        "\"vase_3\"",
        "removed 3000 of its 3144 triangles",
        "--list-nodes",
    ];
    let png = dir.join("png");
    let o = trihelper(
        &["scene", "--width", "80", "--height", "60"],
        &[("--scene", &glb), ("--mapping", &most), ("--png", &png)],
    );
    let text = ok(&o, "scene pictures");
    for want in warning {
        assert!(text.contains(want), "`scene` should warn with {want}: {text}");
    }
    let o = trihelper(
        &[
            "eval",
            "--quiet",
            "--transport",
            "ipc",
            "--mode",
            "lockstep",
            "--episodes",
            "1",
            "--set",
            "world.max_steps=10",
        ],
        &[
            ("--out", &dir.join("eval")),
            ("--scene", &glb),
            ("--mapping", &most),
        ],
    );
    let text = ok(&o, "eval on the cluttered house");
    for want in warning {
        assert!(text.contains(want), "`eval` should warn with {want}: {text}");
    }
    // What the warning points to: the listing shows the node and the triangles per verdict.
    let o = trihelper(
        &["scene", "--list-nodes"],
        &[("--scene", &glb), ("--mapping", &most)],
    );
    let text = ok(&o, "list nodes");
    assert!(
        text.lines()
            .any(|l| l.starts_with("ignored") && l.contains("vase_3")),
        "{text}"
    );
    assert!(
        text.contains("triangles per verdict:") && text.contains("ignored 3000"),
        "{text}"
    );
    // A rule matching every node: an error that names it, not the hint for an empty file.
    let all = mapping("all.toml", "*");
    let o = trihelper(
        &[&EVAL[..], &["--episodes", "1"]].concat(),
        &[
            ("--out", &dir.join("none")),
            ("--scene", &glb),
            ("--mapping", &all),
        ],
    );
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!o.status.success() && !text.contains("panicked"), "{text}");
    for want in [
        "\"*\"",
        "\"vase_3\"",
        "removed all of its 3144 triangles",
        "--list-nodes",
    ] {
        assert!(text.contains(want), "the error should name {want}: {text}");
    }
    assert!(!text.contains("TRIANGLES primitives"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
