//! Lockstep with every real stage in its own process gives the same actions and metrics as the
//! sequential in-process reference, also when the environment process is killed mid-episode
//! (it is replayed to the current step).

use std::path::PathBuf;
use trihelper_runtime::episode::EpisodeRunner;
use trihelper_runtime::inproc::SequentialRunner;
use trihelper_runtime::record::EpisodeRecord;
use trihelper_runtime::supervisor::{KillAt, MultiProcessRunner};

fn records(r: &mut dyn EpisodeRunner, idx: &[usize]) -> Vec<EpisodeRecord> {
    let mut out = Vec::new();
    r.run(idx, &mut |rec| {
        out.push(rec);
        Ok(())
    })
    .expect("run");
    out
}

fn dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("th_ipc_eq_{}_{name}", std::process::id()))
}

/// The episodes agree on everything the world and the agent decide.
fn assert_same(seq: &[EpisodeRecord], mp: &[EpisodeRecord], what: &str) {
    assert_eq!(seq.len(), mp.len(), "{what}");
    for (a, b) in seq.iter().zip(mp) {
        assert!(!a.actions.is_empty());
        assert_eq!(a.actions, b.actions, "{what}: episode {}", a.index);
        assert_eq!(a.metrics, b.metrics, "{what}: episode {}", a.index);
        assert_eq!(a.stop_reason, b.stop_reason, "{what}");
        assert_eq!(a.trajectory, b.trajectory, "{what}");
        assert_eq!(a.episode_id, b.episode_id, "{what}");
        assert_eq!(a.helpers, b.helpers, "{what}");
    }
}

#[test]
fn lockstep_multi_process_equals_in_process() {
    let d = dir("eq");
    let cfg = trihelper_runtime::testing::tiny_config(&d, 2, 30).expect("config");
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_trihelper"));
    let idx = [0, 1];
    let seq = records(&mut SequentialRunner::new(&cfg).expect("sequential"), &idx);
    let mut mp_runner = MultiProcessRunner::with_exe(&cfg, exe).expect("multi-process");
    let mp = records(&mut mp_runner, &idx);
    assert_same(&seq, &mp, "no fault");
    let report = mp_runner.last_report.take().expect("report");
    assert_eq!(report.episodes, 2);

    // The environment process is SIGKILLed mid-way through the first episode; its restart is
    // replayed to the current step, so the episodes are unchanged.
    mp_runner.kills = vec![KillAt {
        stage: th_types::StageId::Environment,
        episode_pos: 0,
        step: 12,
        idle: false,
    }];
    let killed = records(&mut mp_runner, &idx);
    assert_same(&seq, &killed, "environment killed at step 12");
    let report = mp_runner.last_report.expect("report");
    assert_eq!(
        report.restarts.get("environment").copied(),
        Some(1),
        "the kill did not land: {:?}",
        report.restarts
    );
    let _ = std::fs::remove_dir_all(&d);
}
