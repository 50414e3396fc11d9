//! The shipped COCO detectors on their real ONNX files (made by `scripts/fetch_models.sh
//! --detector`, which `.ci/run` calls): loading, engines, bad model files and odd frames.
//! Without the files each test is skipped (listed at exit; a failure under
//! `TRIHELPER_REQUIRE_EXTRAS=1`, which `.ci/run` exports).

use std::path::PathBuf;
use th_perception::coco_assemble::CocoModel;
use th_perception::{CocoDetector, CocoOutput, DetectorConfig, DetectorModel, EngineKind, PerceptionError};

/// The models folder, when the detector files are there for `test`.
fn models(test: &str) -> Option<PathBuf> {
    let ok = th_extras::detector_models_present();
    th_extras::need(th_extras::DETECTOR, ok, test).then(|| th_extras::repo_root().join("models"))
}

fn cfg(root: &std::path::Path, model: DetectorModel, engine: EngineKind) -> DetectorConfig {
    DetectorConfig {
        model,
        engine,
        model_dir: root.join("detector").display().to_string(),
        ort_library: root
            .join("onnxruntime/libonnxruntime.so.1.32.0")
            .display()
            .to_string(),
        ..DetectorConfig::default()
    }
}

/// A synthetic frame: grey with a few coloured blocks.
fn frame(w: usize, h: usize, value: u8) -> Vec<u8> {
    let mut rgb = vec![value; w * h * 3];
    for y in h / 4..h / 2 {
        for x in w / 4..w / 2 {
            rgb[(y * w + x) * 3] = 200;
            rgb[(y * w + x) * 3 + 1] = 40;
        }
    }
    rgb
}

fn run(det: &mut CocoDetector, rgb: &[u8], w: usize, h: usize) -> Result<CocoOutput, PerceptionError> {
    let mut out = CocoOutput::default();
    out.clear(w, h);
    det.detect(rgb, w, h, &mut out)?;
    Ok(out)
}

#[test]
fn missing_model_names_the_set_up_script() {
    let c = DetectorConfig {
        model_dir: "no/such/folder".into(),
        ..DetectorConfig::default()
    };
    let e = CocoDetector::load(&c).err().expect("no model");
    assert!(matches!(e, PerceptionError::ModelMissing { .. }), "{e}");
    assert!(
        e.to_string().contains("scripts/fetch_models.sh --detector"),
        "{e}"
    );
}

