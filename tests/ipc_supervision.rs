//! Multi-process runtime with synthetic stages: real `trihelper run` processes, one child per
//! stage. Full episodes, kill -9 of each stage, a stage sleeping past its budget (and one that
//! misses most of its deadlines, which is warned about once), SIGINT, and no shared-memory
//! leftovers in any case.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

static N: AtomicU32 = AtomicU32::new(0);

/// The tests here spawn a whole process tree each; on a 2-core machine running them in parallel
/// makes stage timings (and so the step at which a kill or a miss lands) load-dependent. They run
/// one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn prefix() -> String {
    format!(
        "th{}_{}_",
        std::process::id(),
        100 + N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Files of a prefix in /dev/shm and under the iceoryx2 root folder.
fn leftovers(prefix: &str) -> Vec<PathBuf> {
    fn walk(dir: &std::path::Path, prefix: &str, out: &mut Vec<PathBuf>, depth: u32) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(e.path());
            } else if depth < 3 && e.path().is_dir() {
                walk(&e.path(), prefix, out, depth + 1);
            }
        }
    }
    let mut out = Vec::new();
    walk(std::path::Path::new("/dev/shm"), prefix, &mut out, 0);
    walk(std::path::Path::new("/tmp/iceoryx2"), prefix, &mut out, 0);
    out
}

struct RunOut {
    code: i32,
    records: Vec<serde_json::Value>,
    report: serde_json::Value,
    /// The run's log, shown when an assertion fails.
    stderr: String,
}

fn run(prefix: &str, args: &[&str]) -> RunOut {
    let out = Command::new(env!("CARGO_BIN_EXE_trihelper"))
        .args(["run", "--synthetic", "--prefix", prefix])
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("spawn trihelper run");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut lines: Vec<serde_json::Value> = stdout
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    assert!(!lines.is_empty(), "no JSON output; stderr:\n{stderr}");
    let report = lines.pop().unwrap();
    RunOut {
        code: out.status.code().unwrap_or(-1),
        records: lines,
        report,
        stderr: stderr.into_owned(),
    }
}

/// `runtime.budgets_ms` with `stage` at `ms` and the defaults elsewhere (the table is set whole).
fn budgets(stage: &str, ms: u32) -> String {
    let mut b = vec![
        ("environment", 25),
        ("perception", 15),
        ("mapping", 25),
        ("policy", 15),
        ("planner", 20),
    ];
    for e in &mut b {
        if e.0 == stage {
            e.1 = ms;
        }
    }
    let inner: Vec<String> = b.iter().map(|(k, v)| format!("{k} = {v}.0")).collect();
    format!("runtime.budgets_ms={{{}}}", inner.join(", "))
}

fn stage_events<'a>(report: &'a serde_json::Value, stage: &str) -> Vec<&'a serde_json::Value> {
    report["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["stage"] == stage)
        .collect()
}

#[test]
fn full_episodes_lockstep_leave_nothing_behind() {
    let _serial = serial();
    let p = prefix();
    let r = run(&p, &["--episodes", "2", "--max-steps", "25"]);
    assert_eq!(r.code, 0);
    assert_eq!(r.records.len(), 2);
    for rec in &r.records {
        assert_eq!(rec["actions"].as_array().unwrap().len(), 25);
        assert_eq!(rec["stop_reason"], "step_limit");
    }
    assert_eq!(r.report["steps"], 50);
    assert_eq!(r.report["episodes"], 2);
    for s in ["environment", "perception", "mapping", "policy", "planner"] {
        assert_eq!(r.report["stages"][s]["count"], 50, "{s}");
        assert_eq!(r.report["restarts"][s], 0);
    }
    // Lockstep is deterministic: a second run gives the same actions and outcome, episode by
    // episode.
    let r2 = run(&prefix(), &["--episodes", "2", "--max-steps", "25"]);
    assert_eq!(r.records.len(), r2.records.len());
    for (i, (a, b)) in r.records.iter().zip(&r2.records).enumerate() {
        for key in ["actions", "trajectory", "metrics", "stop_reason", "helpers"] {
            assert!(!a[key].is_null(), "episode {i}: the record has no {key}: {a}");
            assert_eq!(
                a[key], b[key],
                "episode {i}: {key} differs between two lockstep runs"
            );
        }
    }
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}

/// The 20-step episode of a `--kill` run finished whole, with `stage` restarted once.
fn assert_finished_after_restart(r: &RunOut, stage: &str, kill: &str) {
    assert_eq!(r.code, 0, "{kill}");
    assert_eq!(r.records.len(), 1, "{kill}: the episode must finish");
    assert_eq!(
        r.records[0]["actions"].as_array().unwrap().len(),
        20,
        "{kill}: {}\nlog:\n{}",
        r.records[0]["stop_reason"],
        r.stderr
    );
    assert_eq!(r.report["restarts"][stage], 1, "{kill}");
}

#[test]
fn killed_stages_are_restarted_and_the_episode_finishes() {
    let _serial = serial();
    let baseline = run(&prefix(), &["--max-steps", "20"]);
    for (i, stage) in ["environment", "perception", "mapping", "policy", "planner"]
        .iter()
        .enumerate()
    {
        let p = prefix();
        // A random step in 2..18 for each stage (printed on failure, so a failing draw can be
        // replayed with `trihelper run --synthetic --max-steps 20 --kill STAGE:STEP`).
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos() as usize);
        let step = 2 + (nanos / 1000 + 7 * i) % 16;
        let kill = format!("{stage}:{step}");
        eprintln!("killing {kill}");
        let r = run(&p, &["--max-steps", "20", "--kill", &kill]);
        assert_finished_after_restart(&r, stage, &kill);
        let ev = stage_events(&r.report, stage);
        // The SIGKILL races the stage's work on `step`: if the stage had already reported that
        // step, the crash can only surface on the next one.
        assert!(
            ev.iter()
                .any(|e| e["kind"] == "crash" && (e["step"] == step || e["step"] == step + 1)),
            "{kill}: {ev:?}"
        );
        assert!(r.records[0]["deadline_misses"][stage].as_u64().unwrap() >= 1);
        if *stage == "environment" {
            // The environment is replayed to the current step: the episode is unchanged.
            assert_eq!(r.records[0]["actions"], baseline.records[0]["actions"]);
        }
        assert!(leftovers(&p).is_empty(), "{kill}: {:?}", leftovers(&p));
    }
}

