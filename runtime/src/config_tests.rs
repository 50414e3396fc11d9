//! Tests of the composed config: layers, defaults, derived keys and the checks across sections.
use super::*;

#[test]
fn defaults_are_valid_and_round_trip() {
    let cfg = AppConfig::load(&ConfigSources::default()).unwrap();
    let text = cfg.to_toml_string();
    let back = AppConfig::from_toml_str(&text, "round trip").unwrap();
    assert_eq!(cfg, back);
}

#[test]
fn shipped_runtime_and_eval_files_match_defaults() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    for f in ["runtime.toml", "eval.toml"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        let cfg = AppConfig::from_toml_str(&text, f).unwrap();
        assert_eq!(cfg.runtime, RuntimeConfig::default(), "{f}");
        assert_eq!(cfg.eval, EvalConfig::default(), "{f}");
    }
}

#[test]
fn unknown_key_names_key_and_file() {
    let dir = std::env::temp_dir().join(format!("th-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(&f, "[runtime]\nstep_deadline_msx = 3\n").unwrap();
    let src = ConfigSources {
        file: Some(f.clone()),
        ..Default::default()
    };
    let e = AppConfig::load(&src).unwrap_err().to_string();
    assert!(e.contains("step_deadline_msx") && e.contains("bad.toml"), "{e}");
    let mut src = ConfigSources::default();
    src.push_override_str("planner.nope=1").unwrap();
    let e = AppConfig::load(&src).unwrap_err().to_string();
    assert!(e.contains("nope") && e.contains("command-line"), "{e}");
    assert!(src.push_override_str("noequals").is_err());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn layers_apply_in_order() {
    let dir = std::env::temp_dir().join(format!("th-cfg-l-{}", std::process::id()));
    let mdir = dir.join("methods");
    std::fs::create_dir_all(&mdir).unwrap();
    let f = dir.join("base.toml");
    std::fs::write(
        &f,
        "[runtime]\nstep_deadline_ms = 70.0\n[eval]\nno_progress_steps = 9\n",
    )
    .unwrap();
    std::fs::write(mdir.join("l3mvn.toml"), "[planner]\nreplan_limit = 26\n").unwrap();
    let mut src = ConfigSources {
        file: Some(f),
        method: Some(Method::L3mvn),
        methods_dir: Some(mdir),
        overrides: vec![],
    };
    src.push_override_str("eval.no_progress_steps=11").unwrap();
    let cfg = AppConfig::load(&src).unwrap();
    assert_eq!(cfg.runtime.step_deadline_ms, 70.0);
    assert_eq!(cfg.planner.replan_limit, 26);
    assert_eq!(cfg.eval.no_progress_steps, 11);
    assert_eq!(cfg.policy.method, Method::L3mvn);
    assert!(!cfg.policy.collision_helper && !cfg.policy.detection_helper);
    assert_eq!(parse_method("fbe"), Some(Method::Fbe));
    assert_eq!(method_name(Method::Trihelper), "trihelper");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_real_detector_gets_its_budget_and_real_furniture() {
    let mut src = ConfigSources::default();
    src.set("perception.backend", "coco");
    let cfg = AppConfig::load(&src).unwrap();
    assert_eq!(
        cfg.runtime.budgets_ms.perception,
        cfg.runtime.perception_budget_detector_ms
    );
    let catalog = th_world::assets::locate_sh3d_catalog("").is_ok();
    let want = if catalog {
        th_world::FurnitureChoice::Sweethome3d
    } else {
        th_world::FurnitureChoice::Auto
    };
    assert_eq!(cfg.world.furniture, want);
    // The verifier is the second look with a real detector, the simulated VLM without one.
    assert_eq!(cfg.policy.verifier, th_policy::config::VerifierKind::SecondLook);
    assert!(cfg.needs_rgb());
    // An explicit choice and a larger budget are kept.
    src.set("world.furniture", "procedural");
    src.set("runtime.budgets_ms.perception", 90.0);
    let cfg = AppConfig::load(&src).unwrap();
    assert_eq!(cfg.world.furniture, th_world::FurnitureChoice::Procedural);
    assert_eq!(cfg.runtime.budgets_ms.perception, 90.0);
    // The simulated detector keeps the default budget and procedural boxes.
    let cfg = AppConfig::load(&ConfigSources::default()).unwrap();
    assert_eq!(cfg.runtime.budgets_ms.perception, 15.0);
    assert_eq!(cfg.world.furniture, th_world::FurnitureChoice::Auto);
    assert_eq!(cfg.policy.verifier, th_policy::config::VerifierKind::SimulatedVlm);
    let mut src = ConfigSources::default();
    src.set("perception.backend", "coco");
    src.set("policy.verifier", "none");
    assert_eq!(
        AppConfig::load(&src).unwrap().policy.verifier,
        th_policy::config::VerifierKind::None
    );
}

#[test]
fn auto_verifier_resolves_however_the_config_is_read_and_never_reaches_a_stage() {
    use th_policy::config::VerifierKind;
    let cfg = AppConfig::from_toml_str("[perception]\nbackend = \"coco\"\n", "t").unwrap();
    assert_eq!(cfg.policy.verifier, VerifierKind::SecondLook);
    assert_eq!(
        cfg.runtime.budgets_ms.perception,
        cfg.runtime.perception_budget_detector_ms
    );
    let cfg = AppConfig::from_toml_str("", "t").unwrap();
    assert_eq!(cfg.policy.verifier, VerifierKind::SimulatedVlm);
    // Named, the ground-truth verifier is allowed beside the real detector.
    let text = "[perception]\nbackend = \"coco\"\n[policy]\nverifier = \"simulated_vlm\"\n";
    let cfg = AppConfig::from_toml_str(text, "t").unwrap();
    assert_eq!(cfg.policy.verifier, VerifierKind::SimulatedVlm);
    // A hand-built config that leaves "auto" is refused by the stage, not guessed.
    let mut raw = AppConfig::default();
    raw.perception.backend = th_perception::Backend::Coco;
    assert_eq!(raw.policy.verifier, VerifierKind::Auto);
    let e = crate::stages::second_look::build(&raw, 1)
        .err()
        .expect("auto is refused");
    assert!(e.to_string().contains("unresolved"), "{e}");
}

#[test]
fn a_miss_model_fitted_for_another_detector_is_refused() {
    let mut src = ConfigSources::default();
    src.set("perception.backend", "coco");
    src.set("policy.target_fusion.enabled", true);
    src.set("policy.target_fusion.miss_model", "detector");
    // The built-in model at the thresholds it was fitted for: accepted.
    let m = th_policy::miss_model::MissModel::load("").unwrap();
    let fitted: toml::Table = m
        .provenance
        .score_thresholds
        .iter()
        .map(|(k, v)| (k.clone(), toml::Value::Float(*v as f64)))
        .collect();
    src.set(
        "perception.coco.class_score_thresholds",
        toml::Value::Table(fitted),
    );
    AppConfig::load(&src).expect("the built-in miss model fits its own detector and thresholds");
    // Another threshold for one category: refused, naming it.
    let mut other = src.clone();
    other.set("perception.coco.class_score_thresholds.toilet", 0.9);
    let e = AppConfig::load(&other).unwrap_err().to_string();
    assert!(e.contains("toilet") && e.contains("fit-miss-model"), "{e}");
    src.set("perception.coco.model", "centernet");
    let e = AppConfig::load(&src).unwrap_err().to_string();
    assert!(e.contains("fit-miss-model") && e.contains("centernet"), "{e}");
    // The shipped evidence layer and the built-in model agree.
    let layer = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/evidence.toml");
    let mut shipped = ConfigSources {
        file: Some(layer),
        ..ConfigSources::default()
    };
    shipped.set("perception.backend", "coco");
    let cfg = AppConfig::load(&shipped).expect("config/evidence.toml fits the built-in miss model");
    assert!(cfg.policy.target_fusion.enabled && cfg.policy.active_look.enabled);
    // Without the real detector (the sensor model) nothing is checked.
    src.set("perception.backend", "simulated");
    AppConfig::load(&src).expect("no check for the simulated detector");
}

#[test]
fn colour_is_rendered_only_where_something_reads_it() {
    let mut cfg = AppConfig::default();
    assert_eq!(cfg.runtime.render_rgb, RenderRgb::Auto);
    assert!(!cfg.needs_rgb(), "the simulated detector and VLM read no colour");
    cfg.perception.backend = th_perception::Backend::Coco;
    assert!(cfg.needs_rgb());
    cfg.perception.backend = th_perception::Backend::Simulated;
    cfg.policy.verifier = th_policy::config::VerifierKind::HttpVlm;
    assert!(cfg.needs_rgb());
    cfg.policy.verifier = th_policy::config::VerifierKind::None;
    cfg.runtime.render_rgb = RenderRgb::Always;
    assert!(cfg.needs_rgb());
    let back = AppConfig::from_toml_str(&cfg.to_toml_string(), "round trip").unwrap();
    assert_eq!(back.runtime.render_rgb, RenderRgb::Always);
}
