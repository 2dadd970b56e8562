//! The training loop behind `safehri train`: Adam (lr 5e-4, weight decay
//! 1e-4, as the paper), batch 128, gradient clipping, the paper's
//! heteroscedastic loss for the FMP and MSE for Seq2Seq, model selection on
//! the validation subject, periodic checkpoints, resume, and determinism
//! under a seed (initial weights, batches and masks all derive from it; step
//! `k`'s batch and masks depend on `(seed, k)` only, so a resumed run draws
//! what an uninterrupted one would).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::grad_clipping::GradientClippingConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::config::{COORDS, NetConfig};
use super::data::{Batch, Sequence, WindowRef, batch, load_sequences, norm_stats, windows};
use super::masks::{McMasks, sample_seed};
use super::model::NormStats;
use super::{Net, loss};
use crate::motion::MotionSource;
use crate::predict::model_file::{self, ModelMeta, TrainingInfo, ValidationInfo};
use crate::predict::oms::OmsConfig;

/// A CPU or GPU backend chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// burn's pure-Rust CPU backend.
    Flex,
    /// burn's ndarray CPU backend (deprecated upstream).
    Ndarray,
    /// CUDA (cargo feature `cuda`).
    Cuda,
    /// wgpu (cargo feature `wgpu`).
    Wgpu,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "flex" => Ok(Backend::Flex),
            "ndarray" => Ok(Backend::Ndarray),
            "cuda" => Ok(Backend::Cuda),
            "wgpu" => Ok(Backend::Wgpu),
            other => Err(format!(
                "unknown backend '{other}': expected flex, ndarray, cuda or wgpu"
            )),
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Backend::Flex => "flex",
            Backend::Ndarray => "ndarray",
            Backend::Cuda => "cuda",
            Backend::Wgpu => "wgpu",
        })
    }
}

impl Backend {
    /// The device (without autodiff); errors for a GPU backend this build lacks.
    pub fn device(self) -> Result<Device, String> {
        match self {
            Backend::Flex => Ok(Device::flex()),
            #[allow(deprecated)]
            Backend::Ndarray => Ok(Device::ndarray()),
            #[cfg(feature = "cuda")]
            Backend::Cuda => Ok(Device::cuda(0)),
            #[cfg(feature = "wgpu")]
            Backend::Wgpu => Ok(Device::wgpu(Default::default())),
            #[allow(unreachable_patterns)]
            other => Err(format!(
                "backend {other} is not in this build: rebuild with `--features {other}`"
            )),
        }
    }
}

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
    /// Adam learning rate.
    pub lr: f64,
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
    /// Show a progress bar (when stderr is a terminal) and log lines.
    pub progress: bool,
}

impl TrainConfig {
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
            progress: true,
        }
    }
}

/// The state saved next to a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct CheckpointState {
    step: usize,
    best_step: usize,
    best_val: f64,
    seconds: f64,
    train_seconds: f64,
    windows_seen: usize,
    norm: NormStats,
    net: NetConfig,
    seed: u64,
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
        "training diverged at step {step}: the loss is {loss}; lower --lr or raise --grad-clip"
    )]
    Diverged {
        /// Step.
        step: usize,
        /// Loss value.
        loss: f64,
    },
}

/// Builds tensors for a batch: observed `[B, O, 51]` and future `[B, P, 51]`.
pub fn batch_tensors(b: &Batch, config: &NetConfig, device: &Device) -> (Tensor<3>, Tensor<3>) {
    let obs = Tensor::<3>::from_data(
        TensorData::new(b.observed.clone(), [b.size, config.observed, COORDS]),
        device,
    );
    let fut = Tensor::<3>::from_data(
        TensorData::new(b.future.clone(), [b.size, config.predicted, COORDS]),
        device,
    );
    (obs, fut)
}

/// One optimiser step on `net`; returns the updated network and the loss.
#[allow(clippy::too_many_arguments)]
pub fn train_step(
    net: Net,
    optim: &mut ModuleOptimizer,
    b: &Batch,
    masks: &McMasks,
    norm: &NormStats,
    config: &NetConfig,
    lr: f64,
    beta_nll: f64,
    device: &Device,
) -> (Net, f64) {
    let (obs, fut) = batch_tensors(b, config, device);
    let mt = masks.to_tensors(config, device);
    let nt = norm.to_tensors(config.input_features(), device);
    let out = net.forward(obs, &mt, &nt, config.predicted);
    let l = loss(out, fut, beta_nll);
    let value = l.clone().into_scalar::<f32>() as f64;
    let grads = l.backward();
    let net = match net {
        Net::Fmp(n) => {
            let g = GradientsParams::from_grads(grads, &n);
            Net::Fmp(optim.step(lr, n, g))
        }
        Net::Seq2Seq(n) => {
            let g = GradientsParams::from_grads(grads, &n);
            Net::Seq2Seq(optim.step(lr, n, g))
        }
    };
    (net, value)
}