/// A stage that dies between two of its commands, after its upstream already published this
/// step's inputs, is restarted without them: its failure on that step must get the overrun
/// policy, not end the episode (the race behind the kill test's rare early ends).
#[test]
fn a_stage_restarted_without_its_inputs_does_not_end_the_episode() {
    let _serial = serial();
    for stage in ["environment", "perception", "mapping", "policy", "planner"] {
        let p = prefix();
        let kill = format!("{stage}:6:0:idle");
        let r = run(&p, &["--max-steps", "20", "--kill", &kill]);
        assert_finished_after_restart(&r, stage, &kill);
        let ev = stage_events(&r.report, stage);
        assert!(
            ev.iter().any(|e| e["kind"] == "crash" && e["step"] == 6),
            "{stage}: {ev:?}"
        );
        assert!(leftovers(&p).is_empty(), "{stage}: {:?}", leftovers(&p));
    }
}

#[test]
fn a_stage_sleeping_past_its_budget_gets_its_overrun_policy() {
    let _serial = serial();
    // Perception sleeps 80 ms on step 4 against a 20 ms budget: reuse_last, the episode goes on.
    let p = prefix();
    let r = run(
        &p,
        &[
            "--mode",
            "realtime",
            "--max-steps",
            "12",
            "--set",
            "runtime.step_deadline_ms=150",
            "--set",
            &budgets("perception", 20),
            "--fault-sleep",
            "perception:80:4:1",
        ],
    );
    assert_eq!(r.code, 0);
    let ev = stage_events(&r.report, "perception");
    assert!(
        ev.iter().any(|e| e["step"] == 4 && e["policy"] == "reuse_last"),
        "{ev:?}"
    );
    assert!(r.report["stages"]["perception"]["misses"].as_u64().unwrap() >= 1);
    assert_eq!(r.records.len(), 1);
    // The planner sleeping past its budget: the safe action (turn_left = 2) is executed instead.
    let r = run(
        &prefix(),
        &[
            "--mode",
            "realtime",
            "--max-steps",
            "12",
            "--set",
            "runtime.step_deadline_ms=150",
            "--set",
            &budgets("planner", 20),
            "--fault-sleep",
            "planner:80:5:1",
        ],
    );
    let ev = stage_events(&r.report, "planner");
    assert!(
        ev.iter().any(|e| e["step"] == 5 && e["policy"] == "safe_action"),
        "{ev:?}"
    );
    assert_eq!(r.records[0]["actions"][5], 2);
    // Lockstep counts the miss but waits and uses the output.
    let r = run(
        &prefix(),
        &[
            "--max-steps",
            "8",
            "--set",
            &budgets("mapping", 20),
            "--fault-sleep",
            "mapping:60:2:1",
        ],
    );
    let ev = stage_events(&r.report, "mapping");
    assert!(
        ev.iter()
            .any(|e| e["step"] == 2 && e["policy"] == "none" && e["lateness_ms"].as_f64().unwrap() > 20.0),
        "{ev:?}"
    );
    assert!(leftovers(&p).is_empty());
}

#[test]
fn a_stage_missing_most_of_its_deadlines_is_warned_about_once_per_run() {
    let _serial = serial();
    // The environment takes 40 ms every step against its 25 ms budget, as a slow external
    // renderer would: lockstep waits for it and counts each miss, and the default log filter
    // (errors only) shows none of them. Two episodes: one warning for the whole run.
    let r = run(
        &prefix(),
        &[
            "--episodes",
            "2",
            "--max-steps",
            "25",
            "--fault-sleep",
            "environment:40",
        ],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.records.len(), 2);
    assert!(r.report["stages"]["environment"]["misses"].as_u64().unwrap() >= 40);
    let warnings: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| l.starts_with("warning: the environment stage"))
        .collect();
    assert_eq!(warnings.len(), 1, "{}", r.stderr);
    let w = warnings[0];
    for needle in ["budget 25.0 ms", "runtime.budgets_ms.environment="] {
        assert!(w.contains(needle), "{w} should say {needle}");
    }
    let p50: f64 = w
        .split("observed p50 ")
        .nth(1)
        .and_then(|t| t.split(" ms").next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no observed p50 in {w}"));
    assert!(p50 >= 40.0, "{w}");
}

#[test]
fn sigint_stops_everything_and_leaves_no_shm() {
    let _serial = serial();
    let p = prefix();
    let mut child = Command::new(env!("CARGO_BIN_EXE_trihelper"))
        .args([
            "run",
            "--synthetic",
            "--prefix",
            &p,
            "--mode",
            "realtime",
            "--max-steps",
            "100000",
        ])
        .args(["--set", "runtime.step_deadline_ms=20"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let t0 = Instant::now();
    while leftovers(&p).len() < 10 && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!leftovers(&p).is_empty(), "the run never started");
    std::thread::sleep(Duration::from_millis(500));
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(st.success());
    let code = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s.code();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "run did not stop on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(code, Some(130));
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}
