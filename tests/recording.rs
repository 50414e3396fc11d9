//! Record and replay across processes on the embedded hm3d-v2 world: two lockstep recordings of
//! the same episodes are identical, a replay through the stage processes reproduces every
//! downstream message, a different run is found and named, a killed recorder leaves a readable
//! file, and a reader outside the project (Python's `mcap`) sees the channels and schemas.

mod common;

use common::{exe, tmpdir};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn trihelper(args: &[&str]) -> Output {
    Command::new(exe())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("start trihelper")
}

fn record(file: &Path, extra: &[&str]) {
    let f = file.to_str().unwrap();
    let mut args = vec![
        "run",
        "--episodes",
        "2",
        "--set",
        "world.max_steps=40",
        "--record",
        f,
    ];
    args.extend_from_slice(extra);
    let o = trihelper(&args);
    assert!(
        o.status.success(),
        "run --record failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn last_json(o: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text.lines().last().unwrap_or_default();
    serde_json::from_str(line).unwrap_or_else(|e| {
        panic!(
            "last stdout line is not JSON ({e}): {line}\nstderr: {}",
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

#[test]
fn record_twice_and_replay_are_identical_and_a_different_run_is_named() {
    let d = tmpdir("recording");
    let (a, b, c) = (d.join("a.mcap"), d.join("b.mcap"), d.join("c.mcap"));
    record(&a, &[]);
    record(&b, &[]);
    // An existing file is never overwritten.
    let o = trihelper(&["run", "--episodes", "1", "--record", a.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("exists"));

    let o = trihelper(&["replay", a.to_str().unwrap(), "--against", b.to_str().unwrap()]);
    let v = last_json(&o);
    assert!(
        o.status.success() && v["identical"] == true,
        "record A != record B: {v}"
    );
    assert!(v["compared"]["/th/action"][0].as_u64().unwrap_or(0) > 10);

    let o = trihelper(&["replay", a.to_str().unwrap()]);
    let v = last_json(&o);
    assert!(
        o.status.success() && v["identical"] == true,
        "replay(A) != A: {v}"
    );
    assert_eq!(v["exact"], true);
    for stream in [
        "/th/seg",
        "/th/map",
        "/th/goal",
        "/th/action",
        "/th/command",
        "/th/obs",
    ] {
        let (n, eq) = (
            v["compared"][stream][0].as_u64(),
            v["compared"][stream][1].as_u64(),
        );
        assert!(n.unwrap_or(0) > 0 && n == eq, "{stream}: {v}");
    }

    // Another episode length: the first divergence is named, and the exit code says so.
    record(&c, &["--set", "world.max_steps=30"]);
    let o = trihelper(&["replay", a.to_str().unwrap(), "--against", c.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let v = last_json(&o);
    let first = &v["first_divergence"];
    assert!(first["stream"].is_string() && first["field"].is_string(), "{v}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("first divergence"));

    // A reader outside the project.
    if let Some(py) = python_with_mcap(th_extras::test_name!()) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_recording.py");
        let o = Command::new(&py)
            .arg(&script)
            .arg(&a)
            .output()
            .expect("run python");
        assert!(
            o.status.success(),
            "python: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("python JSON");
        assert_eq!(v["profile"], "trihelper");
        assert_eq!(v["channels"]["/camera/rgb"]["schema"], "foxglove.RawImage");
        assert_eq!(v["channels"]["/camera/rgb"]["schema_encoding"], "protobuf");
        assert_eq!(v["channels"]["/th/obs"]["schema"], "th::Observation.v1");
        assert_eq!(v["channels"]["/th/action"]["message_encoding"], "x-trihelper-raw");
        assert_eq!(v["camera"]["width"], 640);
        assert_eq!(v["camera"]["encoding"], "rgb8");
        let info = last_json(&trihelper(&["replay", a.to_str().unwrap(), "--info"]));
        for (topic, n) in info["log"]["messages"].as_object().expect("counts") {
            assert_eq!(&v["counts"][topic], n, "count of {topic}");
        }
        assert_eq!(v["counts"]["/camera/rgb"], v["counts"]["/th/obs"]);
        assert_eq!(v["counts"]["/camera/depth"], v["counts"]["/th/obs"]);
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The Python interpreter with the `mcap` package: `TRIHELPER_PYTHON`, else `python3` if it can
/// import it. Without one, the Python part of `test` is skipped (listed at exit; a failure under
/// `TRIHELPER_REQUIRE_EXTRAS=1`, which `.ci/run` exports with `TRIHELPER_PYTHON`).
fn python_with_mcap(test: &str) -> Option<std::path::PathBuf> {
    let py: std::path::PathBuf =
        std::env::var_os("TRIHELPER_PYTHON").map_or_else(|| "python3".into(), Into::into);
    let ok = Command::new(&py)
        .args(["-c", "import mcap, zstandard"])
        .output()
        .is_ok_and(|o| o.status.success());
    th_extras::need(th_extras::PYTHON, ok, &format!("{test} (its Python reader)")).then_some(py)
}

#[test]
fn a_killed_recording_is_read_to_its_last_chunk_and_replayed() {
    let d = tmpdir("rec_kill");
    let f = d.join("k.mcap");
    let mut child = Command::new(exe())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "run",
            "--episodes",
            "4",
            "--set",
            "world.max_steps=60",
            "--record",
        ])
        .arg(&f)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start run");
    // After the first finished episode, give the second one a moment, then SIGKILL.
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().and_then(|l| l.ok()).unwrap_or_default();
    assert!(first.contains("episode_id"), "no episode finished: {first}");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    child.kill().expect("SIGKILL");
    let _ = child.wait();

    let info = last_json(&trihelper(&["replay", f.to_str().unwrap(), "--info"]));
    assert!(info["log"]["truncated"].is_string(), "{info}");
    let complete = info["log"]["episodes"]
        .as_array()
        .map(|e| e.iter().filter(|e| e["complete"] == true).count())
        .unwrap_or(0);
    assert!(complete >= 1, "{info}");
    let o = trihelper(&["replay", f.to_str().unwrap()]);
    let v = last_json(&o);
    assert!(o.status.success() && v["identical"] == true, "{v}");
    assert_eq!(v["episodes"].as_u64(), Some(complete as u64));
    if let Some(py) = python_with_mcap(th_extras::test_name!()) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_recording.py");
        let o = Command::new(&py)
            .arg(&script)
            .arg(&f)
            .arg("--truncated")
            .output()
            .expect("python");
        assert!(
            o.status.success(),
            "python: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("python JSON");
        assert!(v["counts"]["/th/action"].as_u64().unwrap_or(0) > 10, "{v}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_logs_and_a_realtime_log_get_clear_answers() {
    let d = tmpdir("rec_bad");
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    for args in [
        vec!["replay", junk.to_str().unwrap()],
        vec!["bench", "replay", junk.to_str().unwrap()],
    ] {
        let o = trihelper(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("not a TriHelper-RT recording") && err.contains("junk.mcap"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let missing = d.join("missing.mcap");
    let o = trihelper(&["replay", missing.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.mcap"));

    // A subset recording cannot be replayed: the missing stream is named.
    let sub = d.join("sub.mcap");
    let o = trihelper(&[
        "run",
        "--episodes",
        "1",
        "--set",
        "world.max_steps=10",
        "--record",
        sub.to_str().unwrap(),
        "--record-streams",
        "action,seg",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = trihelper(&["replay", sub.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no `obs` stream"), "{err}");

    // A realtime recording: replayed in lockstep it is compared as far as it can be.
    let rt = d.join("rt.mcap");
    let o = trihelper(&[
        "run",
        "--episodes",
        "1",
        "--mode",
        "realtime",
        "--set",
        "world.max_steps=25",
        "--record",
        rt.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = trihelper(&["replay", rt.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not bit-exact"));
    let v = last_json(&o);
    assert_eq!(v["exact"], false);
    assert!(v["compared"]["/th/action"][0].as_u64().unwrap_or(0) > 0, "{v}");

    // Deadline benchmarking on the log: the last line is the report.
    let o = trihelper(&["bench", "replay", rt.to_str().unwrap(), "--period-ms", "100"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = last_json(&o);
    assert_eq!(v["mode"], "realtime");
    assert!(
        v["steps"].as_u64().unwrap_or(0) > 0 && v["step"]["p99_ms"].is_number(),
        "{v}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
