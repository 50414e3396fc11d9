//! `trihelper run`'s own options reach the real stages' world, not only the synthetic stages:
//! `--max-steps` caps every episode (and wins over `--set world.max_steps`), `--width` and
//! `--height` set the camera. The box test world keeps each run to a second or two.

use std::process::{Command, Output, Stdio};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trihelper"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["run", "--set", "runtime.world_backend=\"box\""])
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("start trihelper run")
}

fn records(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains("\"episode_id\""))
        .map(|l| serde_json::from_str(l).expect("an episode JSON line"))
        .collect()
}

#[test]
fn max_steps_caps_the_episodes_of_the_real_stages() {
    // `--set world.max_steps=30` is the config's limit; the flag, given after it, wins.
    let out = run(&[
        "--episodes",
        "2",
        "--set",
        "world.max_steps=30",
        "--max-steps",
        "6",
        "--width",
        "96",
        "--height",
        "72",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let recs = records(&out);
    assert_eq!(recs.len(), 2, "{}", String::from_utf8_lossy(&out.stdout));
    for r in &recs {
        let steps = r["metrics"]["steps"].as_u64().expect("steps");
        assert_eq!(r["actions"].as_array().map(Vec::len), Some(steps as usize), "{r}");
        match r["stop_reason"].as_str() {
            Some("step_limit") => assert_eq!(steps, 6, "{r}"),
            Some("agent_stop") => assert!(steps <= 6, "{r}"),
            other => panic!("stop reason {other:?}: {r}"),
        }
    }
    assert!(
        recs.iter().any(|r| r["stop_reason"] == "step_limit"),
        "no episode ran to the limit: {recs:?}"
    );
}

#[test]
fn width_and_height_reach_the_world_s_config() {
    // An image size the world refuses proves the flag reached it (it was once ignored).
    let out = run(&["--episodes", "1", "--max-steps", "2", "--width", "4000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a 4000-pixel-wide camera ran: {err}");
    assert!(err.contains("4000"), "the error names the width: {err}");
    assert!(!err.contains("panicked"), "{err}");
}
