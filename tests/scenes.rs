//! Real scenes from the command line: a procedural house exported as glTF with its episodes in
//! habitat's dataset format, then run from those files with `--scene` / `--dataset` through the
//! sequential and the multi-process runtime; `--list-nodes` and the pictures; bad files.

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
