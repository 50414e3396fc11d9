//! The real COCO detector through the command line: `bench detector`, `perception calibrate`,
//! and the multi-process runtime with `--perception coco`. Needs the files of
//! `scripts/fetch_models.sh --detector` (which `.ci/run` calls); without them each test is skipped
//! (listed at exit; a failure under `TRIHELPER_REQUIRE_EXTRAS=1`), except the one that checks
//! the missing-model error.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trihelper"))
}

/// Whether the detector files are there for `test` (a skip, or a failure in CI, when not).
fn have_models(test: &str) -> bool {
    th_extras::need(th_extras::DETECTOR, th_extras::detector_models_present(), test)
}

fn last_json(stdout: &[u8]) -> serde_json::Value {
    let text = String::from_utf8_lossy(stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    serde_json::from_str(line).expect("valid JSON")
}

#[test]
fn bench_detector_scores_rendered_frames() {
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let out = bin()
        .args([
            "bench",
            "detector",
            "--houses",
            "2",
            "--furniture",
            "procedural",
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = last_json(&out.stdout);
    assert_eq!(r["frames"], 40);
    assert_eq!(r["engine"], "ort");
    // Chairs are the most frequent goal; NanoDet finds about half of them at score 0.3.
    let chair = r["recall"]["chair"].as_f64().expect("chair recall");
    assert!(chair > 0.15, "chair recall {chair}");
    let p50 = r["latency_p50_ms"].as_f64().unwrap();
    let p99 = r["latency_p99_ms"].as_f64().unwrap();
    assert!(p50 > 0.0 && p99 >= p50, "{p50} {p99}");
    assert!(r["masks_scored"].as_u64().unwrap() > 0);
    assert!(r["mask_iou_depth_cut"].as_f64().unwrap() > 0.2);
}

#[test]
fn calibrate_writes_a_config_layer_the_runtime_reads() {
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let dir = std::env::temp_dir().join(format!("th-calib-{}", std::process::id()));
    let file = dir.join("calibrated.toml");
    let out = bin()
        .args([
            "perception",
            "calibrate",
            "--houses",
            "2",
            "--furniture",
            "procedural",
            "--out",
        ])
        .arg(&file)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&file).unwrap();
    let cfg =
        trihelper_runtime::config::AppConfig::from_toml_str(&text, "calibrated").expect("a valid layer");
    assert!(!cfg.perception.simulated.per_class.is_empty(), "{text}");
    // Categories a COCO detector has no class for are never labelled as themselves.
    let shelf = cfg
        .perception
        .simulated
        .per_class
        .get(&th_types::ObjectClass::Shelf);
    let shelf_confused = cfg
        .perception
        .simulated
        .confusion
        .contains_key(&th_types::ObjectClass::Shelf);
    assert!(shelf_confused || shelf.is_some_and(|pd| pd[0] == 0.0), "{text}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn multi_process_runtime_runs_the_detector() {
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let out = bin()
        .args([
            "run",
            "--episodes",
            "1",
            "--perception",
            "coco",
            "--furniture",
            "procedural",
        ])
        .args(["--set", "world.max_steps=25", "--set", "world.episodes=1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = last_json(&out.stdout);
    let steps = r["steps"].as_u64().unwrap();
    assert!(steps > 0);
    assert_eq!(r["stages"]["perception"]["count"].as_u64(), Some(steps));
    // The detector's budget replaces the simulated detector's 15 ms.
    assert_eq!(r["stages"]["perception"]["budget_ms"].as_f64(), Some(65.0));
}

/// `trihelper run` for one short episode with the detector files pointed at a missing folder
/// and `extra` arguments; it must fail, and its stderr is returned.
fn run_without_models(extra: &[&str]) -> String {
    let out = bin()
        .args(["run", "--episodes", "1", "--furniture", "procedural"])
        .args(extra)
        .args([
            "--set",
            "perception.coco.model_dir=no/such/dir",
            "--set",
            "world.max_steps=5",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_missing_model_names_the_set_up_script() {
    let err = run_without_models(&["--perception", "coco"]);
    assert!(err.contains("fetch_models.sh --detector"), "{err}");
}

#[test]
fn bench_verifier_splits_answers_and_fits_the_simulated_vlm() {
    if !have_models(th_extras::test_name!()) {
        return;
    }
    let out = bin()
        .args(["bench", "verifier", "--houses", "1", "--furniture", "procedural"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = last_json(&out.stdout);
    assert_eq!(r["frames"], 20);
    assert_eq!(r["second_model"], "centernet");
    let n = r["candidates"].as_u64().unwrap();
    let answered: u64 = r["answers"]
        .as_object()
        .unwrap()
        .values()
        .map(|a| a["yes"].as_u64().unwrap() + a["unsure"].as_u64().unwrap() + a["no"].as_u64().unwrap())
        .sum();
    assert!(n > 0 && answered == n, "{n} candidates, {answered} answers");
    for (k, v) in r["fitted"].as_object().unwrap() {
        let v = v.as_f64().unwrap();
        assert!((0.0..=1.0).contains(&v), "{k} = {v}");
    }
    assert!(r["latency_p99_ms"].as_f64().unwrap() >= r["latency_p50_ms"].as_f64().unwrap());
}

#[test]
fn the_second_look_needs_its_model_and_says_how_to_get_it() {
    let err = run_without_models(&["--set", "policy.verifier=\"second_look\""]);
    assert!(
        err.contains("fetch_models.sh --detector") && err.contains("centernet"),
        "{err}"
    );
}
