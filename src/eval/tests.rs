//! Harness tests with a fake episode runner (no pipeline), plus one tiny end-to-end run.

use super::harness::{
    merge_dirs, run_eval, run_eval_parallel, EvalJob, RunIdentity, Shard, EPISODES_FILE, SUMMARY_FILE,
};
use super::line::read_lines;
use super::pictures::PlainTopDown;
use std::collections::BTreeMap;
use std::path::PathBuf;
use th_types::EpisodeMetrics;
use trihelper_runtime::config::EvalConfig;
use trihelper_runtime::episode::{EpisodeRunner, RunError};
use trihelper_runtime::record::{EpisodeRecord, StopReason};

/// Deterministic fake: episode i succeeds when i % 3 == 0; fails after `fail_after` episodes.
struct Fake {
    n: usize,
    ran: Vec<usize>,
    fail_after: Option<usize>,
}

fn record(i: usize) -> EpisodeRecord {
    let success = i.is_multiple_of(3);
    let stop_reason = match i % 3 {
        0 | 1 => StopReason::AgentStop,
        _ => StopReason::StepLimit,
    };
    EpisodeRecord {
        index: i,
        episode_id: format!("fake/e{i}"),
        scene_seed: 7,
        category: ["chair", "bed", "sofa"][i % 3].into(),
        metrics: EpisodeMetrics {
            success,
            spl: if success { 0.5 } else { 0.0 },
            soft_spl: 0.3,
            dtg: if success { 0.0 } else { 2.0 },
            start_dtg: 4.0,
            path_length: 5.0,
            steps: 100,
            stop_called: i % 3 != 2,
        },
        stop_reason,
        steps_without_progress: 0,
        helpers: BTreeMap::from([("sleeps".to_string(), i as u64)]),
        deadline_misses: BTreeMap::new(),
        latency: BTreeMap::new(),
        trajectory: vec![[0.0, 0.0], [1.0, i as f32 * 0.1]],
        actions: vec![1, 0],
        analysis: th_types::EndAnalysis::default(),
    }
}

impl EpisodeRunner for Fake {
    fn num_episodes(&self) -> usize {
        self.n
    }
    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        for &i in indices {
            if self.fail_after.is_some_and(|k| self.ran.len() >= k) {
                return Err(RunError::Runtime("killed".into()));
            }
            self.ran.push(i);
            on_done(record(i))?;
        }
        Ok(())
    }
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th-eval-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn job(out: PathBuf, episodes: usize, shard: Shard) -> EvalJob {
    EvalJob {
        out,
        identity: RunIdentity {
            method: "fake".into(),
            preset: "p".into(),
            seed: 1,
            resolution: "160x120".into(),
            mode: "lockstep".into(),
            scenes: Vec::new(),
        },
        episodes,
        shard,
        progress: false,
        config_toml: None,
        look_alikes: Default::default(),
    }
}

