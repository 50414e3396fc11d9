//! The built binary runs its main job from any working directory (issue #28 item 9): the
//! default configs and the prior table are compiled in, and the larger data is found by the
//! search of docs/install.md ("Running from any folder"), whose errors list the places looked in.
//! Every command here starts in a fresh temporary folder that holds nothing of the repository.

mod common;

use common::{exe, tmpdir};
use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The binary started in `dir`, with no data folder from the caller's environment.
fn in_folder(dir: &Path) -> Command {
    let mut c = Command::new(exe());
    c.current_dir(dir)
        .env_remove("TRIHELPER_DATA_DIR")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// The tests of this file take turns: each starts the stages of a whole pipeline (two of them
/// load the detector), and at once they would only slow each other down.
static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn turn() -> std::sync::MutexGuard<'static, ()> {
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `c` for at most `limit`; a run still going then is killed and fails the test.
fn output_within(mut c: Command, limit: Duration) -> (bool, String) {
    let mut child = c.spawn().expect("start trihelper");
    let mut stderr = child.stderr.take().expect("stderr");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("trihelper still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    (status.success(), reader.join().expect("stderr reader"))
}

fn have_detector_models() -> bool {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.join("models/detector/nanodet.onnx").is_file()
}

#[test]
fn eval_runs_from_a_fresh_folder() {
    let _turn = turn();
    let dir = tmpdir("any_folder_eval");
    let mut c = in_folder(&dir);
    c.args([
        "eval",
        "--quiet",
        "--episodes",
        "1",
        "--set",
        "world.max_steps=20",
        "--out",
        "out",
    ]);
    let (ok, err) = output_within(c, Duration::from_secs(120));
    assert!(ok, "eval failed outside the repository: {err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).expect("summary.json"))
            .expect("summary.json is JSON");
    assert_eq!(summary["episodes"], 1, "{summary}");
    let lines = std::fs::read_to_string(dir.join("out/episodes.jsonl")).expect("episodes.jsonl");
    assert_eq!(lines.lines().count(), 1);
    // The method file's layer applied: the config the run used is TriHelper's, from the binary.
    let cfg = std::fs::read_to_string(dir.join("out/config.toml")).expect("config.toml");
    assert!(cfg.contains("method = \"trihelper\""), "{cfg}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn run_external_gets_to_the_peer_wait_from_a_fresh_folder() {
    let _turn = turn();
    let dir = tmpdir("any_folder_external");
    let prefix = format!("th_anyfolder_{}_", std::process::id());
    let mut c = in_folder(&dir);
    c.args([
        "run",
        "--env",
        "external",
        "--perception",
        "coco",
        "--episodes",
        "1",
    ])
    .args(["--set", "runtime.external.connect_timeout_ms=300"])
    .args(["--set", &format!("runtime.external.prefix=\"{prefix}\"")]);
    let (ok, err) = output_within(c, Duration::from_secs(120));
    assert!(!ok, "no peer ever connects, so the run must fail: {err}");
    assert!(!err.contains("prior table"), "{err}");
    if have_detector_models() {
        // Every stage started: the only thing missing is the peer.
        assert!(
            err.contains("no environment peer connected") && err.contains(&prefix),
            "{err}"
        );
        assert!(!err.contains("No such file"), "{err}");
    } else {
        // Without the models, the error lists the places looked in, the source tree included.
        let places = [
            "(install prefix)",
            "(source tree)",
            "(working directory)",
            "fetch_models.sh --detector",
            "TRIHELPER_DATA_DIR",
        ];
        assert!(err.contains("models/detector (nanodet.onnx) not found"), "{err}");
        for p in places {
            assert!(err.contains(p), "{p} missing from: {err}");
        }
        eprintln!("no detector models: checked the error instead of the peer wait");
    }
    // A stage that fails at start-up leaves the peer prefix's iceoryx2 management file behind
    // (the supervisor cleans its own prefix only); this test's prefix is its own, so remove it.
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `trihelper run` with the real detector for one short episode in `dir`, with `extra` args and
/// environment; it must fail, and its stderr is returned.
fn failing_coco_run(dir: &Path, extra: &[&str], data_dir: Option<&Path>) -> String {
    let mut c = in_folder(dir);
    c.args([
        "run",
        "--perception",
        "coco",
        "--furniture",
        "procedural",
        "--episodes",
        "1",
    ])
    .args(["--set", "world.max_steps=5"])
    .args(extra);
    if let Some(d) = data_dir {
        c.env("TRIHELPER_DATA_DIR", d);
    }
    let (ok, err) = output_within(c, Duration::from_secs(120));
    assert!(!ok, "the run must fail: {err}");
    err
}

#[test]
fn model_errors_name_the_places_looked_in() {
    let _turn = turn();
    let dir = tmpdir("any_folder_models");
    // A model folder set in the config is the only place looked in, relative to the working
    // directory, and the error names it with its key.
    let err = failing_coco_run(&dir, &["--set", "perception.coco.model_dir=no/such/dir"], None);
    let want = dir.join("no/such/dir/nanodet.onnx");
    assert!(
        err.contains(&format!("{} ([perception.coco] model_dir)", want.display())),
        "{err}"
    );
    assert!(err.contains("fetch_models.sh --detector"), "{err}");
    // TRIHELPER_DATA_DIR comes before the source tree: an unusable model there is the one
    // tried, and the error names its path.
    let data = dir.join("data");
    std::fs::create_dir_all(data.join("models/detector")).expect("mkdir");
    std::fs::write(data.join("models/detector/nanodet.onnx"), b"not an ONNX model").expect("write");
    let err = failing_coco_run(&dir, &[], Some(&data));
    let bad = data.join("models/detector/nanodet.onnx");
    assert!(err.contains(&bad.display().to_string()), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}