/// The optimiser of a config.
pub fn optimizer(config: &TrainConfig) -> ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(1e-8)
        .with_weight_decay(
            (config.weight_decay > 0.0).then(|| WeightDecayConfig::new(config.weight_decay as f32)),
        )
        .with_grad_clipping(
            (config.grad_clip > 0.0)
                .then_some(GradientClippingConfig::Norm(config.grad_clip as f32)),
        )
        .init()
}

/// The refs and masks of step `step`.
pub fn step_draw(config: &TrainConfig, n_windows: usize, step: usize) -> (Vec<usize>, McMasks) {
    let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(config.seed, step as u64));
    let idx: Vec<usize> = (0..config.batch)
        .map(|_| rng.random_range(0..n_windows))
        .collect();
    let seeds: Vec<u64> = (0..config.batch)
        .map(|i| sample_seed(config.seed ^ 0x5eed_3a5c, (step * config.batch + i) as u64))
        .collect();
    (idx, McMasks::draw(&config.net, &seeds))
}

/// Validation of `net` on `refs`: loss and MPJPE of the mean over
/// `samples` MC samples (1 for Seq2Seq), in the working frame.
pub fn validate(
    net: &Net,
    sequences: &[Sequence],
    refs: &[WindowRef],
    norm: &NormStats,
    config: &NetConfig,
    samples: usize,
    device: &Device,
) -> ValidationInfo {
    let net = net.valid();
    let samples = if config.kind == super::config::ModelKind::Fmp {
        samples.max(1)
    } else {
        1
    };
    let nt = norm.to_tensors(config.input_features(), device);
    let (mut loss_sum, mut n) = (0.0, 0usize);
    let p = config.predicted;
    let mut err_frame = vec![0.0f64; p];
    for (ci, chunk) in refs.chunks(64).enumerate() {
        let b = batch(sequences, chunk, config);
        // Repeat every window `samples` times (sample-major).
        let mut rep = Batch {
            size: b.size * samples,
            observed: Vec::new(),
            future: Vec::new(),
        };
        for _ in 0..samples {
            rep.observed.extend_from_slice(&b.observed);
            rep.future.extend_from_slice(&b.future);
        }
        let seeds: Vec<u64> = (0..rep.size)
            .map(|i| sample_seed(0x7a11d, (ci * 100_000 + i) as u64))
            .collect();
        let masks = McMasks::draw(config, &seeds).to_tensors(config, device);
        let (obs, fut) = batch_tensors(&rep, config, device);
        let out = net.forward(obs, &masks, &nt, p);
        let mean = out
            .mean
            .clone()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        // The plain Eq. 3 whatever β trained the model: comparable across runs.
        loss_sum += loss(out, fut, 0.0).into_scalar::<f32>() as f64 * b.size as f64;
        n += b.size;
        for w in 0..b.size {
            for (t, slot) in err_frame.iter_mut().enumerate() {
                let mut e = 0.0;
                for j in 0..COORDS / 3 {
                    let mut d2 = 0.0;
                    for c in 0..3 {
                        let k = t * COORDS + 3 * j + c;
                        let m: f64 = (0..samples)
                            .map(|s| mean[((s * b.size) + w) * p * COORDS + k] as f64)
                            .sum::<f64>()
                            / samples as f64;
                        let truth = b.future[w * p * COORDS + k] as f64;
                        d2 += (m - truth).powi(2);
                    }
                    e += d2.sqrt();
                }
                *slot += e / (COORDS / 3) as f64;
            }
        }
    }
    let nf = n.max(1) as f64;
    let err: Vec<f64> = err_frame.iter().map(|e| e / nf).collect();
    let at = |ms: usize| {
        err.get((ms / 40).min(err.len()).max(1) - 1)
            .copied()
            .unwrap_or(0.0)
    };
    ValidationInfo {
        subject: sequences
            .first()
            .map(|s| s.subject.clone())
            .unwrap_or_default(),
        windows: n,
        loss: loss_sum / nf,
        mpjpe: err.iter().sum::<f64>() / err.len().max(1) as f64,
        mpjpe_400_1000_2000: vec![at(400), at(1000), at(2000)],
    }
}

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

