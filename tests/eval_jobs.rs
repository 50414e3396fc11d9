//! `trihelper eval --jobs N` gives the same results as one worker in lockstep, for the
//! sequential and the multi-process transports, and a rerun resumes it.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};

const EPISODES: u32 = 6;
const MAX_STEPS: u32 = 40;

fn eval_jobs(out: &Path, transport: &str, jobs: u32) -> std::process::Output {
    Command::new(exe())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["eval", "--quiet", "--mode", "lockstep", "--transport", transport])
        .args(["--episodes", &EPISODES.to_string(), "--jobs", &jobs.to_string()])
        .args(["--set", &format!("world.max_steps={MAX_STEPS}"), "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .expect("start trihelper eval")
}

fn ok(o: &std::process::Output, what: &str) {
    assert!(
        o.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn two_workers_equal_one_on_both_transports() {
    let root = tmpdir("jobs");
    let one = root.join("seq1");
    ok(&eval_jobs(&one, "sequential", 1), "sequential --jobs 1");
    let reference = by_index(lines(&one));
    assert_eq!(reference.len(), EPISODES as usize);
    for (transport, jobs) in [("sequential", 2), ("sequential", 3), ("ipc", 2)] {
        let out = root.join(format!("{transport}{jobs}"));
        ok(
            &eval_jobs(&out, transport, jobs),
            &format!("{transport} --jobs {jobs}"),
        );
        let got = by_index(lines(&out));
        assert_eq!(
            got.len(),
            reference.len(),
            "{transport} --jobs {jobs}: episode count"
        );
        for (a, b) in got.iter().zip(&reference) {
            assert_eq!(a, b, "{transport} --jobs {jobs}: episode {} differs", b["index"]);
        }
        assert_eq!(summary(&out), summary(&one), "{transport} --jobs {jobs}: summary");
    }
    // A rerun of a finished folder runs nothing and keeps every line.
    let again = eval_jobs(&root.join("sequential2"), "sequential", 2);
    ok(&again, "rerun");
    assert_eq!(lines(&root.join("sequential2")).len(), EPISODES as usize);
    let _ = std::fs::remove_dir_all(&root);
}
