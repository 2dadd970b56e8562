//! Turns a `--predictor` argument into a predictor.

use std::path::Path;

use super::{ConstantVelocity, PredictError, Predictor, ZeroVelocity};

/// Builds the predictor named by `spec`: `zero-velocity`,
/// `constant-velocity`, the path of a model folder, or of an `.onnx` file.
pub fn predictor_from_spec(spec: &str) -> Result<Box<dyn Predictor>, PredictError> {
    match spec {
        "zero-velocity" | "zerovel" => Ok(Box::new(ZeroVelocity)),
        "constant-velocity" | "constvel" => Ok(Box::new(ConstantVelocity)),
        path => {
            let p = Path::new(path);
            if !p.exists() {
                return Err(PredictError::Model(format!(
                    "{path}: no such predictor: expected zero-velocity, constant-velocity, a model folder or an .onnx file"
                )));
            }
            Ok(Box::new(load_learned(p)?))
        }
    }
}

/// The backend learned predictors run on: `$SAFEHRI_BACKEND` (flex or
/// ndarray) or flex, the faster of the two measured here.
pub fn default_backend() -> super::fmp::training::Backend {
    std::env::var("SAFEHRI_BACKEND")
        .ok()
        .and_then(|b| b.parse().ok())
        .unwrap_or(super::fmp::training::Backend::Flex)
}

/// Loads a model folder (`model.json` + `model.bpk`) as a learned predictor
/// on [`default_backend`], or an `.onnx` file in the predictor contract.
pub fn load_learned(folder: &Path) -> Result<super::fmp::LearnedPredictor, PredictError> {
    super::fmp::LearnedPredictor::load(folder, default_backend())
        .map_err(|e| PredictError::Model(e.to_string()))
}