fn evenly_spaced(refs: Vec<WindowRef>, n: usize) -> Vec<WindowRef> {
    if refs.len() <= n || n == 0 {
        return refs;
    }
    (0..n).map(|i| refs[i * refs.len() / n]).collect()
}

fn save_checkpoint(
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

/// Trains a network on `source` under `config`, writing the best validated
/// weights to `config.out` and checkpoints to `config.out/checkpoint/`.
pub fn train(source: &dyn MotionSource, config: &TrainConfig) -> Result<TrainReport, TrainError> {
    config
        .net
        .validate()
        .map_err(|e| TrainError::Config(format!("model: {e}")))?;
    if config.batch == 0 {
        return Err(TrainError::Config("--batch must be at least 1".into()));
    }
    let base = config.backend.device().map_err(TrainError::Config)?;
    let device = base.clone().autodiff();
    let net_cfg = &config.net;
    let length = net_cfg.observed + net_cfg.predicted;
    let (train_seqs, mut missing) =
        load_sequences(source, &config.subjects, &config.actions, net_cfg.frame)?;
    let train_refs = windows(&train_seqs, length, config.stride);
    if train_refs.is_empty() {
        return Err(TrainError::Config(format!(
            "no training windows of {length} frames in {} for subjects {} and actions {}",
            source.describe(),
            config.subjects.join(","),
            config.actions.join(",")
        )));
    }
    let (val_seqs, val_missing) = load_sequences(
        source,
        std::slice::from_ref(&config.val_subject),
        &config.actions,
        net_cfg.frame,
    )?;
    missing.extend(val_missing);
    let val_refs = evenly_spaced(windows(&val_seqs, length, 5), config.val_windows);

    let ckpt = config.out.join("checkpoint");
    let mut optim = optimizer(config);
    let (mut net, mut state) = if config.resume {
        let state_path = ckpt.join("state.json");
        let text = std::fs::read_to_string(&state_path).map_err(|source| {
            model_file::ModelFileError::Io {
                path: state_path.clone(),
                source,
            }
        })?;
        let state: CheckpointState =
            serde_json::from_str(&text).map_err(|e| model_file::ModelFileError::Invalid {
                path: state_path.clone(),
                problem: format!("not a checkpoint state: {e}"),
            })?;
        if state.net != *net_cfg {
            return Err(TrainError::Config(format!(
                "{}: the checkpoint was trained with a different model configuration ({:?}); resume with the same flags",
                state_path.display(),
                state.net
            )));
        }
        let wpath = ckpt.join("model.bpk");
        let net = Net::new(net_cfg, config.seed, &device)
            .try_load_file(&wpath)
            .map_err(|e| model_file::ModelFileError::Invalid {
                path: wpath.clone(),
                problem: format!("cannot load checkpoint: {e}"),
            })?;
        let opath = ckpt.join("optim.bpk");
        optim = optim
            .load(&opath)
            .map_err(|e| model_file::ModelFileError::Invalid {
                path: opath.clone(),
                problem: format!("cannot load optimiser state: {e}"),
            })?;
        (net, state)
    } else {
        let norm = norm_stats(
            &train_seqs,
            &evenly_spaced(train_refs.clone(), 4000),
            net_cfg,
        );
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
        (Net::new(net_cfg, config.seed, &device), state)
    };
    let norm = state.norm.clone();
    let mut meta = ModelMeta {
        format: model_file::FORMAT.into(),
        version: model_file::VERSION,
        net: net_cfg.clone(),
        norm: norm.clone(),
        weights_bytes: 0,
        weights_fnv1a64: String::new(),
        umd: None,
        oms: OmsConfig::default(),
        training: TrainingInfo {
            subjects: config.subjects.clone(),
            actions: config.actions.clone(),
            seed: config.seed,
            steps: 0,
            batch: config.batch,
            lr: config.lr,
            weight_decay: config.weight_decay,
            grad_clip: config.grad_clip,
            beta_nll: config.beta_nll,
            stride: config.stride,
            windows: train_refs.len(),
            windows_per_s: 0.0,
            minutes: 0.0,
            backend: config.backend.to_string(),
            commit: commit(),
            best_step: 0,
        },
        validation: None,
    };

    let bar = if config.progress && std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(config.steps as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(state.step as u64);
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let log = config.progress && !std::io::stderr().is_terminal();
    if config.progress {
        eprintln!(
            "training {} (hidden {}, {} parameters) on {} windows ({} sequences), validating on {} windows of {}; backend {}",
            net_cfg.kind,
            net_cfg.hidden,
            net.num_params(),
            train_refs.len(),
            train_seqs.len(),
            val_refs.len(),
            config.val_subject,
            config.backend
        );
    }
    let started = Instant::now();
    let seconds_before = state.seconds;
    let (mut first_loss, mut last_loss) = (f64::NAN, f64::NAN);
    let mut best_validation: Option<ValidationInfo> = None;
    let mut ema = f64::NAN;
    let inner = base.clone();
    let finish_meta = |meta: &mut ModelMeta, state: &CheckpointState| {
        meta.training.steps = state.step;
        meta.training.best_step = state.best_step;
        meta.training.minutes = state.seconds / 60.0;
        meta.training.windows_per_s = state.windows_seen as f64 / state.train_seconds.max(1e-9);
    };
    while state.step < config.steps {
        if config.max_minutes > 0.0 && started.elapsed().as_secs_f64() > config.max_minutes * 60.0 {
            if config.progress {
                eprintln!(
                    "stopping at step {}: --max-minutes {} reached",
                    state.step, config.max_minutes
                );
            }
            break;
        }
        let t0 = Instant::now();
        let (idx, masks) = step_draw(config, train_refs.len(), state.step);
        let refs: Vec<WindowRef> = idx.iter().map(|&i| train_refs[i]).collect();
        let b = batch(&train_seqs, &refs, net_cfg);
        let (n2, value) = train_step(
            net,
            &mut optim,
            &b,
            &masks,
            &norm,
            net_cfg,
            config.lr,
            config.beta_nll,
            &device,
        );
        net = n2;
        if !value.is_finite() {
            return Err(TrainError::Diverged {
                step: state.step,
                loss: value,
            });
        }
        state.train_seconds += t0.elapsed().as_secs_f64();
        state.windows_seen += config.batch;
        state.step += 1;
        if first_loss.is_nan() {
            first_loss = value;
        }
        last_loss = value;
        ema = if ema.is_nan() {
            value
        } else {
            0.95 * ema + 0.05 * value
        };
        bar.set_position(state.step as u64);
        bar.set_message(format!("loss {ema:.4}"));
        state.seconds = seconds_before + started.elapsed().as_secs_f64();
        let at_end = state.step == config.steps;
        if (state.step % config.val_every.max(1) == 0 || at_end) && !val_refs.is_empty() {
            let v = validate(
                &net,
                &val_seqs,
                &val_refs,
                &norm,
                net_cfg,
                config.val_samples,
                &inner,
            );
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
            if log {
                eprintln!("{msg}");
            } else {
                bar.println(msg);
            }
            if v.mpjpe < state.best_val {
                state.best_val = v.mpjpe;
                state.best_step = state.step;
                meta.validation = Some(v.clone());
                best_validation = Some(v);
                finish_meta(&mut meta, &state);
                model_file::save(&config.out, &net.valid(), &mut meta)?;
            }
        } else if log && state.step % 20 == 0 {
            eprintln!("step {} loss {ema:.4}", state.step);
        }
        if state.step % config.checkpoint_every.max(1) == 0 {
            save_checkpoint(&ckpt, &net, &optim, &state)?;
        }
    }
    state.seconds = seconds_before + started.elapsed().as_secs_f64();
    save_checkpoint(&ckpt, &net, &optim, &state)?;
    if val_refs.is_empty() || !config.out.join(model_file::WEIGHTS_FILE).exists() {
        // No validation data (or no validated step): keep the last weights.
        state.best_step = state.step;
        finish_meta(&mut meta, &state);
        model_file::save(&config.out, &net.valid(), &mut meta)?;
    } else {
        // Refresh the provenance of the kept weights (steps, throughput).
        let mut kept = model_file::read_meta(&config.out)?;
        finish_meta(&mut kept, &state);
        kept.training.best_step = state.best_step;
        model_file::write_meta(&config.out, &kept)?;
        best_validation = kept.validation.clone().or(best_validation);
    }
    bar.finish_and_clear();
    Ok(TrainReport {
        steps: state.step,
        best_step: state.best_step,
        validation: best_validation,
        first_loss,
        last_loss,
        windows_per_s: state.windows_seen as f64 / state.train_seconds.max(1e-9),
        windows: train_refs.len(),
        missing,
    })
}
