//! Training and calibrating the learned predictors: `train` and `calibrate`.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use safehri::motion::{FrameConvention, JointSet};

use super::data::{DataArgs, SensorArgs, open_source, select_some_actions};

/// `safehri train`.
#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// fmp, seq2seq or mlp (the siMLPe-style Bayesian MLP).
    #[arg(long, default_value = "fmp")]
    pub model: safehri::predict::fmp::config::ModelKind,
    /// GRU hidden units (the shipped models: 96; the paper: 1440), or the
    /// MLP's feature width (default: 3 per joint, 51 for 17 joints).
    #[arg(long)]
    pub hidden: Option<usize>,
    /// The MLP's blocks (default 16).
    #[arg(long)]
    pub blocks: Option<usize>,
    /// Give the MLP a zero-initialised linear map from the observed
    /// window's time axis to the predicted residual (not in siMLPe).
    #[arg(long)]
    pub linear_skip: bool,
    /// Start the MLP's linear skip at damped constant velocity with this
    /// time constant in frames, instead of zero (implies --linear-skip).
    #[arg(long)]
    pub skip_cv_tau_frames: Option<f64>,
    /// Input (whole-joint) dropout probability (default 0.5 for fmp, 0 for
    /// seq2seq, 0.1 for mlp).
    #[arg(long)]
    pub p_input: Option<f64>,
    /// Hidden-state (the MLP: each block's) dropout probability (default 0.5
    /// for fmp, 0 for seq2seq, 0.1 for mlp).
    #[arg(long)]
    pub p_hidden: Option<f64>,
    /// Root convention of the training data: global (default) or local.
    #[arg(long, default_value = "global")]
    pub frame: FrameConvention,
    /// Do not rotate the working frame to the hips' heading.
    #[arg(long)]
    pub no_yaw_align: bool,
    /// The joints the network predicts: 17 (default; the runner's people)
    /// or 22 (the literature's, with --frame local; eval averages it over
    /// 32 with --joints 32).
    #[arg(long, default_value = "17")]
    pub joints: JointSet,
    /// What the FMP's head gives a frame: its velocity (absolute, the
    /// paper's) or the change of the previous velocity (residual: constant
    /// velocity as the decoder's prior).
    #[arg(long, default_value = "absolute")]
    pub velocity: safehri::predict::fmp::config::VelocityHead,
    /// Frames the network predicts and is trained on (default 50, 2 s at
    /// 25 fps, what the runner plans over; the literature's table stops at
    /// 25, 1 s).
    #[arg(long)]
    pub predicted: Option<usize>,
    /// Training subjects.
    #[arg(long, value_delimiter = ',', default_value = "S1,S6,S7,S8,S9")]
    pub subjects: Vec<String>,
    /// `all` or a comma-separated list of actions (e.g. walking).
    #[arg(long, default_value = "all")]
    pub actions: String,
    /// Validation subject (model selection).
    #[arg(long, default_value = "S11")]
    pub val_subject: String,
    /// Batch size (default 128; 256 for mlp, siMLPe's).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Adam learning rate (default 5e-4; 1e-3 for mlp).
    #[arg(long)]
    pub lr: Option<f64>,
    /// Decay the learning rate exponentially to this at --steps (default:
    /// constant).
    #[arg(long)]
    pub lr_final: Option<f64>,
    /// Weight decay.
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Gradient clipping: largest L2 norm per parameter (0 = off).
    #[arg(long, default_value_t = 5.0)]
    pub grad_clip: f64,
    /// β-NLL weighting of the FMP's and the MLP's NLL, in [0, 1] (0 = the
    /// paper's Eq. 3; 0.5 keeps the long horizons' weight in the mean's
    /// gradient). Default 0; 0.5 for mlp.
    #[arg(long)]
    pub beta_nll: Option<f64>,
    /// Stride between training windows, frames.
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 10000)]
    pub steps: usize,
    /// Stop after this many minutes (0 = no limit).
    #[arg(long, default_value_t = 0.0)]
    pub max_minutes: f64,
    /// Seed (weights, batches, masks).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Validate (and keep the best weights) every this many steps.
    #[arg(long, default_value_t = 200)]
    pub val_every: usize,
    /// Validation windows.
    #[arg(long, default_value_t = 256)]
    pub val_windows: usize,
    /// Checkpoint every this many steps.
    #[arg(long, default_value_t = 200)]
    pub checkpoint_every: usize,
    /// Output model folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from <out>/checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// flex (ndarray, cuda, wgpu with the cargo features of the same names).
    #[arg(long, default_value = "flex")]
    pub backend: safehri::predict::fmp::training::Backend,
    /// The gradients' code: native (the FMP's and the MLP's hand-written
    /// backward passes, on the CPU), burn (autodiff: every network and
    /// backend), or auto (native where it applies).
    #[arg(long, default_value = "auto")]
    pub engine: safehri::predict::fmp::training::TrainEngine,
    /// Noise augmentation: observe each training window with Gaussian
    /// position noise of a level drawn from [0, this] m, then the filter
    /// (`--augment-filter`), as the runner observes a person (0 = clean).
    #[arg(long, default_value_t = 0.0)]
    pub augment_noise_m: f64,
    /// The noise level validation windows are observed at under
    /// augmentation, m (default: half of --augment-noise-m).
    #[arg(long)]
    pub augment_val_noise_m: Option<f64>,
    /// Under augmentation, the share of training windows observed clean (no
    /// noise, no filter), in [0, 1].
    #[arg(long, default_value_t = 0.0)]
    pub augment_clean_share: f64,
    /// The filter of augmented windows (the runner's `[sensing] filter`).
    #[arg(long, default_value = "kalman-ca")]
    pub augment_filter: safehri::predict::input::ObservationFilter,
    /// Start from this model folder's weights and normalisation (same
    /// architecture), e.g. to fine-tune a shipped model with augmentation.
    #[arg(long)]
    pub init: Option<PathBuf>,
}

