//! Chaos on the main job: `trihelper eval` (multi-process runtime, lockstep) is SIGKILLed at
//! random moments many times and resumed each time; the final `summary.json` and episode lines
//! must equal an uninterrupted run's, with no duplicate, missing or torn line, and the killed
//! runs' stage processes and shared memory must be gone. At least one kill must land after some
//! but not all episodes finished, and the run after it must keep those lines byte for byte
//! (their latency fields included, which a rerun would change): it resumed instead of starting
//! over. The kill times come from a seeded generator (`CHAOS_SEED` to choose another seed; it is
//! printed on failure).

mod common;
use common::*;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

const EPISODES: u32 = 4;
const MAX_STEPS: u32 = 60;
const KILLS: usize = 8;

/// splitmix64: deterministic kill times.
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Processes whose command line mentions `needle` (a killed run's iceoryx2 prefix).
fn processes_with(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
            if cmd.contains(needle) && cmd.contains("stage") {
                found.push(cmd);
            }
        }
    }
    found
}

fn shm_entries_with(needle: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(needle))
        .collect()
}

/// The raw `episodes.jsonl` of `dir` ("" when absent).
fn raw(dir: &std::path::Path) -> String {
    std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap_or_default()
}

/// 1 when a kill left `before` (some but not all episodes) and the run after it (which ended
/// as `after`) kept those lines byte for byte and added to them, 0 when there was nothing to
/// check. A run killed before it added a line proves nothing: `before` stays pending.
fn kept(pending: &mut Option<String>, now: &str, seed: u64, after: &str) -> usize {
    let Some(before) = pending.take() else { return 0 };
    assert!(
        now.starts_with(&before),
        "seed {seed}: the run after a kill ({after}) rewrote the episodes the kill left instead \
         of resuming from them:\nbefore:\n{before}\nafter:\n{now}"
    );
    if now.len() == before.len() {
        *pending = Some(before);
        return 0;
    }
    1
}

#[test]
fn killed_and_resumed_eval_equals_an_uninterrupted_run() {
    let seed: u64 = std::env::var("CHAOS_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261217);
    let root = tmpdir("chaos");
    let reference = root.join("reference");
    let t0 = Instant::now();
    let r = eval(&reference, EPISODES, MAX_STEPS);
    assert!(
        r.status.success(),
        "reference run failed: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let wall = t0.elapsed();

    let chaos = root.join("chaos");
    let mut rng = seed;
    let (mut kills, mut attempts, mut pids) = (0usize, 0usize, Vec::new());
    // The raw episodes.jsonl a kill left with 1..N-1 finished episodes, until the next run ends.
    let mut partial: Option<String> = None;
    // Kills that left 1..N-1 episodes and whose following run kept them.
    let mut resumed = 0usize;
    while kills < KILLS || resumed == 0 {
        attempts += 1;
        assert!(
            attempts < 6 * KILLS,
            "seed {seed}: the run keeps finishing before its kill, or no kill left some but not \
             all episodes finished ({resumed} resumed after {kills} kills)"
        );
        // Anywhere from start-up to the end of a whole run: start-up, mid-episode, the append
        // of a line, the final summary and pictures.
        let after = Duration::from_millis(100 + next(&mut rng) % (wall.as_millis() as u64).max(200));
        let mut child = eval_cmd(&chaos, EPISODES, MAX_STEPS)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start eval");
        pids.push(child.id());
        let t = Instant::now();
        let mut finished = false;
        while t.elapsed() < after {
            if child.try_wait().expect("wait").is_some() {
                finished = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if finished {
            resumed += kept(&mut partial, &raw(&chaos), seed, "finished");
            // It finished before its kill time: start over from an empty folder now and then,
            // so kills keep landing in every phase.
            let _ = std::fs::remove_dir_all(&chaos);
            partial = None;
            continue;
        }
        child.kill().expect("SIGKILL eval");
        child.wait().expect("reap eval");
        kills += 1;
        let now = raw(&chaos);
        resumed += kept(&mut partial, &now, seed, "killed");
        let done = now.lines().count();
        if partial.is_none() && (1..EPISODES as usize).contains(&done) {
            partial = Some(now);
        }
        // Whatever the kill left must be readable: complete lines, parseable, no duplicates.
        let ls = lines(&chaos);
        let idx: Vec<u64> = ls.iter().filter_map(|l| l["index"].as_u64()).collect();
        let set: BTreeSet<u64> = idx.iter().copied().collect();
        assert_eq!(
            set.len(),
            idx.len(),
            "seed {seed}, kill {kills}: duplicate episode lines {idx:?}"
        );
    }
    let last = eval(&chaos, EPISODES, MAX_STEPS);
    assert!(
        last.status.success(),
        "seed {seed}: the final resume failed: {}",
        String::from_utf8_lossy(&last.stderr)
    );
    resumed += kept(&mut partial, &raw(&chaos), seed, "final");
    assert!(
        resumed >= 1,
        "seed {seed}: no resume from a partial run was checked"
    );
    assert_eq!(
        summary(&chaos),
        summary(&reference),
        "seed {seed}: summaries differ after {kills} kills"
    );
    let (a, b) = (lines(&chaos), lines(&reference));
    assert_eq!(
        a.len(),
        EPISODES as usize,
        "seed {seed}: {} lines, want {EPISODES}",
        a.len()
    );
    assert_eq!(by_index(a), by_index(b), "seed {seed}: episode lines differ");

    // The killed runs left nothing running and nothing in shared memory (the next run's janitor
    // removes a dead run's files; its stage processes die with their parent).
    std::thread::sleep(Duration::from_millis(500));
    for pid in pids {
        let prefix = format!("th{pid}_");
        assert!(
            processes_with(&prefix).is_empty(),
            "stage processes of killed run {pid} still run"
        );
        assert!(
            shm_entries_with(&prefix).is_empty(),
            "shared memory of killed run {pid} left behind"
        );
        let tmp_left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .collect();
        assert!(
            tmp_left.is_empty(),
            "temporary files of killed run {pid} left behind: {tmp_left:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&root);
}
