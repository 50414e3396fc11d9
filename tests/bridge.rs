//! The external-environment bridge end to end: the Python peer package (`bridges/python`)
//! drives the multi-process agent started with `--env external`.
//!
//! Needs a Python with `iceoryx2==0.10.0`, `numpy` and `mcap` (`TRIHELPER_PYTHON`, which
//! `.ci/run` sets and then must import them, else `python3` if it does) and the detector models of
//! `scripts/fetch_models.sh --detector` (the peer sends no ground truth, so the agent runs the
//! real detector). Without them each test is skipped (listed at exit; a failure under
//! `TRIHELPER_REQUIRE_EXTRAS=1`, which `.ci/run` exports).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Each test starts agents that load the detector and the furniture catalog. Five at once on a
/// 2-core machine once kept an environment stage from starting within the 30 s start-up wait
/// (CI), so the tests take turns.
static TURN: Mutex<()> = Mutex::new(());

fn my_turn() -> MutexGuard<'static, ()> {
    TURN.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trihelper"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Whether the detector files are there for `test` (a skip, or a failure in CI, when not).
fn have_models(test: &str) -> bool {
    th_extras::need(th_extras::DETECTOR, th_extras::detector_models_present(), test)
}

/// The Python that runs the peers, with `bridges/python` on its path: `TRIHELPER_PYTHON`, else
/// `python3`, if it imports the peer's packages (a skip, or a failure in CI, when not).
fn python(test: &str) -> Option<Command> {
    let named = std::env::var_os("TRIHELPER_PYTHON").map(PathBuf::from);
    let exe = named.clone().unwrap_or_else(|| "python3".into());
    let ok = Command::new(&exe)
        .args(["-c", "import iceoryx2, numpy, mcap"])
        .output()
        .is_ok_and(|o| o.status.success());
    // A Python named on purpose must work.
    assert!(
        ok || named.is_none(),
        "TRIHELPER_PYTHON={} cannot import iceoryx2, numpy and mcap: pip install './bridges/python[replay]'",
        exe.display()
    );
    if !th_extras::need(th_extras::PYTHON, ok, test) {
        return None;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut c = Command::new(exe);
    c.current_dir(root).env("PYTHONPATH", root.join("bridges/python"));
    Some(c)
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th-bridge-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A prefix no other test or run uses; its files in /dev/shm are removed when dropped.
struct Prefix(String);

impl Drop for Prefix {
    fn drop(&mut self) {
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.0) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

impl std::ops::Deref for Prefix {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

fn prefix(tag: &str) -> Prefix {
    Prefix(format!("thb_{tag}_{}_", std::process::id()))
}

fn episode_lines(out: &Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.starts_with('{') && l.contains("\"episode_id\""))
        .map(|l| serde_json::from_str(l).expect("an episode JSON line"))
        .collect()
}

fn wait_with_timeout(mut child: Child, limit: Duration) -> Output {
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "a peer ran past {limit:?}; its stderr: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

const COMMON: [&str; 8] = [
    "--perception",
    "coco",
    "--set",
    "world.max_steps=24",
    "--set",
    "world.seed=5",
    // A stage start slowed by a busy machine is not what these tests check.
    "--set",
    "runtime.ipc.reset_timeout_ms=90000",
];

fn external_run(prefix: &str, episodes: usize, extra: &[&str]) -> Output {
    bin()
        .args(["run", "--env", "external", "--episodes", &episodes.to_string()])
        .args(COMMON)
        .args(["--set", &format!("runtime.external.prefix=\"{prefix}\"")])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn the_python_replay_peer_drives_the_agent_like_the_builtin_world() {
    let _turn = my_turn();
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let Some(mut py) = python(th_extras::test_name!()) else {
        return;
    };
    let d = tmpdir("replay");
    let rec = d.join("builtin.mcap");
    let actions = d.join("actions.json");

    // 1. The built-in world, recorded.
    let builtin = bin()
        .args(["run", "--episodes", "2"])
        .args(COMMON)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        builtin.status.success(),
        "{}",
        String::from_utf8_lossy(&builtin.stderr)
    );

    // 2. The same frames served by the Python peer to an agent with --env external.
    let p = prefix("replay");
    let peer = py
        .arg("bridges/python/examples/replay_peer.py")
        .arg(&rec)
        .args(["--prefix", &*p, "--timeout", "60", "--actions-out"])
        .arg(&actions)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let external = external_run(&p, 2, &[]);
    let peer = wait_with_timeout(peer, Duration::from_secs(90));
    let external_err = String::from_utf8_lossy(&external.stderr);
    assert!(external.status.success(), "{external_err}");
    assert!(
        peer.status.success(),
        "peer: {}",
        String::from_utf8_lossy(&peer.stderr)
    );

    // Step for step: the actions the peer received are the ones the planner chose on the
    // built-in world, for both episodes.
    let a: serde_json::Value = serde_json::from_slice(&std::fs::read(&actions).unwrap()).unwrap();
    assert_eq!(a["stop_reason"], "end");
    let eps = a["episodes"].as_array().unwrap();
    assert_eq!(eps.len(), 2);
    for e in eps {
        let recorded = e["recorded"].as_array().unwrap();
        assert!(!recorded.is_empty(), "{e}");
        assert_eq!(e["received"], e["recorded"], "episode {}", e["episode_id"]);
    }

    // The two runs' episode records agree: ids, actions, stop reasons and the metrics the peer
    // forwarded from the recording.
    let (b, x) = (episode_lines(&builtin), episode_lines(&external));
    assert_eq!(b.len(), 2);
    assert_eq!(x.len(), 2);
    for (b, x) in b.iter().zip(&x) {
        for k in ["episode_id", "actions", "stop_reason", "category", "helpers"] {
            assert_eq!(b[k], x[k], "field {k}: built-in {b}\nexternal {x}");
        }
        let (mb, mx) = (&b["metrics"], &x["metrics"]);
        for k in [
            "success",
            "steps",
            "stop_called",
            "spl",
            "soft_spl",
            "dtg",
            "start_dtg",
        ] {
            assert_eq!(mb[k], mx[k], "metric {k}: built-in {mb}\nexternal {mx}");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_peer_that_never_connects_is_a_clear_error() {
    let _turn = my_turn();
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let p = prefix("never");
    let out = external_run(&p, 1, &["--set", "runtime.external.connect_timeout_ms=1500"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "ran without a peer: {err}");
    assert!(err.contains("no environment peer connected"), "{err}");
    assert!(err.contains(&*p), "the message names the prefix: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_peer_dying_mid_episode_fails_that_episode_and_a_new_peer_serves_the_next() {
    let _turn = my_turn();
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let Some(mut py1) = python(th_extras::test_name!()) else {
        return;
    };
    let Some(mut py2) = python(th_extras::test_name!()) else {
        return;
    };
    let p = prefix("die");
    let first = py1
        .args([
            "tests/python/faulty_peer.py",
            "--prefix",
            &*p,
            "--mode",
            "die",
            "--after",
            "4",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let agent = bin()
        .args(["run", "--env", "external", "--episodes", "2"])
        .args(COMMON)
        .args(["--set", &format!("runtime.external.prefix=\"{}\"", &*p)])
        .args(["--set", "runtime.external.reply_timeout_ms=1500"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let first = wait_with_timeout(first, Duration::from_secs(60));
    assert_eq!(
        first.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    // The replacement peer comes up while the agent waits for episode 1's peer.
    let second = py2
        .args([
            "tests/python/faulty_peer.py",
            "--prefix",
            &*p,
            "--mode",
            "die",
            "--after",
            "1000",
        ])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait_with_timeout(agent, Duration::from_secs(120));
    let _ = wait_with_timeout(second, Duration::from_secs(30));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let eps = episode_lines(&out);
    assert_eq!(eps.len(), 2, "{}", String::from_utf8_lossy(&out.stdout));
    assert_eq!(eps[0]["stop_reason"], "failed", "{}", eps[0]);
    assert_eq!(eps[0]["metrics"]["steps"], 3, "{}", eps[0]);
    assert_ne!(eps[1]["stop_reason"], "failed", "{}", eps[1]);
    assert!(err.contains("did not answer"), "{err}");
    assert!(err.contains("1 unanswered commands"), "the run counts it: {err}");
}

#[test]
fn malformed_observations_fail_their_episode_with_the_field_named() {
    let _turn = my_turn();
    if !have_models(th_extras::test_name!()) {
        return;
    }
    for (mode, says) in [
        ("nan_pose", "pose field `x` is NaN"),
        ("big_width", "outside 1x1..=640x480"),
        ("bad_goal", "`goal` 99 is not a goal category"),
        ("wrong_size", "differs from the camera"),
    ] {
        let Some(mut py) = python(th_extras::test_name!()) else {
            return;
        };
        let p = prefix(mode);
        let peer = py
            .args([
                "tests/python/faulty_peer.py",
                "--prefix",
                &*p,
                "--mode",
                mode,
                "--after",
                "2",
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let out = external_run(&p, 2, &[]);
        let peer = wait_with_timeout(peer, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{mode}: {err}");
        assert!(
            peer.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&peer.stderr)
        );
        assert!(!err.contains("panicked"), "{mode}: {err}");
        assert!(err.contains(says), "{mode}: the error names the field: {err}");
        assert!(
            err.contains("1 malformed answers"),
            "{mode}: the run counts it: {err}"
        );
        let eps = episode_lines(&out);
        assert_eq!(eps.len(), 2, "{mode}");
        assert_eq!(eps[0]["stop_reason"], "failed", "{mode}: {}", eps[0]);
        assert_ne!(eps[1]["stop_reason"], "failed", "{mode}: {}", eps[1]);
    }
}

#[test]
fn the_python_package_tests_pass() {
    let _turn = my_turn();
    let Some(mut py) = python(th_extras::test_name!()) else {
        return;
    };
    let out = py
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("bridges/python"))
        .args(["-m", "unittest", "discover", "-s", "tests", "-v"])
        .env("TRIHELPER_BIN", env!("CARGO_BIN_EXE_trihelper"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
