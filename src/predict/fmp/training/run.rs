//! The step loop of training: draw, step, validate and keep the best
//! weights, checkpoint; with a progress bar on a terminal or log lines.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use burn::optim::ModuleOptimizer;
use burn::prelude::*;

use super::checkpoint::{CheckpointState, save_checkpoint};
use super::inputs::TrainingData;
use super::metadata::finish_meta;
use super::step::{TrainEngine, step_draw, train_step};
use super::validation::validate;
use super::{TrainConfig, TrainError};
use crate::predict::fmp::Net;
use crate::predict::fmp::data::{WindowRef, batch};
use crate::predict::fmp::model::NormStats;
use crate::predict::model_file::{self, ModelMeta, ValidationInfo};

/// Where progress goes: a bar on a terminal, log lines otherwise, nothing
/// when progress is off.
pub(super) struct Progress {
    bar: indicatif::ProgressBar,
    log: bool,
}

impl Progress {
    /// The bar (hidden unless progress is on and stderr is a terminal),
    /// starting at `step`.
    pub(super) fn new(config: &TrainConfig, step: usize) -> Self {
        let bar = if config.progress && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(config.steps as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(step as u64);
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        let log = config.progress && !std::io::stderr().is_terminal();
        Progress { bar, log }
    }

    /// The line that opens a run (when progress is on).
    pub(super) fn announce(&self, config: &TrainConfig, net: &Net, data: &TrainingData) {
        let net_cfg = &config.net;
        if config.progress {
            eprintln!(
                "training {} (hidden {}, {} parameters) on {} windows ({} sequences), validating on {} windows of {}; backend {}, {} gradients",
                net_cfg.kind,
                net_cfg.hidden,
                net.num_params(),
                data.train_refs.len(),
                data.train_seqs.len(),
                data.val_refs.len(),
                config.val_subject,
                config.backend,
                config
                    .engine
                    .resolve(net_cfg.kind, config.backend)
                    .unwrap_or(config.engine)
            );
        }
    }

    /// Clears the bar.
    pub(super) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// The losses and the best validation seen so far.
pub(super) struct Tally {
    /// Loss of the first step of this run (NaN before it).
    pub(super) first_loss: f64,
    /// Loss of the last step.
    pub(super) last_loss: f64,
    /// Exponential moving average of the loss, for display.
    ema: f64,
    /// Validation of the kept weights.
    pub(super) best_validation: Option<ValidationInfo>,
}

impl Tally {
    /// Nothing seen yet.
    pub(super) fn new() -> Self {
        Tally {
            first_loss: f64::NAN,
            last_loss: f64::NAN,
            ema: f64::NAN,
            best_validation: None,
        }
    }
}

/// What the step loop reads.
pub(super) struct StepLoop<'a> {
    /// The run's settings.
    pub(super) config: &'a TrainConfig,
    /// Sequences and windows.
    pub(super) data: &'a TrainingData,
    /// The autodiff device of the optimiser steps.
    pub(super) device: &'a Device,
    /// The device validation runs on.
    pub(super) inner: &'a Device,
    /// Input normalisation.
    pub(super) norm: &'a NormStats,
    /// The checkpoint folder.
    pub(super) ckpt: &'a Path,
    /// Progress output.
    pub(super) progress: &'a Progress,
    /// When this run's loop started.
    pub(super) started: Instant,
    /// Seconds trained before a resume.
    pub(super) seconds_before: f64,
    /// The gradients' engine (resolved).
    pub(super) engine: TrainEngine,
}

impl StepLoop<'_> {
    /// Steps until `config.steps` or `max_minutes`; returns the network.
    pub(super) fn run(
        &self,
        mut net: Net,
        optim: &mut ModuleOptimizer,
        state: &mut CheckpointState,
        meta: &mut ModelMeta,
        tally: &mut Tally,
    ) -> Result<Net, TrainError> {
        let config = self.config;
        if config.init.is_some() && state.step == 0 && !self.data.val_refs.is_empty() {
            // The starting model is a candidate too: a fine-tune that never
            // beats it keeps it.
            self.validate_and_keep(&net, state, meta, tally)?;
        }
        while state.step < config.steps {
            if config.max_minutes > 0.0
                && self.started.elapsed().as_secs_f64() > config.max_minutes * 60.0
            {
                if config.progress {
                    eprintln!(
                        "stopping at step {}: the time budget (max_minutes = {}) is reached",
                        state.step, config.max_minutes
                    );
                }
                break;
            }
            net = self.step(net, optim, state, tally)?;
            let at_end = state.step == config.steps;
            if (state.step.is_multiple_of(config.val_every.max(1)) || at_end)
                && !self.data.val_refs.is_empty()
            {
                self.validate_and_keep(&net, state, meta, tally)?;
            } else if self.progress.log && state.step.is_multiple_of(20) {
                let ema = tally.ema;
                eprintln!("step {} loss {ema:.4}", state.step);
            }
            if state.step.is_multiple_of(config.checkpoint_every.max(1)) {
                save_checkpoint(self.ckpt, &net, optim, state)?;
            }
        }
        Ok(net)
    }