#[test]
fn summary_and_failure_shares() {
    let out = tmp("summary");
    let mut r = Fake {
        n: 9,
        ran: vec![],
        fail_after: None,
    };
    let (s, tables) = run_eval(
        &mut r,
        &EvalConfig::default(),
        &job(out.clone(), 9, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap();
    assert_eq!(s.episodes, 9);
    assert!((s.sr - 1.0 / 3.0).abs() < 1e-9);
    assert!((s.failures.detection - 1.0 / 3.0).abs() < 1e-9);
    assert!((s.failures.exploration - 1.0 / 3.0).abs() < 1e-9);
    assert_eq!(s.failures.collision, 0.0);
    assert_eq!(s.per_category["chair"].sr, 1.0);
    assert!(tables.contains("Table II"));
    assert!(out.join(SUMMARY_FILE).is_file() && out.join("sr_per_category.png").is_file());
    assert!(out.join("trajectories").read_dir().unwrap().count() > 0);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn resume_skips_finished_and_tolerates_torn_line() {
    let out = tmp("resume");
    let cfg = EvalConfig::default();
    let mut r = Fake {
        n: 6,
        ran: vec![],
        fail_after: Some(4),
    };
    assert!(run_eval(
        &mut r,
        &cfg,
        &job(out.clone(), 6, Shard::default()),
        &mut PlainTopDown
    )
    .is_err());
    // Simulate a kill mid-write.
    let p = out.join(EPISODES_FILE);
    let mut text = std::fs::read_to_string(&p).unwrap();
    text.push_str("{\"index\": 4, \"id\": \"fa");
    std::fs::write(&p, text).unwrap();
    let mut r = Fake {
        n: 6,
        ran: vec![],
        fail_after: None,
    };
    let (s, _) = run_eval(
        &mut r,
        &cfg,
        &job(out.clone(), 6, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap();
    assert_eq!(r.ran, vec![4, 5]);
    assert_eq!(s.episodes, 6);
    let (lines, _) = read_lines(&p).unwrap();
    assert_eq!(lines.len(), 6);
    // A different run into the same folder is refused.
    let mut other = job(out.clone(), 6, Shard::default());
    other.identity.method = "else".into();
    let e = run_eval(&mut r, &cfg, &other, &mut PlainTopDown)
        .unwrap_err()
        .to_string();
    assert!(e.contains("different run"), "{e}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn two_shards_merge_to_the_unsharded_summary() {
    let cfg = EvalConfig::default();
    let whole = tmp("whole");
    let mut r = Fake {
        n: 11,
        ran: vec![],
        fail_after: None,
    };
    let (s_all, _) = run_eval(
        &mut r,
        &cfg,
        &job(whole.clone(), 11, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap();
    let (a, b, m) = (tmp("s1"), tmp("s2"), tmp("merged"));
    let mut r1 = Fake {
        n: 11,
        ran: vec![],
        fail_after: None,
    };
    run_eval(
        &mut r1,
        &cfg,
        &job(a.clone(), 11, "1/2".parse().unwrap()),
        &mut PlainTopDown,
    )
    .unwrap();
    assert!(r1.ran.iter().all(|i| i % 2 == 0));
    let mut r2 = Fake {
        n: 11,
        ran: vec![],
        fail_after: None,
    };
    run_eval(
        &mut r2,
        &cfg,
        &job(b.clone(), 11, "2/2".parse().unwrap()),
        &mut PlainTopDown,
    )
    .unwrap();
    let (s_m, _) = merge_dirs(&[a.clone(), b.clone()], &m, &cfg, &mut PlainTopDown).unwrap();
    assert_eq!(s_all, s_m);
    for d in [whole, a, b, m] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_shards_are_rejected() {
    for s in ["3/2", "0/2", "1/0", "x", "1-2"] {
        assert!(s.parse::<Shard>().is_err(), "{s}");
    }
    assert_eq!("2/3".parse::<Shard>().unwrap().indices(7), vec![1, 4]);
}

#[test]
fn tiny_end_to_end_with_the_box_world() {
    let out = tmp("e2e");
    let cfg = trihelper_runtime::testing::tiny_config(&out.join("cfg"), 2, 30).unwrap();
    let mut runner = super::harness::make_runner(&cfg, super::harness::Transport::Sequential).unwrap();
    let (s, tables) = run_eval(
        runner.as_mut(),
        &cfg.eval,
        &job(out.join("run"), 2, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap();
    assert_eq!(s.episodes, 2);
    assert!(s.deadlines.contains_key("planner") && s.deadlines["step"].samples > 0);
    assert!(tables.contains("Table I"));
    let (lines, _) = read_lines(&out.join("run").join(EPISODES_FILE)).unwrap();
    assert!(lines.iter().all(|l| l.steps > 0 && !l.trajectory.is_empty()));
    let _ = std::fs::remove_dir_all(out);
}

/// Fake runners for `--jobs`: scene seeds vary by house (3 episodes per house) so that the
/// intervals resample houses.
fn house_record(i: usize) -> EpisodeRecord {
    let mut r = record(i);
    r.scene_seed = (i / 3) as u64;
    r
}

struct Houses {
    fail_at: Option<usize>,
}

impl EpisodeRunner for Houses {
    fn num_episodes(&self) -> usize {
        30
    }
    fn run(
        &mut self,
        indices: &[usize],
        on_done: &mut dyn FnMut(EpisodeRecord) -> Result<(), RunError>,
    ) -> Result<(), RunError> {
        for &i in indices {
            if self.fail_at == Some(i) {
                return Err(RunError::Runtime(format!("episode {i} failed")));
            }
            on_done(house_record(i))?;
        }
        Ok(())
    }
}

#[test]
fn parallel_workers_give_the_one_worker_summary() {
    let cfg = EvalConfig::default();
    let make = || -> Result<Box<dyn EpisodeRunner>, super::harness::EvalError> {
        Ok(Box::new(Houses { fail_at: None }))
    };
    let mut got = Vec::new();
    for jobs in [1, 2, 4] {
        let out = tmp(&format!("jobs{jobs}"));
        let (s, tables) = run_eval_parallel(
            &make,
            30,
            jobs,
            &cfg,
            &job(out.clone(), 30, Shard::default()),
            &mut PlainTopDown,
        )
        .unwrap();
        let (lines, _) = read_lines(&out.join(EPISODES_FILE)).unwrap();
        assert_eq!(lines.len(), 30, "jobs {jobs}");
        assert_eq!(s.houses, 10);
        let ci = s.ci95.clone().expect("intervals");
        assert!(ci.sr.0 <= s.sr && s.sr <= ci.sr.1, "{:?} around {}", ci.sr, s.sr);
        assert!(tables.contains("10 / 30"), "{tables}");
        got.push(serde_json::to_string(&s).unwrap());
        let _ = std::fs::remove_dir_all(out);
    }
    assert_eq!(got[0], got[1]);
    assert_eq!(got[0], got[2]);
}

#[test]
fn a_failing_worker_stops_the_run_and_keeps_what_finished() {
    let cfg = EvalConfig::default();
    let out = tmp("jobsfail");
    let make = || -> Result<Box<dyn EpisodeRunner>, super::harness::EvalError> {
        Ok(Box::new(Houses { fail_at: Some(7) }))
    };
    let err = run_eval_parallel(
        &make,
        30,
        2,
        &cfg,
        &job(out.clone(), 30, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap_err();
    assert!(err.to_string().contains("episode 7 failed"), "{err}");
    let (lines, _) = read_lines(&out.join(EPISODES_FILE)).unwrap();
    assert!(!lines.is_empty() && lines.len() < 30);
    assert!(lines.iter().all(|l| l.index != 7));
    // A rerun with working runners resumes and completes.
    let ok = || -> Result<Box<dyn EpisodeRunner>, super::harness::EvalError> {
        Ok(Box::new(Houses { fail_at: None }))
    };
    let (s, _) = run_eval_parallel(
        &ok,
        30,
        2,
        &cfg,
        &job(out.clone(), 30, Shard::default()),
        &mut PlainTopDown,
    )
    .unwrap();
    assert_eq!(s.episodes, 30);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn paired_differences_and_mcnemar() {
    use super::line::EpisodeLine;
    let cfg = EvalConfig::default();
    let looks = Default::default();
    let base: Vec<EpisodeLine> = (0..30)
        .map(|i| EpisodeLine::from_record(&house_record(i), &cfg, &looks))
        .collect();
    // The method solves every episode the reference solves, plus the odd ones.
    let better: Vec<EpisodeLine> = base
        .iter()
        .map(|l| {
            let mut l = l.clone();
            if l.index % 2 == 1 {
                l.success = true;
                l.failure = super::failure::FailureClass::Success;
            }
            l
        })
        .collect();
    let p = super::stats::paired(("better", &better), ("base", &base), 2000, 1);
    assert_eq!((p.episodes, p.houses), (30, 10));
    // Discordant: odd episodes the reference failed (index % 3 != 0).
    let b = (0..30).filter(|i| i % 2 == 1 && i % 3 != 0).count() as u64;
    assert_eq!(p.mcnemar_sr.only_method, b);
    assert_eq!(p.mcnemar_sr.only_reference, 0);
    assert!((p.mcnemar_sr.p - 2.0 * 0.5f64.powi(b as i32)).abs() < 1e-12);
    let sr = p.diff("sr");
    assert!((sr.delta - b as f64 / 30.0).abs() < 1e-12);
    assert!(sr.resolved && sr.ci95.0 > 0.0);
    // Identical methods: zero difference, not resolved, p = 1.
    let same = super::stats::paired(("same", &base), ("base", &base), 500, 1);
    assert_eq!(same.diff("sr").delta, 0.0);
    assert!(!same.diff("sr").resolved);
    assert_eq!(same.mcnemar_sr.p, 1.0);
}

#[test]
fn ablation_tables_have_a_column_group_per_preset_and_say_what_is_resolved() {
    use super::ablation::{paired_table, presets_table1, resolved_note, AblationSummary, PresetAblation};
    use super::line::EpisodeLine;
    use super::summary::Summary;
    let cfg = EvalConfig::default();
    let looks = Default::default();
    let base: Vec<EpisodeLine> = (0..30)
        .map(|i| EpisodeLine::from_record(&house_record(i), &cfg, &looks))
        .collect();
    let mut all_ok = base.clone();
    for l in &mut all_ok {
        l.success = true;
        l.failure = super::failure::FailureClass::Success;
    }
    let mut all = AblationSummary::default();
    for preset in ["gibson", "hm3d-v2"] {
        let pairs = vec![super::stats::paired(
            ("trihelper", &all_ok),
            ("l3mvn", &base),
            500,
            1,
        )];
        let text = paired_table(&pairs);
        assert!(text.contains("| trihelper"), "{text}");
        assert!(text.contains('*'), "a resolved difference is starred: {text}");
        let note = resolved_note(&pairs);
        assert!(
            note.contains("resolved (95 % interval excludes 0): trihelper SR +66.7 pp"),
            "{note}"
        );
        all.presets.insert(
            preset.to_string(),
            PresetAblation {
                methods: vec![
                    Summary::from_lines("l3mvn", &base, &cfg),
                    Summary::from_lines("trihelper", &all_ok, &cfg),
                ],
                paired: pairs,
            },
        );
    }
    let pa = &all.presets["gibson"];
    let t2 = super::summary::render_tables_paired(&pa.methods.iter().collect::<Vec<_>>(), &pa.paired);
    assert!(t2.contains("ΔSR to l3mvn pp [95% CI] | McNemar p |"), "{t2}");
    let l3 = t2.lines().rfind(|l| l.starts_with("| l3mvn")).unwrap();
    assert!(l3.contains("ref."), "{l3}");
    let th = t2.lines().rfind(|l| l.starts_with("| trihelper")).unwrap();
    assert!(th.contains("+66.7 [") && th.contains("< 0.001"), "{th}");
    let t = presets_table1(&all, &["gibson".to_string(), "hm3d-v2".to_string()]);
    assert!(t.contains("gibson SR") && t.contains("hm3d-v2 DTG"), "{t}");
    let row = t
        .lines()
        .find(|l| l.starts_with("| trihelper"))
        .expect("a trihelper row");
    assert_eq!(row.matches("100.0 [100.0, 100.0]").count(), 2, "{row}");
    let row = t
        .lines()
        .find(|l| l.starts_with("| l3mvn"))
        .expect("an l3mvn row");
    assert_eq!(row.matches(" 33.3 [").count(), 2, "{row}");
}

#[test]
fn episode_lines_hold_the_action_sequence() {
    let cfg = EvalConfig::default();
    let looks = super::analysis::LookAlikes::default();
    let mut a = record(0);
    a.actions = vec![1, 1, 2, 3, 4, 5, 0];
    let la = super::line::EpisodeLine::from_record(&a, &cfg, &looks);
    assert_eq!(la.actions, "FFLRUDS");
    // Two episodes that differ only in their turns give different lines, and the text survives
    // the round trip through episodes.jsonl.
    let mut b = a.clone();
    b.actions = vec![1, 1, 3, 2, 4, 5, 0];
    let lb = super::line::EpisodeLine::from_record(&b, &cfg, &looks);
    assert_ne!(la, lb);
    let back: super::line::EpisodeLine = serde_json::from_str(&serde_json::to_string(&la).unwrap()).unwrap();
    assert_eq!(back, la);
    assert_eq!(super::line::actions_text(&[9]), "?");
}

#[test]
fn compare_reads_labelled_runs_and_names_a_folder_without_episodes() {
    use super::line::EpisodeLine;
    let cfg = EvalConfig::default();
    let looks = Default::default();
    let dir = tmp("compare");
    for (name, n) in [("a", 10), ("b", 6)] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let text: String = (0..n)
            .map(|i| {
                serde_json::to_string(&EpisodeLine::from_record(&house_record(i), &cfg, &looks)).unwrap()
                    + "\n"
            })
            .collect();
        std::fs::write(d.join(EPISODES_FILE), text).unwrap();
    }
    let specs = [
        format!("ref={}", dir.join("a").display()),
        dir.join("b").display().to_string(),
    ];
    let runs = crate::cmd::compare::load_runs(&specs).unwrap();
    assert_eq!((runs[0].0.as_str(), runs[0].1.len()), ("ref", 10));
    assert_eq!((runs[1].0.as_str(), runs[1].1.len()), ("b", 6));
    let e = crate::cmd::compare::load_runs(&[dir.join("none").display().to_string()]).unwrap_err();
    assert!(e.to_string().contains("episodes.jsonl"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}
