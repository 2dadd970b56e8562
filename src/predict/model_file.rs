//! Model folders: `model.bpk` (burnpack weights) next to `model.json`
//! (architecture, frame, normalisation, UMD threshold, OMS parameters,
//! training provenance and validation figures). Loading checks the JSON, the
//! weight file's size and checksum, and the weights' shapes, and names the
//! file and the problem when one fails.

use std::path::{Path, PathBuf};

use burn::prelude::*;
use serde::{Deserialize, Serialize};

use super::fmp::Net;
use super::fmp::config::NetConfig;
use super::fmp::model::NormStats;
use super::oms::OmsConfig;
use super::umd::UmdCalibration;

/// The metadata file's name inside a model folder.
pub const META_FILE: &str = "model.json";
/// The weight file's name inside a model folder.
pub const WEIGHTS_FILE: &str = "model.bpk";
/// The `format` field every metadata file carries.
pub const FORMAT: &str = "safehri-motion-model";
/// The metadata version this build reads and writes.
pub const VERSION: u32 = 1;

/// Where the weights came from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// Training subjects.
    pub subjects: Vec<String>,
    /// Training actions.
    pub actions: Vec<String>,
    /// Seed of initialisation, batches and masks.
    pub seed: u64,
    /// Optimiser steps taken.
    pub steps: usize,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate (the first step's, with a decay).
    pub lr: f64,
    /// The learning rate the exponential decay reaches at the step budget
    /// (absent: constant).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lr_final: Option<f64>,
    /// Adam weight decay (L2 added to the gradient, as PyTorch's Adam).
    pub weight_decay: f64,
    /// Gradient clipping (per-parameter L2 norm).
    pub grad_clip: f64,
    /// β of the β-NLL weighting of the loss (0, and absent in older files:
    /// the paper's Eq. 3).
    #[serde(default)]
    pub beta_nll: f64,
    /// Window stride of the training windows, frames.
    pub stride: usize,
    /// Training windows available.
    pub windows: usize,
    /// Measured training throughput, windows per second.
    pub windows_per_s: f64,
    /// Wall-clock training minutes.
    pub minutes: f64,
    /// Backend trained on.
    pub backend: String,
    /// The code that computed the gradients (`native` or `burn`; absent in
    /// older files: burn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<String>,
    /// Git commit of the code that trained it.
    pub commit: String,
    /// The step whose weights were kept (best validation).
    pub best_step: usize,
    /// The sensor training windows were observed through (absent: clean).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub augmentation: Option<crate::predict::fmp::training::NoiseAugmentation>,
    /// The model this run started from (absent: fresh weights).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initialised_from: Option<InitialModel>,
}

/// The model a training run started from, for the provenance: a run's
/// `steps` and `minutes` are its own, the starting model's are here.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialModel {
    /// Its folder as given.
    pub folder: String,
    /// Its weights' FNV-1a hash.
    pub weights_fnv1a64: String,
    /// Its own training steps.
    pub steps: usize,
    /// Its own training minutes.
    pub minutes: f64,
}

/// Validation figures of the kept weights.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ValidationInfo {
    /// Validation subject.
    pub subject: String,
    /// Validation windows.
    pub windows: usize,
    /// Training loss on them (Eq. 3 or MSE).
    pub loss: f64,
    /// MPJPE (metres, the model's joints, working frame) of the sample mean,
    /// averaged over all predicted frames.
    pub mpjpe: f64,
    /// MPJPE at 400, 1000 and 2000 ms (the last predicted frame where fewer are predicted).
    pub mpjpe_400_1000_2000: Vec<f64>,
}

/// The contents of `model.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelMeta {
    /// Always [`FORMAT`].
    pub format: String,
    /// [`VERSION`].
    pub version: u32,
    /// Architecture and frame.
    pub net: NetConfig,
    /// Input normalisation.
    pub norm: NormStats,
    /// Size of `model.bpk`, bytes.
    pub weights_bytes: u64,
    /// FNV-1a 64 checksum of `model.bpk`, hex.
    pub weights_fnv1a64: String,
    /// Calibrated UMD threshold (`safehri calibrate`); `None` until then.
    pub umd: Option<UmdCalibration>,
    /// OMS parameters.
    pub oms: OmsConfig,
    /// The post-hoc factor on the aleatoric σ (`safehri calibrate`); absent:
    /// the network's σ as it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_calibration: Option<crate::predict::sigma_cal::SigmaCalibration>,
    /// The conformal factors on the OMS sample's σ (`safehri calibrate`);
    /// absent in older files: `inflation = "conformal"` then asks for a
    /// calibration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conformal: Option<crate::predict::conformal::ConformalCalibration>,
    /// Conformal factors fitted on the same windows read through other
    /// sensor noises (`safehri calibrate --conformal-noise-m`), each with
    /// its sensor; absent in older files.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub conformal_by_noise: Vec<crate::predict::conformal::ConformalCalibration>,
    /// Training provenance.
    pub training: TrainingInfo,
    /// Validation of the kept weights.
    pub validation: Option<ValidationInfo>,
}

