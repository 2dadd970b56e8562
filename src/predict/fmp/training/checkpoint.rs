//! Checkpoints: the state saved beside the weights and the optimiser every
//! `checkpoint_every` steps, a fresh start, and resuming from
//! `<out>/checkpoint/`.

use std::path::Path;

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use super::inputs::TrainingData;
use super::validation::evenly_spaced;
use super::{TrainConfig, TrainError};
use crate::predict::fmp::Net;
use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::data::norm_stats;
use crate::predict::fmp::model::NormStats;
use crate::predict::model_file;

/// The state saved next to a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct CheckpointState {
    pub(super) step: usize,
    pub(super) best_step: usize,
    pub(super) best_val: f64,
    pub(super) seconds: f64,
    pub(super) train_seconds: f64,
    pub(super) windows_seen: usize,
    pub(super) norm: NormStats,
    pub(super) net: NetConfig,
    pub(super) seed: u64,
}

/// A state at step 0 and its network: fresh weights from the seed with the
/// normalisation measured on the training windows, or, with `config.init`,
/// that model's weights and normalisation (its architecture must be
/// `config.net`).
pub(super) fn fresh_start(
    data: &TrainingData,
    config: &TrainConfig,
    device: &Device,
) -> Result<(Net, CheckpointState), TrainError> {
    let net_cfg = &config.net;
    let (net, norm) = match &config.init {
        Some(folder) => {
            let (net, meta) = model_file::load(folder, device)?;
            if meta.net != *net_cfg {
                return Err(TrainError::Config(format!(
                    "{}: init model has a different architecture ({:?}) from the run's ({:?})",
                    folder.display(),
                    meta.net,
                    net_cfg
                )));
            }
            (net, meta.norm)
        }
        None => (
            Net::new(net_cfg, config.seed, device),
            norm_stats(
                &data.train_seqs,
                &evenly_spaced(data.train_refs.clone(), 4000),
                net_cfg,
            ),
        ),
    };
    let state = CheckpointState {
        step: 0,
        best_step: 0,
        best_val: f64::INFINITY,
        seconds: 0.0,
        train_seconds: 0.0,
        windows_seen: 0,
        norm,
        net: net_cfg.clone(),
        seed: config.seed,
    };
    Ok((net, state))
}

/// The network, the optimiser and the state of the checkpoint in `ckpt`;
/// refuses a checkpoint of a different model configuration.
pub(super) fn resume(
    ckpt: &Path,
    config: &TrainConfig,
    optim: ModuleOptimizer,
    device: &Device,
) -> Result<(Net, ModuleOptimizer, CheckpointState), TrainError> {
    let net_cfg = &config.net;
    let state_path = ckpt.join("state.json");
    let text =
        std::fs::read_to_string(&state_path).map_err(|source| model_file::ModelFileError::Io {
            path: state_path.clone(),
            source,
        })?;
    let state: CheckpointState =
        serde_json::from_str(&text).map_err(|e| model_file::ModelFileError::Invalid {
            path: state_path.clone(),
            problem: format!("not a checkpoint state: {e}"),
        })?;
    if state.net != *net_cfg {
        return Err(TrainError::Config(format!(
            "{}: the checkpoint was trained with a different model configuration ({:?}); resume with the same model configuration",
            state_path.display(),
            state.net
        )));
    }
    let wpath = ckpt.join("model.bpk");
    let net = Net::new(net_cfg, config.seed, device)
        .try_load_file(&wpath)
        .map_err(|e| model_file::ModelFileError::Invalid {
            path: wpath.clone(),
            problem: format!("cannot load checkpoint: {e}"),
        })?;
    let opath = ckpt.join("optim.bpk");
    let optim = optim
        .load(&opath)
        .map_err(|e| model_file::ModelFileError::Invalid {
            path: opath.clone(),
            problem: format!("cannot load optimiser state: {e}"),
        })?;
    Ok((net, optim, state))
}

/// Writes the weights, the optimiser and the state to `dir` (the weights
/// and the optimiser each to a temporary file renamed into place).
pub(super) fn save_checkpoint(
    dir: &Path,
    net: &Net,
    optim: &ModuleOptimizer,
    state: &CheckpointState,
) -> Result<(), TrainError> {
    std::fs::create_dir_all(dir).map_err(|source| model_file::ModelFileError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let tmp = dir.join("model.tmp.bpk");
    net.save_file(&tmp)
        .map_err(|e| TrainError::Config(format!("{}: could not save: {e}", tmp.display())))?;
    std::fs::rename(&tmp, dir.join("model.bpk")).map_err(|source| {
        model_file::ModelFileError::Io {
            path: dir.join("model.bpk"),
            source,
        }
    })?;
    let otmp = dir.join("optim.tmp.bpk");
    optim
        .save(&otmp)
        .map_err(|e| TrainError::Config(format!("{}: could not save: {e}", otmp.display())))?;
    std::fs::rename(&otmp, dir.join("optim.bpk")).map_err(|source| {
        model_file::ModelFileError::Io {
            path: dir.join("optim.bpk"),
            source,
        }
    })?;
    crate::io::write_json(&dir.join("state.json"), state).map_err(|source| {
        model_file::ModelFileError::Io {
            path: dir.join("state.json"),
            source,
        }
    })?;
    Ok(())
}