/// `safehri calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// Model folder, or an `.onnx` file (its calibration goes to `<file>.json`).
    #[arg(long)]
    pub predictor: PathBuf,
    /// Stride between training windows, frames.
    #[arg(long, default_value_t = 10)]
    pub stride: usize,
    /// At most this many windows (evenly spaced).
    #[arg(long, default_value_t = 2000)]
    pub max_windows: usize,
    /// Subjects the windows come from, comma-separated (default: the
    /// model's training subjects; e.g. its validation subject).
    #[arg(long, value_delimiter = ',')]
    pub subjects: Option<Vec<String>>,
    /// MC samples per window.
    #[arg(long, default_value_t = 64)]
    pub samples: usize,
    /// Seed of the masks.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Quantile of D kept as the threshold.
    #[arg(long, default_value_t = 0.95)]
    pub quantile: f64,
    /// Predicted frames D is computed over: the runner's horizon
    /// (planner.waypoints; default: the model's own).
    #[arg(long)]
    pub predicted: Option<usize>,
    /// How D is reduced: root-relative (pose and root variance, each over
    /// its median) or global (the first releases').
    #[arg(long, default_value = "root-relative", value_parser = ["root-relative", "global"])]
    pub reduction: String,
    /// The sensor the windows are observed through.
    #[command(flatten)]
    pub sensor: SensorArgs,
    /// Also fit the conformal factors on the same windows read with each
    /// of these sensor noises, m (comma-separated; the same filter, the
    /// threshold and σ factor of --noise-m): the runner and `experiment
    /// uncertainty` take the factors of their own noise.
    #[arg(long, value_delimiter = ',')]
    pub conformal_noise_m: Vec<f64>,
}

