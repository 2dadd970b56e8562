//! The model file's metadata: its provenance at the start of a run, the
//! training figures brought up to date, and the last save when the run ends.

use super::checkpoint::CheckpointState;
use super::{TrainConfig, TrainError};
use crate::predict::fmp::Net;
use crate::predict::fmp::model::NormStats;
use crate::predict::model_file::{self, InitialModel, ModelMeta, TrainingInfo, ValidationInfo};
use crate::predict::oms::OmsConfig;

/// The metadata of a run's model file before any step (`windows` training
/// windows, normalised by `norm`), naming the model it started from.
pub(super) fn initial_meta(
    config: &TrainConfig,
    norm: &NormStats,
    windows: usize,
) -> Result<ModelMeta, TrainError> {
    let net_cfg = &config.net;
    let initialised_from = match &config.init {
        Some(folder) => {
            let m = model_file::read_meta(folder)?;
            Some(InitialModel {
                folder: folder.display().to_string(),
                weights_fnv1a64: m.weights_fnv1a64,
                steps: m.training.steps,
                minutes: m.training.minutes,
            })
        }
        None => None,
    };
    Ok(ModelMeta {
        format: model_file::FORMAT.into(),
        version: model_file::VERSION,
        net: net_cfg.clone(),
        norm: norm.clone(),
        weights_bytes: 0,
        weights_fnv1a64: String::new(),
        umd: None,
        oms: OmsConfig::default(),
        sigma_calibration: None,
        conformal: None,
        conformal_by_noise: Vec::new(),
        training: TrainingInfo {
            subjects: config.subjects.clone(),
            actions: config.actions.clone(),
            seed: config.seed,
            steps: 0,
            batch: config.batch,
            lr: config.lr,
            lr_final: config.lr_final,
            weight_decay: config.weight_decay,
            grad_clip: config.grad_clip,
            beta_nll: config.beta_nll,
            stride: config.stride,
            windows,
            windows_per_s: 0.0,
            minutes: 0.0,
            backend: config.backend.to_string(),
            engine: config
                .engine
                .resolve(config.net.kind, config.backend)
                .ok()
                .map(|e| e.to_string()),
            commit: commit(),
            best_step: 0,
            augmentation: config.augmentation,
            initialised_from,
        },
        validation: None,
    })
}

/// Copies the steps, the kept step, the minutes and the throughput of
/// `state` into `meta`.
pub(super) fn finish_meta(meta: &mut ModelMeta, state: &CheckpointState) {
    meta.training.steps = state.step;
    meta.training.best_step = state.best_step;
    meta.training.minutes = state.seconds / 60.0;
    meta.training.windows_per_s = state.windows_seen as f64 / state.train_seconds.max(1e-9);
}

/// The end of a run: without validation (or a validated save) the last
/// weights are kept; otherwise the kept weights' metadata is refreshed.
/// Returns the validation of the kept weights.
pub(super) fn save_final(
    config: &TrainConfig,
    net: &Net,
    state: &mut CheckpointState,
    meta: &mut ModelMeta,
    validated: bool,
    best_validation: Option<ValidationInfo>,
) -> Result<Option<ValidationInfo>, TrainError> {
    if !validated || !config.out.join(model_file::WEIGHTS_FILE).exists() {
        // No validation data (or no validated step): keep the last weights.
        state.best_step = state.step;
        finish_meta(meta, state);
        model_file::save(&config.out, &net.valid(), meta)?;
        Ok(best_validation)
    } else {
        // Refresh the provenance of the kept weights (steps, throughput).
        let mut kept = model_file::read_meta(&config.out)?;
        finish_meta(&mut kept, state);
        kept.training.best_step = state.best_step;
        model_file::write_meta(&config.out, &kept)?;
        Ok(kept.validation.clone().or(best_validation))
    }
}

/// The commit of the code (`SAFEHRI_COMMIT`, else `git rev-parse`), for the
/// provenance.
fn commit() -> String {
    if let Ok(c) = std::env::var("SAFEHRI_COMMIT") {
        return c;
    }
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}
