//! `trihelper soak` checks its own shared memory only: an iceoryx2-style entry that another user
//! creates in `/dev/shm` while the soak runs is reported as foreign and does not fail the soak,
//! while the soak still sees its own entries during the run and none at the end.

mod common;
use common::*;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

#[test]
fn a_foreign_shm_entry_during_a_soak_does_not_fail_it() {
    let mut child = Command::new(exe())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["soak", "--mode", "lockstep", "--steps", "60"])
        .args(["--set", "world.max_steps=4"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start trihelper soak");
    // The soak prints a progress line every 5 episodes: the first one means it is running, past
    // its start count. Another user's entry appears then and stays until after the end count.
    let foreign =
        std::path::Path::new("/dev/shm").join(format!("iox2_foreign_soak_test_{}", std::process::id()));
    let mut err = String::new();
    let mut reader = BufReader::new(child.stderr.take().expect("stderr"));
    let mut line = String::new();
    while reader.read_line(&mut line).expect("read stderr") > 0 {
        err.push_str(&line);
        let progress = line.starts_with("soak: ");
        line.clear();
        if progress && !foreign.exists() {
            std::fs::write(&foreign, b"foreign").expect("create a foreign /dev/shm entry");
        }
    }
    let out = child.wait_with_output().expect("wait soak");
    let created = foreign.exists();
    let _ = std::fs::remove_file(&foreign);
    assert!(created, "the soak printed no progress line: {err}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "soak failed: {stdout}\n{err}");
    let last: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a JSON line")).expect("JSON last line");
    assert_eq!(last["checks"]["own_shm_seen_during_run"], true, "{last}");
    assert_eq!(last["checks"]["own_shm_gone"], true, "{last}");
    let foreign_counts = &last["foreign_shm_entries"];
    assert!(
        foreign_counts[1].as_u64() > foreign_counts[0].as_u64(),
        "the foreign entry is not counted apart: {last}"
    );
}