    /// One optimiser step on step `state.step`'s draw; an error when the
    /// loss is not finite.
    fn step(
        &self,
        net: Net,
        optim: &mut ModuleOptimizer,
        state: &mut CheckpointState,
        tally: &mut Tally,
    ) -> Result<Net, TrainError> {
        let config = self.config;
        let net_cfg = &config.net;
        let train_refs = &self.data.train_refs;
        let t0 = Instant::now();
        let (idx, masks) = step_draw(config, train_refs.len(), state.step);
        let refs: Vec<WindowRef> = idx.iter().map(|&i| train_refs[i]).collect();
        let b = match &config.augmentation {
            Some(a) => a.training_batch(
                &self.data.train_seqs,
                &refs,
                net_cfg,
                config.seed,
                state.step,
            ),
            None => batch(&self.data.train_seqs, &refs, net_cfg),
        };
        let (net, value) = train_step(
            net,
            optim,
            &b,
            &masks,
            self.norm,
            net_cfg,
            config.lr_at(state.step),
            config.beta_nll,
            self.device,
            self.engine,
        );
        if !value.is_finite() {
            return Err(TrainError::Diverged {
                step: state.step,
                loss: value,
            });
        }
        state.train_seconds += t0.elapsed().as_secs_f64();
        state.windows_seen += config.batch;
        state.step += 1;
        if tally.first_loss.is_nan() {
            tally.first_loss = value;
        }
        tally.last_loss = value;
        tally.ema = if tally.ema.is_nan() {
            value
        } else {
            0.95 * tally.ema + 0.05 * value
        };
        let ema = tally.ema;
        self.progress.bar.set_position(state.step as u64);
        self.progress.bar.set_message(format!("loss {ema:.4}"));
        state.seconds = self.seconds_before + self.started.elapsed().as_secs_f64();
        Ok(net)
    }

    /// Validates `net`, reports it, and saves it as the model when it beats
    /// the best validation so far.
    fn validate_and_keep(
        &self,
        net: &Net,
        state: &mut CheckpointState,
        meta: &mut ModelMeta,
        tally: &mut Tally,
    ) -> Result<(), TrainError> {
        let config = self.config;
        let v = validate(
            net,
            &self.data.val_seqs,
            &self.data.val_refs,
            self.norm,
            &config.net,
            config.val_samples,
            config.augmentation.as_ref(),
            self.inner,
        );
        let ema = tally.ema;
        let msg = format!(
            "step {} loss {ema:.4} | val {} loss {:.4} mpjpe {:.4} m (400/1000/2000 ms {:.3}/{:.3}/{:.3}) | {:.0} windows/s",
            state.step,
            config.val_subject,
            v.loss,
            v.mpjpe,
            v.mpjpe_400_1000_2000[0],
            v.mpjpe_400_1000_2000[1],
            v.mpjpe_400_1000_2000[2],
            state.windows_seen as f64 / state.train_seconds.max(1e-9)
        );
        if self.progress.log {
            eprintln!("{msg}");
        } else {
            self.progress.bar.println(msg);
        }
        if v.mpjpe < state.best_val {
            state.best_val = v.mpjpe;
            state.best_step = state.step;
            meta.validation = Some(v.clone());
            tally.best_validation = Some(v);
            finish_meta(meta, state);
            model_file::save(&config.out, &net.valid(), meta)?;
        }
        Ok(())
    }
}