#[test]
fn corrupt_and_wrong_models_are_clear_errors() {
    let Some(root) = models(th_extras::test_name!()) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("th-det-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Not an ONNX file at all.
    std::fs::write(dir.join("nanodet.onnx"), b"this is not a protobuf model").unwrap();
    for engine in [EngineKind::Ort, EngineKind::Tract] {
        let c = DetectorConfig {
            model_dir: dir.display().to_string(),
            ..cfg(&root, DetectorModel::Nanodet, engine)
        };
        let e = CocoDetector::load(&c).err().expect("corrupt model");
        assert!(matches!(e, PerceptionError::ModelFile { .. }), "{engine:?}: {e}");
    }
    // The CenterNet file where NanoDet is expected: wrong input layout and outputs.
    std::fs::copy(root.join("detector/centernet.onnx"), dir.join("nanodet.onnx")).unwrap();
    let c = DetectorConfig {
        model_dir: dir.display().to_string(),
        ..cfg(&root, DetectorModel::Nanodet, EngineKind::Ort)
    };
    let e = CocoDetector::load(&c).err().expect("wrong model");
    assert!(
        matches!(
            e,
            PerceptionError::ModelFile { .. } | PerceptionError::ModelShape { .. }
        ),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn both_models_run_on_odd_frames_without_panicking() {
    let Some(root) = models(th_extras::test_name!()) else {
        return;
    };
    for model in [DetectorModel::Nanodet, DetectorModel::Centernet] {
        let mut det = CocoDetector::load(&cfg(&root, model, EngineKind::Ort)).expect("load");
        assert_eq!(det.engine_name(), "ort");
        for (w, h, v) in [
            (640, 480, 0u8),
            (640, 480, 255),
            (64, 48, 128),
            (1, 1, 10),
            (320, 240, 90),
        ] {
            let out = run(&mut det, &frame(w, h, v), w, h).expect("odd frame");
            for b in &out.boxes {
                assert!(b.score >= 0.3 && b.score <= 1.0, "{b:?}");
                assert!(b.bbox.iter().all(|v| v.is_finite()), "{b:?}");
            }
        }
        // Too few bytes for the frame size is an error, not a panic.
        assert!(run(&mut det, &[0u8; 10], 640, 480).is_err());
        assert!(run(&mut det, &[], 0, 0).is_err());
    }
}

#[test]
fn tract_and_ort_agree_on_a_frame() {
    let Some(root) = models(th_extras::test_name!()) else {
        return;
    };
    let (w, h) = (320, 240);
    let mut rgb = frame(w, h, 120);
    // Low-threshold boxes exist on most textured frames; add a gradient for texture.
    for (i, p) in rgb.iter_mut().enumerate() {
        *p = p.wrapping_add((i % 97) as u8);
    }
    let mut a = CocoDetector::load(&cfg(&root, DetectorModel::Nanodet, EngineKind::Ort)).unwrap();
    let mut b = CocoDetector::load(&cfg(&root, DetectorModel::Nanodet, EngineKind::Tract)).unwrap();
    assert_eq!(b.engine_name(), "tract");
    a.set_score_threshold(0.05);
    b.set_score_threshold(0.05);
    let (oa, ob) = (run(&mut a, &rgb, w, h).unwrap(), run(&mut b, &rgb, w, h).unwrap());
    // Two engines that both find nothing agree on nothing: the frame must give boxes.
    assert!(
        oa.boxes.len() >= 3,
        "the comparison frame gives {} boxes at score 0.05, too few to compare the engines",
        oa.boxes.len()
    );
    assert_eq!(oa.boxes.len(), ob.boxes.len(), "{:?}\n{:?}", oa.boxes, ob.boxes);
    for (x, y) in oa.boxes.iter().zip(&ob.boxes) {
        assert_eq!(x.class_id, y.class_id);
        assert!((x.score - y.score).abs() < 1e-3, "{x:?} {y:?}");
        for k in 0..4 {
            assert!((x.bbox[k] - y.bbox[k]).abs() < 0.5, "{x:?} {y:?}");
        }
    }
}

#[test]
fn per_category_thresholds_drop_only_their_category() {
    let Some(root) = models(th_extras::test_name!()) else {
        return;
    };
    let (w, h) = (320, 240);
    let rgb = frame(w, h, 90);
    let low = DetectorConfig {
        score_threshold: 0.02,
        ..cfg(&root, DetectorModel::Nanodet, EngineKind::Auto)
    };
    let all = run(&mut CocoDetector::load(&low).unwrap(), &rgb, w, h).unwrap();
    let cat = |b: &th_perception::CocoBox| th_perception::coco_to_category(b.class_id);
    let first = all
        .boxes
        .iter()
        .find_map(cat)
        .expect("a box of some category at score 0.02 on the test frame");
    let mut strict = low.clone();
    strict.class_score_thresholds.insert(first.name().into(), 0.999);
    strict.validate().unwrap();
    let kept = run(&mut CocoDetector::load(&strict).unwrap(), &rgb, w, h).unwrap();
    let others = |o: &CocoOutput| -> Vec<(u16, u32)> {
        o.boxes
            .iter()
            .filter(|b| cat(b) != Some(first))
            .map(|b| (b.class_id, b.score.to_bits()))
            .collect()
    };
    assert!(kept
        .boxes
        .iter()
        .all(|b| cat(b) != Some(first) || b.score >= 0.999));
    assert_eq!(others(&kept), others(&all), "other categories are untouched");
    // A name that is no category, or a score outside [0, 1], is refused.
    let mut bad = low.clone();
    bad.class_score_thresholds.insert("chiar".into(), 0.5);
    assert!(bad.validate().unwrap_err().to_string().contains("chiar"));
    bad.class_score_thresholds.clear();
    bad.class_score_thresholds.insert("chair".into(), 1.5);
    assert!(bad.validate().is_err());
}