impl ModelMeta {
    /// Every conformal calibration of the model: the one of its UMD's
    /// sensor, then those of other noises.
    pub fn conformal_calibrations(&self) -> Vec<&crate::predict::conformal::ConformalCalibration> {
        self.conformal
            .iter()
            .chain(&self.conformal_by_noise)
            .collect()
    }
}

/// Errors of reading or writing a model folder; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file's content is not what was expected.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        problem: String,
    },
}

/// FNV-1a 64 of a byte string, hex.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// A [`ModelFileError::Invalid`] naming `path`.
pub(crate) fn invalid(path: &Path, problem: impl Into<String>) -> ModelFileError {
    ModelFileError::Invalid {
        path: path.to_owned(),
        problem: problem.into(),
    }
}

/// Reads and checks `model.json` of a folder.
pub fn read_meta(folder: &Path) -> Result<ModelMeta, ModelFileError> {
    let path = folder.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| ModelFileError::Io {
        path: path.clone(),
        source,
    })?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| invalid(&path, format!("not valid JSON: {e}")))?;
    match value.get("format").and_then(|f| f.as_str()) {
        Some(FORMAT) => {}
        other => {
            return Err(invalid(
                &path,
                format!("format is {other:?}; expected \"{FORMAT}\" (not a safehri model file)"),
            ));
        }
    }
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == VERSION as u64 => {}
        other => {
            return Err(invalid(
                &path,
                format!("version {other:?}; this build reads version {VERSION}"),
            ));
        }
    }
    let meta: ModelMeta =
        serde_json::from_value(value).map_err(|e| invalid(&path, format!("bad metadata: {e}")))?;
    meta.net
        .validate()
        .map_err(|e| invalid(&path, format!("net: {e}")))?;
    meta.norm
        .validate(&meta.net)
        .map_err(|e| invalid(&path, format!("norm: {e}")))?;
    if !(meta.oms.lambda > 0.0 && meta.oms.e_max > 0.0) {
        return Err(invalid(&path, "oms: lambda and e_max must be positive"));
    }
    if let Some(u) = &meta.umd
        && !(u.threshold.is_finite() && u.threshold >= 0.0)
    {
        return Err(invalid(
            &path,
            format!(
                "umd.threshold = {} is not a non-negative number",
                u.threshold
            ),
        ));
    }
    Ok(meta)
}

/// Writes `model.json` atomically.
pub fn write_meta(folder: &Path, meta: &ModelMeta) -> Result<(), ModelFileError> {
    let path = folder.join(META_FILE);
    crate::io::write_json(&path, meta).map_err(|source| ModelFileError::Io { path, source })
}

/// Saves a network and its metadata into `folder` (weights first, through a
/// temporary file; the metadata records their size and checksum).
pub fn save(folder: &Path, net: &Net, meta: &mut ModelMeta) -> Result<(), ModelFileError> {
    std::fs::create_dir_all(folder).map_err(|source| ModelFileError::Io {
        path: folder.to_owned(),
        source,
    })?;
    let path = folder.join(WEIGHTS_FILE);
    let tmp = folder.join(format!("{WEIGHTS_FILE}.tmp"));
    net.save_file(&tmp)
        .map_err(|e| invalid(&tmp, format!("could not save the weights: {e}")))?;
    // burn may append its own extension; accept either name.
    let written = if tmp.exists() {
        tmp.clone()
    } else {
        tmp.with_extension("tmp.bpk")
    };
    let bytes = std::fs::read(&written).map_err(|source| ModelFileError::Io {
        path: written.clone(),
        source,
    })?;
    std::fs::rename(&written, &path).map_err(|source| ModelFileError::Io {
        path: path.clone(),
        source,
    })?;
    meta.weights_bytes = bytes.len() as u64;
    meta.weights_fnv1a64 = fnv1a64(&bytes);
    write_meta(folder, meta)
}

/// Loads a model folder onto `device`: metadata, checksum, then weights.
pub fn load(folder: &Path, device: &Device) -> Result<(Net, ModelMeta), ModelFileError> {
    if !folder.is_dir() {
        return Err(invalid(
            folder,
            "not a model folder (expected a folder with model.json and model.bpk)",
        ));
    }
    let meta = read_meta(folder)?;
    let path = folder.join(WEIGHTS_FILE);
    let bytes = std::fs::read(&path).map_err(|source| ModelFileError::Io {
        path: path.clone(),
        source,
    })?;
    if bytes.len() as u64 != meta.weights_bytes || fnv1a64(&bytes) != meta.weights_fnv1a64 {
        return Err(invalid(
            &path,
            format!(
                "the weights do not match {META_FILE} ({} bytes, checksum {}; the metadata expects {} bytes, checksum {}): \
                 the file is corrupted or belongs to another model",
                bytes.len(),
                fnv1a64(&bytes),
                meta.weights_bytes,
                meta.weights_fnv1a64
            ),
        ));
    }
    let net = Net::new(&meta.net, 0, device)
        .try_load_file(&path)
        .map_err(|e| {
            invalid(
                &path,
                format!(
                    "the weights do not fit the {} architecture of {META_FILE} (hidden = {}): {e}",
                    meta.net.kind, meta.net.hidden
                ),
            )
        })?;
    Ok((net, meta))
}
