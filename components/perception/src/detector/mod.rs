//! The shipped COCO-80 detectors (NanoDet-m, CenterNet-MobileNetV3), converted to ONNX by
//! `scripts/fetch_models.sh --detector`, run by ONNX Runtime or tract, as a [`CocoModel`].

pub mod config;
pub mod decode;
pub mod engine;
mod resize;

use crate::coco::COCO_TO_CATEGORY;
use crate::coco_assemble::{CocoBox, CocoModel, CocoOutput};
use crate::error::PerceptionError;
pub use config::{
    DepthCut, DetectorConfig, DetectorModel, EngineKind, NanodetInput, DETECTOR_MODELS, ORT_LIBRARY,
};
use decode::RawBox;
pub use engine::{Engine, OrtEngine, OutputTensor, TractEngine};
use resize::Resizer;
use std::path::Path;

/// NanoDet's BGR normalisation (see [`NanodetInput::BgrMeanStd`]).
const NANODET_MEAN_BGR: [f32; 3] = [103.53, 116.28, 123.675];
const NANODET_STD_BGR: [f32; 3] = [57.375, 57.12, 58.395];

/// A COCO detector: preprocessing, engine, decoder and NMS. Buffers are reused across frames.
pub struct CocoDetector {
    model: DetectorModel,
    engine: Box<dyn Engine>,
    cfg: DetectorConfig,
    classes: Vec<u16>,
    input: Vec<f32>,
    outputs: Vec<OutputTensor>,
    raw: Vec<RawBox>,
    resizer: Resizer,
}

impl CocoDetector {
    /// Loads the configured model on the configured engine. A missing model file is an error
    /// that lists the places looked in and names the set-up script; `engine = "auto"` falls back
    /// to tract when the ONNX Runtime library is absent.
    pub fn load(cfg: &DetectorConfig) -> Result<CocoDetector, PerceptionError> {
        cfg.validate()?;
        let path = cfg.locate_model().map_err(PerceptionError::ModelMissing)?;
        let engine = open_engine(cfg, &path)?;
        let mut det = CocoDetector::with_engine(cfg, engine);
        det.check_outputs()?;
        Ok(det)
    }

    /// Wraps an already loaded engine (tests, other runtimes).
    pub fn with_engine(cfg: &DetectorConfig, engine: Box<dyn Engine>) -> CocoDetector {
        CocoDetector {
            model: cfg.model,
            engine,
            cfg: cfg.clone(),
            classes: COCO_TO_CATEGORY.iter().map(|&(id, _)| id).collect(),
            input: Vec::new(),
            outputs: Vec::new(),
            raw: Vec::new(),
            resizer: Resizer::default(),
        }
    }

    /// Engine name ("ort" or "tract").
    pub fn engine_name(&self) -> &'static str {
        self.engine.name()
    }

    pub fn model(&self) -> DetectorModel {
        self.model
    }

    /// Keeps boxes of every COCO class (the bench's confusion table), not only the mapped ones.
    pub fn keep_all_classes(&mut self) {
        self.classes = (0..crate::coco::COCO_NUM_CLASSES as u16).collect();
    }

    /// Sets the minimum score of a kept box (the bench runs at its lowest threshold).
    pub fn set_score_threshold(&mut self, score: f32) {
        self.cfg.score_threshold = score;
        self.cfg.class_score_thresholds.clear();
    }

    /// Runs once on a grey frame so that a model with unexpected outputs fails at start, not
    /// on the first real frame.
    fn check_outputs(&mut self) -> Result<(), PerceptionError> {
        let (w, h) = (th_types::MAX_WIDTH, th_types::MAX_HEIGHT);
        let grey = vec![128u8; w * h * 3];
        let mut out = CocoOutput::default();
        out.clear(w, h);
        self.detect(&grey, w, h, &mut out)
    }

    fn preprocess(&mut self, rgb: &[u8], width: usize, height: usize) -> [usize; 4] {
        let side = self.model.input_side();
        self.input.resize(side * side * 3, 0.0);
        self.resizer.prepare(width, height, side, side);
        match self.model {
            DetectorModel::Nanodet => {
                let plane = side * side;
                let input = &mut self.input;
                let mode = self.cfg.nanodet_input;
                self.resizer.each_pixel(rgb, |i, px| {
                    for c in 0..3 {
                        input[c * plane + i] = match mode {
                            // Channel c of BGR is channel 2 - c of RGB.
                            NanodetInput::BgrMeanStd => {
                                (px[2 - c] - NANODET_MEAN_BGR[c]) / NANODET_STD_BGR[c]
                            }
                            NanodetInput::RgbUnit => px[c] / 255.0,
                        };
                    }
                });
                [1, 3, side, side]
            }
            DetectorModel::Centernet => {
                let input = &mut self.input;
                self.resizer
                    .each_pixel(rgb, |i, px| input[i * 3..i * 3 + 3].copy_from_slice(&px));
                [1, side, side, 3]
            }
        }
    }
}

