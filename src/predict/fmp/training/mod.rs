//! The training loop behind `safehri train`: Adam (lr 5e-4, weight decay
//! 1e-4, as the paper), batch 128, gradient clipping, the paper's
//! heteroscedastic loss for the FMP and MSE for Seq2Seq, model selection on
//! the validation subject, periodic checkpoints, resume, and determinism
//! under a seed (initial weights, batches and masks all derive from it; step
//! `k`'s batch and masks depend on `(seed, k)` only, so a resumed run draws
//! what an uninterrupted one would).
//!
//! A run goes through named stages, one file each: the settings are
//! checked, the data loaded (`inputs`), a fresh start or a resumed
//! checkpoint (`checkpoint`), the step loop (`run`, with each optimiser step
//! in `step` and validation in `validation`), and the model file's
//! metadata (`metadata`). [`Backend`] picks the device.

mod augment;
mod backend;
mod checkpoint;
mod inputs;
mod metadata;
mod run;
mod step;
mod validation;

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use super::config::NetConfig;
use crate::motion::MotionSource;
use crate::predict::model_file::{self, ValidationInfo};
use checkpoint::save_checkpoint;
use inputs::TrainingData;
use run::{Progress, StepLoop, Tally};

pub use augment::NoiseAugmentation;
pub use backend::Backend;
pub use step::{TrainEngine, batch_tensors, optimizer, step_draw, train_step};
pub use validation::validate;

/// Everything `safehri train` needs.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Architecture.
    pub net: NetConfig,
    /// Training subjects.
    pub subjects: Vec<String>,
    /// Training actions.
    pub actions: Vec<String>,
    /// Validation subject (model selection).
    pub val_subject: String,
    /// Batch size.
    pub batch: usize,
    /// Adam learning rate (the first step's).
    pub lr: f64,
    /// With a value, the learning rate decays exponentially from `lr` to
    /// this at step `steps` (siMLPe decays to 1e-5).
    pub lr_final: Option<f64>,
    /// Weight decay.
    pub weight_decay: f64,
    /// Gradient clipping: largest L2 norm of each parameter's gradient.
    pub grad_clip: f64,
    /// β of the β-NLL weighting of Eq. 3 (0 = the paper's loss exactly).
    pub beta_nll: f64,
    /// Stride between training windows, frames.
    pub stride: usize,
    /// Optimiser steps (the run stops earlier at `max_minutes`).
    pub steps: usize,
    /// Wall-clock bound, minutes (0 = none).
    pub max_minutes: f64,
    /// Seed.
    pub seed: u64,
    /// Validation (and best-model save) every this many steps.
    pub val_every: usize,
    /// Validation windows (evenly spaced over the validation subject).
    pub val_windows: usize,
    /// MC samples per validation window (FMP).
    pub val_samples: usize,
    /// Checkpoint every this many steps.
    pub checkpoint_every: usize,
    /// Output model folder; checkpoints go to `<out>/checkpoint/`.
    pub out: PathBuf,
    /// Continue from `<out>/checkpoint/`.
    pub resume: bool,
    /// Backend.
    pub backend: Backend,
    /// The code that computes the gradients.
    pub engine: TrainEngine,
    /// Show a progress bar (when stderr is a terminal) and log lines.
    pub progress: bool,
    /// Observe training and validation windows through a noisy, filtered
    /// sensor (None: clean windows).
    pub augmentation: Option<NoiseAugmentation>,
    /// Start from this model folder's weights and normalisation (same
    /// architecture) instead of fresh weights.
    pub init: Option<PathBuf>,
}

impl TrainConfig {
    /// The learning rate at `step`: `lr`, or its exponential decay towards
    /// `lr_final` over the step budget.
    pub fn lr_at(&self, step: usize) -> f64 {
        match self.lr_final {
            Some(end) if self.steps > 0 => {
                let progress = (step as f64 / self.steps as f64).min(1.0);
                self.lr * (end / self.lr).powf(progress)
            }
            _ => self.lr,
        }
    }