/// `safehri train`.
pub fn train(args: TrainArgs) -> Result<()> {
    use safehri::predict::fmp::config::ModelKind;
    use safehri::predict::fmp::config::NetConfig;
    use safehri::predict::fmp::training::{TrainConfig, train as run_train};
    let source = open_source(&args.data)?;
    let mlp = args.model == ModelKind::Mlp;
    let hidden = args
        .hidden
        .unwrap_or(if mlp { 3 * args.joints.len() } else { 96 });
    let mut net = NetConfig::new(args.model, hidden);
    match (&mut net.mlp, args.blocks) {
        (Some(m), Some(blocks)) => m.blocks = blocks,
        (None, Some(_)) => bail!("--blocks is the MLP's (--model mlp)"),
        _ => {}
    }
    match &mut net.mlp {
        Some(m) => {
            m.linear_skip = args.linear_skip || args.skip_cv_tau_frames.is_some();
            m.skip_cv_tau_frames = args.skip_cv_tau_frames;
        }
        None if args.linear_skip || args.skip_cv_tau_frames.is_some() => {
            bail!("--linear-skip and --skip-cv-tau-frames are the MLP's (--model mlp)")
        }
        None => {}
    }
    if let Some(p) = args.p_input {
        net.p_input = p;
    }
    if let Some(p) = args.p_hidden {
        net.p_hidden = p;
    }
    net.frame = args.frame;
    net.yaw_align = !args.no_yaw_align;
    net.joints = args.joints;
    net.velocity = args.velocity;
    if let Some(p) = args.predicted {
        net.predicted = p;
    }
    net.validate()
        .map_err(|e| anyhow::anyhow!("model options: {e}"))?;
    let mut cfg = TrainConfig::new(net, args.out.clone());
    cfg.subjects = args.subjects;
    cfg.actions = select_some_actions(&args.actions, source.actions())?;
    cfg.val_subject = args.val_subject;
    cfg.batch = args.batch.unwrap_or(if mlp { 256 } else { 128 });
    cfg.lr = args.lr.unwrap_or(if mlp { 1e-3 } else { 5e-4 });
    if let Some(end) = args.lr_final {
        if !(end.is_finite() && end > 0.0) {
            bail!("--lr-final must be finite and > 0, got {end}");
        }
        cfg.lr_final = Some(end);
    }
    cfg.weight_decay = args.weight_decay;
    cfg.grad_clip = args.grad_clip;
    let beta_nll = args.beta_nll.unwrap_or(if mlp { 0.5 } else { 0.0 });
    if !(0.0..=1.0).contains(&beta_nll) {
        bail!("--beta-nll must be in [0, 1], got {beta_nll}");
    }
    cfg.beta_nll = beta_nll;
    cfg.stride = args.stride;
    cfg.steps = args.steps;
    cfg.max_minutes = args.max_minutes;
    cfg.seed = args.seed;
    cfg.val_every = args.val_every;
    cfg.val_windows = args.val_windows;
    cfg.checkpoint_every = args.checkpoint_every;
    cfg.resume = args.resume;
    cfg.backend = args.backend;
    cfg.engine = args.engine;
    if !(args.augment_noise_m.is_finite() && args.augment_noise_m >= 0.0) {
        bail!(
            "--augment-noise-m must be finite and >= 0, got {}",
            args.augment_noise_m
        );
    }
    if args.augment_noise_m > 0.0 {
        cfg.augmentation = Some(safehri::predict::fmp::training::NoiseAugmentation {
            max_noise_m: args.augment_noise_m,
            clean_share: args.augment_clean_share,
            validation_noise_m: args
                .augment_val_noise_m
                .unwrap_or(args.augment_noise_m / 2.0),
            filter: args.augment_filter,
        });
    } else if args.augment_val_noise_m.is_some() || args.augment_clean_share > 0.0 {
        bail!("--augment-val-noise-m and --augment-clean-share need --augment-noise-m above 0");
    }
    cfg.init = args.init;
    let r = run_train(source.as_ref(), &cfg)?;
    println!(
        "trained {} steps ({:.1} windows/s over {} windows); kept step {} in {}",
        r.steps,
        r.windows_per_s,
        r.windows,
        r.best_step,
        args.out.display()
    );
    if let Some(v) = &r.validation {
        println!(
            "validation on {} ({} windows): loss {:.4}, MPJPE {:.4} m (400/1000/2000 ms: {:.4}/{:.4}/{:.4})",
            v.subject,
            v.windows,
            v.loss,
            v.mpjpe,
            v.mpjpe_400_1000_2000[0],
            v.mpjpe_400_1000_2000[1],
            v.mpjpe_400_1000_2000[2]
        );
    }
    if !r.missing.is_empty() {
        println!("missing sequences (skipped): {}", r.missing.join(", "));
    }
    Ok(())
}