impl CocoModel for CocoDetector {
    fn detect(
        &mut self,
        rgb: &[u8],
        width: usize,
        height: usize,
        out: &mut CocoOutput,
    ) -> Result<(), PerceptionError> {
        th_types::observation::check_image_size(width, height)?;
        if rgb.len() < width * height * 3 {
            return Err(PerceptionError::ImageBytes {
                got: rgb.len(),
                width,
                height,
            });
        }
        let shape = self.preprocess(rgb, width, height);
        self.engine.run(&self.input, &shape, &mut self.outputs)?;
        let side = self.model.input_side();
        let min = self.cfg.min_score_threshold();
        match self.model {
            DetectorModel::Nanodet => {
                decode::decode_nanodet(&self.outputs, side, &self.classes, min, &mut self.raw)?
            }
            DetectorModel::Centernet => {
                decode::decode_centernet(&self.outputs, &self.classes, min, &mut self.raw)?
            }
        }
        decode::nms(&mut self.raw, self.cfg.nms_iou, self.cfg.max_detections);
        if !self.cfg.class_score_thresholds.is_empty() {
            let cfg = &self.cfg;
            self.raw
                .retain(|b| b.score >= cfg.threshold_for(crate::coco::coco_to_category(b.class_id)));
        }
        let (sx, sy) = (width as f32 / side as f32, height as f32 / side as f32);
        out.boxes.extend(self.raw.iter().map(|b| CocoBox {
            class_id: b.class_id,
            score: b.score,
            bbox: [b.bbox[0] * sx, b.bbox[1] * sy, b.bbox[2] * sx, b.bbox[3] * sy],
            mask: None,
        }));
        Ok(())
    }
}

/// Opens the engine `cfg.engine` asks for.
fn open_engine(cfg: &DetectorConfig, model: &Path) -> Result<Box<dyn Engine>, PerceptionError> {
    let lib = cfg.locate_ort_library();
    let side = cfg.model.input_side();
    let shape = match cfg.model {
        DetectorModel::Nanodet => [1, 3, side, side],
        DetectorModel::Centernet => [1, side, side, 3],
    };
    match (cfg.engine, lib) {
        (EngineKind::Tract, _) => Ok(Box::new(TractEngine::load(model, &shape)?)),
        (EngineKind::Ort | EngineKind::Auto, Ok(lib)) => {
            Ok(Box::new(OrtEngine::load(model, &lib, cfg.threads)?))
        }
        (EngineKind::Ort, Err(missing)) => Err(PerceptionError::LibraryMissing(missing)),
        (EngineKind::Auto, Err(missing)) => {
            tracing::warn!(
                "{missing}; running {} on tract (about 4x slower) meanwhile",
                cfg.model.name()
            );
            Ok(Box::new(TractEngine::load(model, &shape)?))
        }
    }
}
