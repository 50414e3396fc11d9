//! A wrong ONNX Runtime library is a clear error (own test binary: the library is loaded once per
//! process).

use th_perception::{CocoDetector, DetectorConfig, EngineKind, PerceptionError};

#[test]
fn a_file_that_is_not_the_runtime_library_is_named() {
    let ok = th_extras::detector_models_present();
    if !th_extras::need(th_extras::DETECTOR, ok, th_extras::test_name!()) {
        return;
    }
    let root = th_extras::repo_root().join("models");
    let fake = std::env::temp_dir().join(format!("th-fake-ort-{}.so", std::process::id()));
    std::fs::write(&fake, b"not a shared library").unwrap();
    let c = DetectorConfig {
        engine: EngineKind::Ort,
        model_dir: root.join("detector").display().to_string(),
        ort_library: fake.display().to_string(),
        ..DetectorConfig::default()
    };
    let e = CocoDetector::load(&c).err().expect("fake library");
    assert!(matches!(e, PerceptionError::RuntimeLibrary { .. }), "{e}");
    assert!(e.to_string().contains("fetch_models.sh --detector"), "{e}");
    // A missing library with engine = "ort" is an error naming where it was looked for.
    let c = DetectorConfig {
        ort_library: "no/such/libonnxruntime.so".into(),
        ..c
    };
    let e = CocoDetector::load(&c).err().expect("missing library");
    assert!(matches!(e, PerceptionError::LibraryMissing(_)), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("no/such/libonnxruntime.so ([perception.coco] ort_library)"),
        "{msg}"
    );
    // A missing library with engine = "auto" falls back to tract.
    let c = DetectorConfig {
        engine: EngineKind::Auto,
        ort_library: "no/such/libonnxruntime.so".into(),
        ..c
    };
    assert_eq!(
        CocoDetector::load(&c).expect("tract fallback").engine_name(),
        "tract"
    );
    let _ = std::fs::remove_file(fake);
}