    /// The paper's optimiser settings around a network config.
    pub fn new(net: NetConfig, out: PathBuf) -> Self {
        TrainConfig {
            net,
            subjects: ["S1", "S6", "S7", "S8", "S9"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            actions: crate::motion::ACTIONS
                .iter()
                .map(|s| s.to_string())
                .collect(),
            val_subject: "S11".into(),
            batch: 128,
            lr: 5e-4,
            lr_final: None,
            weight_decay: 1e-4,
            grad_clip: 5.0,
            beta_nll: 0.0,
            stride: 1,
            steps: 10_000,
            max_minutes: 0.0,
            seed: 0,
            val_every: 200,
            val_windows: 256,
            val_samples: 4,
            checkpoint_every: 200,
            out,
            resume: false,
            backend: Backend::Flex,
            engine: TrainEngine::Auto,
            progress: true,
            augmentation: None,
            init: None,
        }
    }
}

/// What a training run reports.
#[derive(Clone, Debug, Serialize)]
pub struct TrainReport {
    /// Steps taken in total (including before a resume).
    pub steps: usize,
    /// Step of the kept weights.
    pub best_step: usize,
    /// Validation of the kept weights.
    pub validation: Option<ValidationInfo>,
    /// Loss of the first and last step of this run.
    pub first_loss: f64,
    /// Loss of the last step.
    pub last_loss: f64,
    /// Windows per second over the optimiser steps.
    pub windows_per_s: f64,
    /// Training windows available.
    pub windows: usize,
    /// Sequences missing from the data folder.
    pub missing: Vec<String>,
}

/// Errors of training.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Data could not be loaded.
    #[error(transparent)]
    Motion(#[from] crate::motion::MotionError),
    /// A model or checkpoint file could not be read or written.
    #[error(transparent)]
    File(#[from] model_file::ModelFileError),
    /// The configuration is unusable.
    #[error("{0}")]
    Config(String),
    /// The loss became NaN or infinite.
    #[error(
        "training diverged at step {step}: the loss is {loss}; lower the learning rate (lr) or raise the gradient clip (grad_clip)"
    )]
    Diverged {
        /// Step.
        step: usize,
        /// Loss value.
        loss: f64,
    },
}

/// Trains a network on `source` under `config`, writing the best validated
/// weights to `config.out` and checkpoints to `config.out/checkpoint/`.
pub fn train(source: &dyn MotionSource, config: &TrainConfig) -> Result<TrainReport, TrainError> {
    check_config(config)?;
    let base = config.backend.device().map_err(TrainError::Config)?;
    let device = base.clone().autodiff();
    let data = TrainingData::load(source, config)?;
    let ckpt = config.out.join("checkpoint");
    let optim = optimizer(config);
    let (net, mut optim, mut state) = if config.resume {
        checkpoint::resume(&ckpt, config, optim, &device)?
    } else {
        let (net, state) = checkpoint::fresh_start(&data, config, &device)?;
        (net, optim, state)
    };
    let norm = state.norm.clone();
    let mut meta = metadata::initial_meta(config, &norm, data.train_refs.len())?;
    let progress = Progress::new(config, state.step);
    progress.announce(config, &net, &data);
    let steps = StepLoop {
        config,
        data: &data,
        device: &device,
        inner: &base,
        norm: &norm,
        ckpt: &ckpt,
        progress: &progress,
        started: Instant::now(),
        seconds_before: state.seconds,
        engine: config
            .engine
            .resolve(config.net.kind, config.backend)
            .map_err(TrainError::Config)?,
    };
    let mut tally = Tally::new();
    let net = steps.run(net, &mut optim, &mut state, &mut meta, &mut tally)?;
    state.seconds = steps.seconds_before + steps.started.elapsed().as_secs_f64();
    save_checkpoint(&ckpt, &net, &optim, &state)?;
    let validation = metadata::save_final(
        config,
        &net,
        &mut state,
        &mut meta,
        !data.val_refs.is_empty(),
        tally.best_validation,
    )?;
    progress.finish();
    Ok(TrainReport {
        steps: state.step,
        best_step: state.best_step,
        validation,
        first_loss: tally.first_loss,
        last_loss: tally.last_loss,
        windows_per_s: state.windows_seen as f64 / state.train_seconds.max(1e-9),
        windows: data.train_refs.len(),
        missing: data.missing,
    })
}

/// Refuses an invalid model configuration and an empty batch.
fn check_config(config: &TrainConfig) -> Result<(), TrainError> {
    config
        .net
        .validate()
        .map_err(|e| TrainError::Config(format!("model: {e}")))?;
    if config.batch == 0 {
        return Err(TrainError::Config("batch must be at least 1".into()));
    }
    if let Some(a) = &config.augmentation {
        a.validate().map_err(TrainError::Config)?;
    }
    config
        .engine
        .resolve(config.net.kind, config.backend)
        .map_err(TrainError::Config)?;
    if config.init.is_some() && config.resume {
        return Err(TrainError::Config(
            "init and resume exclude each other: a resumed run continues its own checkpoint".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::fmp::config::ModelKind;

    #[test]
    fn the_learning_rate_decays_from_lr_to_lr_final_over_the_step_budget() {
        let mut c = TrainConfig::new(NetConfig::new(ModelKind::Mlp, 51), PathBuf::from("x"));
        c.lr = 1e-3;
        c.steps = 1000;
        assert_eq!(c.lr_at(0), 1e-3);
        assert_eq!(c.lr_at(700), 1e-3, "no decay without lr_final");
        c.lr_final = Some(1e-5);
        assert!((c.lr_at(0) - 1e-3).abs() < 1e-15);
        assert!((c.lr_at(500) - 1e-4).abs() < 1e-12, "{}", c.lr_at(500));
        assert!((c.lr_at(1000) - 1e-5).abs() < 1e-15);
        assert!(
            (c.lr_at(5000) - 1e-5).abs() < 1e-15,
            "held after the budget"
        );
    }
}
