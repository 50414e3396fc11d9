//! Helpers shared by the crash and storage tests: run `trihelper eval`, read its outputs, and
//! compare them without the fields that measure time (latencies, deadline statistics).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

pub fn exe() -> PathBuf {
    std::env::var_os("TRIHELPER_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_trihelper")))
}

/// The eval command of these tests: a few short lockstep episodes of the embedded world, run
/// by the multi-process runtime (the main job's transport).
pub fn eval_cmd(out: &Path, episodes: u32, max_steps: u32) -> Command {
    let mut c = Command::new(exe());
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["eval", "--quiet", "--mode", "lockstep", "--episodes"])
        .arg(episodes.to_string())
        .args(["--set", &format!("world.max_steps={max_steps}"), "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

pub fn eval(out: &Path, episodes: u32, max_steps: u32) -> Output {
    eval_cmd(out, episodes, max_steps)
        .output()
        .expect("start trihelper eval")
}

/// `summary.json` without the deadline statistics (wall-clock measurements).
pub fn summary(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("read summary.json");
    let mut v: serde_json::Value = serde_json::from_str(&text).expect("parse summary.json");
    v.as_object_mut().map(|o| o.remove("deadlines"));
    v
}

/// The episode lines, each parsed (a torn or bad line fails the test) and holding its action
/// sequence, without their timing fields, in file order.
pub fn lines(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap_or_default();
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "episodes.jsonl ends in a torn line"
    );
    text.lines()
        .enumerate()
        .map(|(n, l)| {
            let mut v: serde_json::Value =
                serde_json::from_str(l).unwrap_or_else(|e| panic!("line {} is not JSON ({e}): {l}", n + 1));
            // The comparisons below rest on the action sequence being in the line.
            let actions = v["actions"].as_str().unwrap_or_default();
            assert!(
                !actions.is_empty() && actions.len() as u64 == v["steps"].as_u64().unwrap_or(0),
                "line {} has no action sequence of `steps` letters: {l}",
                n + 1
            );
            if let Some(o) = v.as_object_mut() {
                o.remove("latency");
                o.remove("deadline_misses");
            }
            v
        })
        .collect()
}

/// Lines sorted by episode index.
pub fn by_index(mut v: Vec<serde_json::Value>) -> Vec<serde_json::Value> {
    v.sort_by_key(|l| l["index"].as_u64().unwrap_or(u64::MAX));
    v
}

pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th_test_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test folder");
    d
}
