//! Determinism of the in-process runtimes: the sequential runner and the crossbeam lockstep
//! runner give identical actions and metrics on the same episodes.

use super::{SequentialRunner, ThreadedRunner};
use crate::config::Mode;
use crate::episode::EpisodeRunner;
use crate::record::EpisodeRecord;
use crate::testing::tiny_config;

fn run_all(r: &mut dyn EpisodeRunner, n: usize) -> Vec<EpisodeRecord> {
    let mut out = Vec::new();
    let idx: Vec<usize> = (0..n).collect();
    r.run(&idx, &mut |rec| {
        out.push(rec);
        Ok(())
    })
    .unwrap();
    out
}

#[test]
fn sequential_and_threaded_lockstep_agree() {
    let dir = std::env::temp_dir().join(format!("th-inproc-{}", std::process::id()));
    let cfg = tiny_config(&dir, 2, 60).unwrap();
    let mut seq = SequentialRunner::new(&cfg).unwrap();
    let a = run_all(&mut seq, 2);
    let mut thr = ThreadedRunner::new(&cfg).unwrap();
    let b = run_all(&mut thr, 2);
    assert_eq!(a.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert!(!x.actions.is_empty());
        assert_eq!(x.actions, y.actions, "episode {}", x.index);
        assert_eq!(x.metrics, y.metrics);
        assert_eq!(x.stop_reason, y.stop_reason);
        assert_eq!(x.trajectory, y.trajectory);
        assert_eq!(x.helpers, y.helpers);
        assert!(x.latency.contains_key("mapping") && x.latency.contains_key("step"));
    }
    // The agent does something: not only turning in place.
    assert!(
        a.iter().any(|r| r.actions.contains(&1)),
        "no forward step at all: {:?}",
        a[0].actions
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn realtime_mode_runs_and_counts_misses() {
    let dir = std::env::temp_dir().join(format!("th-inproc-rt-{}", std::process::id()));
    let mut cfg = tiny_config(&dir, 1, 20).unwrap();
    cfg.runtime.mode = Mode::Realtime;
    cfg.runtime.step_deadline_ms = 200.0;
    // A budget nobody can meet: every mapping step misses and reuses the last map (or, at the
    // first step, falls back to the safe action).
    cfg.runtime.budgets_ms.mapping = 0.001;
    let mut thr = ThreadedRunner::new(&cfg).unwrap();
    let r = run_all(&mut thr, 1);
    assert_eq!(r[0].actions.len() as u32, r[0].metrics.steps);
    assert!(r[0].deadline_misses["mapping"] > 0, "{:?}", r[0].deadline_misses);
    let _ = std::fs::remove_dir_all(dir);
}
