//! Inference engines behind the COCO detectors: ONNX Runtime (loaded at run time from a shared
//! library, `ort` with `load-dynamic`) and tract (pure Rust, always available).

use crate::error::PerceptionError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// One output tensor of a run, copied out of the engine (buffers are reused across frames).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputTensor {
    pub name: String,
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// A loaded model with one f32 input of a fixed shape.
pub trait Engine: Send {
    /// "ort" or "tract".
    fn name(&self) -> &'static str;
    /// Runs one input (`shape`'s element count, row-major) and fills `outputs` in the model's
    /// output order.
    fn run(
        &mut self,
        input: &[f32],
        shape: &[usize],
        outputs: &mut Vec<OutputTensor>,
    ) -> Result<(), PerceptionError>;
}

fn model_err(path: &Path, what: impl std::fmt::Display) -> PerceptionError {
    PerceptionError::ModelFile {
        path: path.display().to_string(),
        reason: what.to_string(),
    }
}

/// The ONNX Runtime environment of this process (the library is loaded once per process).
static ORT_ENV: OnceLock<Result<ort::environment::Environment, String>> = OnceLock::new();

fn ort_environment(library: &Path) -> Result<&'static ort::environment::Environment, PerceptionError> {
    let env = ORT_ENV.get_or_init(|| {
        let builder = ort::init_from(library).map_err(|e| e.to_string())?;
        builder.with_name("trihelper").build().map_err(|e| e.to_string())
    });
    env.as_ref().map_err(|e| PerceptionError::RuntimeLibrary {
        path: library.display().to_string(),
        reason: e.clone(),
    })
}

/// ONNX Runtime session (`ort`, library loaded from `library` at run time).
pub struct OrtEngine {
    session: ort::session::Session,
    path: PathBuf,
}

impl OrtEngine {
    /// Loads `model` with `threads` intra-op threads (>= 1).
    pub fn load(model: &Path, library: &Path, threads: usize) -> Result<OrtEngine, PerceptionError> {
        if !library.is_file() {
            return Err(PerceptionError::RuntimeLibrary {
                path: library.display().to_string(),
                reason: "file not found".into(),
            });
        }
        let env = ort_environment(library)?;
        let session = ort::session::Session::builder(env)
            .and_then(|b| b.with_intra_threads(threads.max(1)).map_err(ort::Error::from))
            .and_then(|mut b| b.commit_from_file(model))
            .map_err(|e| model_err(model, e))?;
        Ok(OrtEngine {
            session,
            path: model.to_path_buf(),
        })
    }
}

impl Engine for OrtEngine {
    fn name(&self) -> &'static str {
        "ort"
    }

    fn run(
        &mut self,
        input: &[f32],
        shape: &[usize],
        outputs: &mut Vec<OutputTensor>,
    ) -> Result<(), PerceptionError> {
        let tensor = ort::value::TensorRef::from_array_view((shape.to_vec(), input))
            .map_err(|e| model_err(&self.path, e))?;
        let result = self
            .session
            .run(ort::inputs![tensor])
            .map_err(|e| model_err(&self.path, e))?;
        outputs.resize_with(result.len(), OutputTensor::default);
        for (out, (name, value)) in outputs.iter_mut().zip(result.iter()) {
            let (shp, data) = value
                .try_extract_tensor::<f32>()
                .map_err(|e| model_err(&self.path, format!("output {name}: {e}")))?;
            out.name.clear();
            out.name.push_str(name);
            out.shape.clear();
            out.shape.extend(shp.iter().map(|&d| d.max(0) as usize));
            out.data.clear();
            out.data.extend_from_slice(data);
        }
        Ok(())
    }
}

/// tract plan (pure Rust, single-threaded).
pub struct TractEngine {
    plan: std::sync::Arc<tract_onnx::prelude::TypedRunnableModel>,
    names: Vec<String>,
    path: PathBuf,
}

impl TractEngine {
    /// Loads `model` with its input fixed to `shape`.
    pub fn load(model: &Path, shape: &[usize]) -> Result<TractEngine, PerceptionError> {
        use tract_onnx::prelude::*;
        let typed = tract_onnx::onnx()
            .model_for_path(model)
            .and_then(|m| m.with_input_fact(0, f32::fact(shape).into()))
            .and_then(|m| m.into_optimized())
            .map_err(|e| model_err(model, format!("{e:#}")))?;
        let names = typed
            .output_outlets()
            .map_err(|e| model_err(model, e))?
            .iter()
            .map(|o| typed.node(o.node).name.clone())
            .collect();
        let plan = typed.into_runnable().map_err(|e| model_err(model, e))?;
        Ok(TractEngine {
            plan,
            names,
            path: model.to_path_buf(),
        })
    }
}

impl Engine for TractEngine {
    fn name(&self) -> &'static str {
        "tract"
    }

    fn run(
        &mut self,
        input: &[f32],
        shape: &[usize],
        outputs: &mut Vec<OutputTensor>,
    ) -> Result<(), PerceptionError> {
        use tract_onnx::prelude::*;
        let t = Tensor::from_shape(shape, input).map_err(|e| model_err(&self.path, e))?;
        let result = self
            .plan
            .run(tvec!(t.into()))
            .map_err(|e| model_err(&self.path, e))?;
        outputs.resize_with(result.len(), OutputTensor::default);
        for (i, (out, value)) in outputs.iter_mut().zip(result.iter()).enumerate() {
            let view = value
                .to_plain_array_view::<f32>()
                .map_err(|e| model_err(&self.path, format!("output {i}: {e}")))?;
            out.name.clear();
            out.name.push_str(self.names.get(i).map_or("", String::as_str));
            out.shape.clear();
            out.shape.extend_from_slice(view.shape());
            out.data.clear();
            out.data.extend(view.iter().copied());
        }
        Ok(())
    }
}