/// `safehri calibrate`.
pub fn calibrate(args: CalibrateArgs) -> Result<()> {
    use safehri::predict::model_file;
    use safehri::predict::umd::{CalibrateConfig, calibrate as run_calibrate};
    let source = open_source(&args.data)?;
    // The σ factor is fitted on the network's own σ.
    let predictor =
        safehri::predict::registry::load_learned(&args.predictor)?.without_sigma_calibration();
    let meta = predictor.meta().clone();
    if !(args.quantile > 0.0 && args.quantile <= 1.0) {
        bail!("--quantile {} is outside (0, 1]", args.quantile);
    }
    let cfg = CalibrateConfig {
        subjects: args
            .subjects
            .clone()
            .unwrap_or_else(|| meta.training.subjects.clone()),
        actions: meta.training.actions.clone(),
        frame: meta.net.frame,
        observed: meta.net.observed,
        predicted: args.predicted.unwrap_or(meta.net.predicted),
        stride: args.stride.max(1),
        max_windows: args.max_windows,
        samples: args.samples,
        seed: args.seed,
        quantile: args.quantile,
        sensor: args.sensor.model()?,
        root_relative: args.reduction == "root-relative",
        conformal_noises_m: args.conformal_noise_m.clone(),
    };
    if let Some(n) = cfg
        .conformal_noises_m
        .iter()
        .find(|n| !(n.is_finite() && **n >= 0.0))
    {
        bail!("--conformal-noise-m {n} is not a finite noise of 0 m or more");
    }
    let calibration = run_calibrate(source.as_ref(), &predictor, &cfg)?;
    let cal = calibration.umd;
    println!(
        "D_thd = {:.6e} ({}th percentile of D over {} windows of {} ({}) of {} predicted frames, {} reduction, noise {} m, filter {}; median {:.6e})",
        cal.threshold,
        (cal.quantile * 100.0).round(),
        cal.windows,
        cfg.subjects.join(","),
        if args.subjects.is_some() {
            "--subjects"
        } else {
            "the training subjects"
        },
        cfg.predicted,
        args.reduction,
        cfg.sensor.noise_m,
        cfg.sensor.filter.as_str(),
        cal.median
    );
    if let Some(sc) = &calibration.sigma {
        println!(
            "sigma factor {:.4}: coverage of +-{}sigma on the same windows {:.1}% -> {:.1}% (Gaussian {:.1}%)",
            sc.scale,
            sc.lambda,
            100.0 * sc.coverage_unscaled,
            100.0 * sc.coverage_scaled,
            100.0 * sc.target
        );
    }
    if let Err(why) = &calibration.conformal {
        println!("no conformal factors: {why}");
    }
    if let Ok(c) = &calibration.conformal {
        print_conformal(c);
    }
    let mut by_noise = Vec::with_capacity(calibration.conformal_by_noise.len());
    for (noise, c) in cfg
        .conformal_noises_m
        .iter()
        .zip(calibration.conformal_by_noise)
    {
        let c = c.map_err(|why| {
            anyhow::anyhow!(
                "no conformal factors at --conformal-noise-m {noise}: {why}; nothing written"
            )
        })?;
        print_conformal(&c);
        by_noise.push(c);
    }
    let written = if safehri::predict::onnx::is_onnx(&args.predictor) {
        let mut meta = meta;
        meta.umd = Some(cal);
        meta.sigma_calibration = calibration.sigma;
        meta.conformal = calibration.conformal.ok();
        meta.conformal_by_noise = by_noise;
        safehri::predict::onnx::write_calibration(&args.predictor, &meta)?
    } else {
        let mut meta = model_file::read_meta(&args.predictor)?;
        meta.umd = Some(cal);
        meta.sigma_calibration = calibration.sigma;
        meta.conformal = calibration.conformal.ok();
        meta.conformal_by_noise = by_noise;
        model_file::write_meta(&args.predictor, &meta)?;
        args.predictor.join(model_file::META_FILE)
    };
    println!("written to {}", written.display());
    Ok(())
}

/// Prints a conformal calibration's levels and its α = 0.05 factors.
fn print_conformal(c: &safehri::predict::conformal::ConformalCalibration) {
    let at = |alpha: f64, ms: usize| {
        c.factors_at(alpha)
            .and_then(|f| f.get(ms / 40 - 1))
            .map_or("-".to_string(), |q| format!("{q:.2}"))
    };
    println!(
        "conformal factors on the OMS sample's sigma at noise {} m, alpha {:?} ({} accepted windows, {} rejected by the UMD left out), alpha 0.05 at 80/400/1000/2000 ms: {} / {} / {} / {}",
        c.sensor.noise_m,
        c.alphas,
        c.windows,
        c.rejected,
        at(0.05, 80),
        at(0.05, 400),
        at(0.05, 1000),
        at(0.05, 2000)
    );
}
