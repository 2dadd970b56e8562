//! The calibration file beside an ONNX model (`<file>.json`): what
//! `safehri calibrate` fitted, bound to the file by its size and checksum.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::CALIBRATION_FORMAT;
use crate::predict::model_file::{ModelFileError, ModelMeta, invalid};
use crate::predict::oms::OmsConfig;
use crate::predict::sigma_cal::SigmaCalibration;
use crate::predict::umd::UmdCalibration;

/// Where `safehri calibrate` keeps an ONNX model's calibration: `<file>.json`.
pub fn calibration_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// The calibration file beside an ONNX model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OnnxCalibration {
    /// Always [`CALIBRATION_FORMAT`].
    pub format: String,
    /// 1.
    pub version: u32,
    /// Size of the ONNX file it belongs to.
    pub onnx_bytes: u64,
    /// FNV-1a 64 of that file, hex.
    pub onnx_fnv1a64: String,
    /// The UMD threshold.
    pub umd: Option<UmdCalibration>,
    /// OMS parameters.
    pub oms: OmsConfig,
    /// The σ factor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma_calibration: Option<SigmaCalibration>,
    /// The conformal factors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conformal: Option<crate::predict::conformal::ConformalCalibration>,
    /// The conformal factors of other sensor noises.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub conformal_by_noise: Vec<crate::predict::conformal::ConformalCalibration>,
}

/// Reads the calibration file of an ONNX model when there is one; refuses
/// one written for another file.
pub fn read_calibration(
    onnx: &Path,
    bytes: u64,
    fnv: &str,
) -> Result<Option<OnnxCalibration>, ModelFileError> {
    let path = calibration_path(onnx);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(ModelFileError::Io { path, source }),
    };
    let cal: OnnxCalibration = serde_json::from_str(&text)
        .map_err(|e| invalid(&path, format!("not a calibration file: {e}")))?;
    if cal.format != CALIBRATION_FORMAT || cal.version != 1 {
        return Err(invalid(
            &path,
            format!(
                "format {:?} version {}; expected \"{CALIBRATION_FORMAT}\" version 1",
                cal.format, cal.version
            ),
        ));
    }
    if cal.onnx_bytes != bytes || cal.onnx_fnv1a64 != fnv {
        return Err(invalid(
            &path,
            format!(
                "written for another file ({} bytes, checksum {}; {} has {bytes} bytes, checksum {fnv}): \
                 rerun `safehri calibrate` on it or delete this file",
                cal.onnx_bytes,
                cal.onnx_fnv1a64,
                onnx.display()
            ),
        ));
    }
    if let Some(u) = &cal.umd
        && !(u.threshold.is_finite() && u.threshold >= 0.0)
    {
        return Err(invalid(&path, "umd.threshold is not a non-negative number"));
    }
    Ok(Some(cal))
}

/// Writes the calibration of `meta` beside the ONNX file it belongs to
/// (atomically); returns the file written.
pub fn write_calibration(onnx: &Path, meta: &ModelMeta) -> Result<PathBuf, ModelFileError> {
    let path = calibration_path(onnx);
    let cal = OnnxCalibration {
        format: CALIBRATION_FORMAT.into(),
        version: 1,
        onnx_bytes: meta.weights_bytes,
        onnx_fnv1a64: meta.weights_fnv1a64.clone(),
        umd: meta.umd.clone(),
        oms: meta.oms,
        sigma_calibration: meta.sigma_calibration.clone(),
        conformal: meta.conformal.clone(),
        conformal_by_noise: meta.conformal_by_noise.clone(),
    };
    crate::io::write_json(&path, &cal).map_err(|source| ModelFileError::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}
