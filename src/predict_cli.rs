//! The command-line side of the learned predictors: `train`, `calibrate`,
//! `experiment`, `bench predict`, `bench train`, and `eval --umd/--oms`.
//! Parsing and printing only; the work is in `safehri::predict`.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use safehri::io::write_json;
use safehri::motion::dataset::H36mFolder;
use safehri::motion::protocol::Protocol;
use safehri::motion::synth::SyntheticSet;
use safehri::motion::{FrameConvention, JointSet, MotionSource};
use safehri::predict::eval::format_table;

#[derive(Args)]
pub struct DataArgs {
    /// Human3.6M folder (default: $SAFEHRI_DATA, else ../shared/data/h36m).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Use the built-in synthetic set instead of Human3.6M.
    #[arg(long, conflicts_with = "data")]
    pub synthetic: bool,
}

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// fmp or seq2seq.
    #[arg(long, default_value = "fmp")]
    pub model: safehri::predict::fmp::config::ModelKind,
    /// GRU hidden units (the shipped models: 96; the paper: 1440).
    #[arg(long, default_value_t = 96)]
    pub hidden: usize,
    /// Input (whole-joint) dropout probability (default 0.5 for fmp, 0 for seq2seq).
    #[arg(long)]
    pub p_input: Option<f64>,
    /// Hidden-state dropout probability (default 0.5 for fmp, 0 for seq2seq).
    #[arg(long)]
    pub p_hidden: Option<f64>,
    /// Root convention of the training data: global (default) or local.
    #[arg(long, default_value = "global")]
    pub frame: FrameConvention,
    /// Do not rotate the working frame to the hips' heading.
    #[arg(long)]
    pub no_yaw_align: bool,
    /// Training subjects.
    #[arg(long, value_delimiter = ',', default_value = "S1,S6,S7,S8,S9")]
    pub subjects: Vec<String>,
    /// `all` or a comma-separated list of actions (e.g. walking).
    #[arg(long, default_value = "all")]
    pub actions: String,
    /// Validation subject (model selection).
    #[arg(long, default_value = "S11")]
    pub val_subject: String,
    /// Batch size.
    #[arg(long, default_value_t = 128)]
    pub batch: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 5e-4)]
    pub lr: f64,
    /// Weight decay.
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Gradient clipping: largest L2 norm per parameter (0 = off).
    #[arg(long, default_value_t = 5.0)]
    pub grad_clip: f64,
    /// β-NLL weighting of the FMP's loss, in [0, 1] (0 = the paper's Eq. 3;
    /// 0.5 keeps the long horizons' weight in the mean's gradient)
    #[arg(long, default_value_t = 0.0)]
    pub beta_nll: f64,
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
    /// flex or ndarray (cuda, wgpu with the cargo features of the same names).
    #[arg(long, default_value = "flex")]
    pub backend: safehri::predict::fmp::training::Backend,
}

#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// Model folder.
    #[arg(long)]
    pub predictor: PathBuf,
    /// Stride between training windows, frames.
    #[arg(long, default_value_t = 10)]
    pub stride: usize,
    /// At most this many windows (evenly spaced).
    #[arg(long, default_value_t = 2000)]
    pub max_windows: usize,
    /// MC samples per window.
    #[arg(long, default_value_t = 64)]
    pub samples: usize,
    /// Seed of the masks.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Quantile of D kept as the threshold.
    #[arg(long, default_value_t = 0.95)]
    pub quantile: f64,
}

#[derive(Subcommand)]
pub enum ExperimentCommand {
    /// The paper's Table 1: walking-only models on walking, eating (S11) and sittingdown (training subjects).
    Table1 {
        #[command(flatten)]
        data: DataArgs,
        /// Walking-only FMP model folder (calibrated).
        #[arg(long)]
        fmp: PathBuf,
        /// Walking-only Seq2Seq model folder.
        #[arg(long)]
        seq2seq: Option<PathBuf>,
        /// srnn8, mao256 or stride:N.
        #[arg(long, default_value = "mao256")]
        protocol: Protocol,
        /// Samples.
        #[arg(long, default_value_t = 64)]
        samples: usize,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// The paper's Table 2 in one pass: Zero-vel, Const-vel, Seq2Seq, FMP, FMP+UMD, FMP+UMD+OMS on one subject.
    Table2 {
        #[command(flatten)]
        data: DataArgs,
        /// FMP model folder (calibrated).
        #[arg(long)]
        fmp: PathBuf,
        /// Seq2Seq model folder.
        #[arg(long)]
        seq2seq: Option<PathBuf>,
        /// Subject.
        #[arg(long, default_value = "S11")]
        subject: String,
        /// srnn8, mao256 or stride:N.
        #[arg(long, default_value = "srnn8")]
        protocol: Protocol,
        /// global (default) or local.
        #[arg(long, default_value = "global")]
        frame: FrameConvention,
        /// Horizons, ms.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "80,160,320,400,560,800,1000,1200,1600,2000"
        )]
        horizons_ms: Vec<u32>,
        /// Samples.
        #[arg(long, default_value_t = 64)]
        samples: usize,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Trustworthy length, calibration (coverage, NLL, AUSE) and UMD AUROC on trained vs held-out actions.
    Uncertainty {
        #[command(flatten)]
        data: DataArgs,
        /// Model folder (calibrated).
        #[arg(long)]
        predictor: PathBuf,
        /// Subject.
        #[arg(long, default_value = "S11")]
        subject: String,
        /// srnn8, mao256 or stride:N.
        #[arg(long, default_value = "mao256")]
        protocol: Protocol,
        /// Held-out subjects and actions for the AUROC, as SUBJECT/ACTION,... (default: every S11 action the model was not trained on).
        #[arg(long, value_delimiter = ',')]
        heldout: Vec<String>,
        /// Samples.
        #[arg(long, default_value_t = 64)]
        samples: usize,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

/// `safehri bench predict`.
#[derive(Args)]
pub struct BenchPredictArgs {
    /// Model folder (default: random weights of --hidden units).
    #[arg(long)]
    pub predictor: Option<PathBuf>,
    /// Hidden units when no --predictor is given (the shipped size: 96).
    #[arg(long, default_value_t = 96)]
    pub hidden: usize,
    /// Samples per prediction.
    #[arg(long, default_value_t = 64)]
    pub samples: usize,
    /// Timed predictions.
    #[arg(long, default_value_t = 50)]
    pub iters: usize,
    /// flex or ndarray.
    #[arg(long)]
    pub backend: Option<safehri::predict::fmp::training::Backend>,
    /// native (hand-written CPU path, default) or burn.
    #[arg(long, default_value = "native")]
    pub engine: safehri::predict::fmp::Engine,
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `safehri bench train`.
#[derive(Args)]
pub struct BenchTrainArgs {
    /// fmp or seq2seq.
    #[arg(long, default_value = "fmp")]
    pub model: safehri::predict::fmp::config::ModelKind,
    /// Hidden units (the shipped size: 96).
    #[arg(long, default_value_t = 96)]
    pub hidden: usize,
    /// Batch size.
    #[arg(long, default_value_t = 128)]
    pub batch: usize,
    /// Timed steps.
    #[arg(long, default_value_t = 5)]
    pub steps: usize,
    /// flex or ndarray.
    #[arg(long, default_value = "flex")]
    pub backend: safehri::predict::fmp::training::Backend,
    /// Write the figures as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// What `eval --umd/--oms` needs from `safehri eval`'s arguments.
pub struct ScoredEvalArgs {
    /// Model folder.
    pub predictor: String,
    /// Protocol.
    pub protocol: Protocol,
    /// Joint set.
    pub joints: JointSet,
    /// Root convention.
    pub frame: FrameConvention,
    /// Horizons, ms.
    pub horizons_ms: Vec<u32>,
    /// Observed frames.
    pub observed: usize,
    /// Predicted frames.
    pub predicted: usize,
    /// Samples.
    pub samples: usize,
    /// Seed.
    pub seed: u64,
    /// JSON output.
    pub json: Option<PathBuf>,
    /// Score accepted windows only.
    pub umd: bool,
    /// Score the OMS-selected sample.
    pub oms: bool,
}

/// `safehri bench predict`.
pub fn bench_predict(args: BenchPredictArgs) -> Result<()> {
    let BenchPredictArgs {
        predictor,
        hidden,
        samples,
        iters,
        backend,
        engine,
        json,
    } = args;

    use safehri::predict::fmp::bench::{bench_predict, random_predictor};
    let backend = backend.unwrap_or_else(safehri::predict::registry::default_backend);
    let (p, model) = match &predictor {
        Some(dir) => (
            safehri::predict::fmp::LearnedPredictor::load(dir, backend)?,
            dir.display().to_string(),
        ),
        None => (
            random_predictor(
                safehri::predict::fmp::config::ModelKind::Fmp,
                hidden,
                backend,
            )
            .map_err(anyhow::Error::msg)?,
            "random weights".to_string(),
        ),
    };
    let p = p.with_engine(engine);
    let b = bench_predict(&p, samples, iters, model);
    println!(
        "{} samples, hidden {}, {} in / {} out, {} ({} engine): median {:.2} ms, p95 {:.2} ms (forward {:.2} ms) over {} runs, {} threads",
        b.samples,
        b.hidden,
        b.observed,
        b.predicted,
        b.backend,
        b.engine,
        b.median_ms,
        b.p95_ms,
        b.forward_median_ms,
        b.iters,
        b.threads
    );
    if let Some(path) = json {
        write_json(&path, &b).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// `safehri bench train`.
pub fn bench_train(args: BenchTrainArgs) -> Result<()> {
    let BenchTrainArgs {
        model,
        hidden,
        batch,
        steps,
        backend,
        json,
    } = args;

    let b = safehri::predict::fmp::bench::bench_train(model, hidden, batch, steps, backend)
        .map_err(anyhow::Error::msg)?;
    println!(
        "{} hidden {} batch {} on {}: {:.1} windows/s (median step {:.1} ms over {} steps, {} threads)",
        b.model,
        b.hidden,
        b.batch,
        b.backend,
        b.windows_per_s,
        b.step_median_ms,
        b.steps,
        b.threads
    );
    if let Some(path) = json {
        write_json(&path, &b).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// The calibrated UMD threshold of the model at `path`.
fn umd_threshold(
    model: &safehri::predict::fmp::LearnedPredictor,
    path: &std::path::Path,
) -> Result<f64> {
    model
        .meta()
        .umd
        .as_ref()
        .map(|u| u.threshold)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: not calibrated; run `safehri calibrate --predictor {}`",
                path.display(),
                path.display()
            )
        })
}

fn open_source(data: &DataArgs) -> Result<Box<dyn MotionSource>> {
    if data.synthetic {
        return Ok(Box::new(SyntheticSet));
    }
    let dir = data.data.clone().unwrap_or_else(H36mFolder::default_path);
    Ok(Box::new(H36mFolder::open(&dir)?))
}

fn parse_actions(spec: &str, known: &[String]) -> Result<Vec<String>> {
    if spec == "all" {
        return Ok(known.to_vec());
    }
    let list: Vec<String> = spec
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if let Some(bad) = list.iter().find(|a| !known.contains(a)) {
        bail!(
            "--actions: unknown action '{bad}'; known: {}",
            known.join(", ")
        );
    }
    if list.is_empty() {
        bail!("--actions: no actions given");
    }
    Ok(list)
}

/// `safehri train`.
pub fn train(args: TrainArgs) -> Result<()> {
    use safehri::predict::fmp::config::NetConfig;
    use safehri::predict::fmp::training::{TrainConfig, train as run_train};
    let source = open_source(&args.data)?;
    let mut net = NetConfig::new(args.model, args.hidden);
    if let Some(p) = args.p_input {
        net.p_input = p;
    }
    if let Some(p) = args.p_hidden {
        net.p_hidden = p;
    }
    net.frame = args.frame;
    net.yaw_align = !args.no_yaw_align;
    net.validate()
        .map_err(|e| anyhow::anyhow!("model options: {e}"))?;
    let mut cfg = TrainConfig::new(net, args.out.clone());
    cfg.subjects = args.subjects;
    cfg.actions = parse_actions(&args.actions, &source.actions())?;
    cfg.val_subject = args.val_subject;
    cfg.batch = args.batch;
    cfg.lr = args.lr;
    cfg.weight_decay = args.weight_decay;
    cfg.grad_clip = args.grad_clip;
    if !(0.0..=1.0).contains(&args.beta_nll) {
        bail!("--beta-nll must be in [0, 1], got {}", args.beta_nll);
    }
    cfg.beta_nll = args.beta_nll;
    cfg.stride = args.stride;
    cfg.steps = args.steps;
    cfg.max_minutes = args.max_minutes;
    cfg.seed = args.seed;
    cfg.val_every = args.val_every;
    cfg.val_windows = args.val_windows;
    cfg.checkpoint_every = args.checkpoint_every;
    cfg.resume = args.resume;
    cfg.backend = args.backend;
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
    let predictor = safehri::predict::registry::load_learned(&args.predictor)?;
    let meta = predictor.meta().clone();
    if !(args.quantile > 0.0 && args.quantile <= 1.0) {
        bail!("--quantile {} is outside (0, 1]", args.quantile);
    }
    let cfg = CalibrateConfig {
        subjects: meta.training.subjects.clone(),
        actions: meta.training.actions.clone(),
        frame: meta.net.frame,
        observed: meta.net.observed,
        predicted: meta.net.predicted,
        stride: args.stride.max(1),
        max_windows: args.max_windows,
        samples: args.samples,
        seed: args.seed,
        quantile: args.quantile,
    };
    let (cal, _) = run_calibrate(source.as_ref(), &predictor, &cfg)?;
    println!(
        "D_thd = {:.6e} m^2 ({}th percentile of D over {} training windows; median {:.6e})",
        cal.threshold,
        (cal.quantile * 100.0).round(),
        cal.windows,
        cal.median
    );
    let mut meta = model_file::read_meta(&args.predictor)?;
    meta.umd = Some(cal);
    model_file::write_meta(&args.predictor, &meta)?;
    println!(
        "written to {}",
        args.predictor.join(model_file::META_FILE).display()
    );
    Ok(())
}

/// `safehri eval --umd/--oms`.
pub fn eval_scored(
    args: &ScoredEvalArgs,
    source: &dyn MotionSource,
    subject: String,
    actions: Vec<String>,
) -> Result<()> {
    use safehri::predict::eval::{EvalReport, PerAction};
    use safehri::predict::uq_eval::{CollectConfig, Scored, collect, table};
    let predictor = safehri::predict::registry::load_learned(std::path::Path::new(&args.predictor))
        .context("--umd and --oms need a learned model folder as --predictor")?;
    let meta = predictor.meta().clone();
    let threshold = if args.umd {
        Some(meta.umd.as_ref().map(|u| u.threshold).ok_or_else(|| {
            anyhow::anyhow!(
                "{}: the model has no UMD threshold yet; run `safehri calibrate --predictor {}` first",
                args.predictor,
                args.predictor
            )
        })?)
    } else {
        None
    };
    if args.samples < 2 && meta.net.kind == safehri::predict::fmp::config::ModelKind::Fmp {
        bail!("--umd and --oms need several samples: pass e.g. --samples 64");
    }
    for &h in &args.horizons_ms {
        if h == 0 || h % 40 != 0 || (h / 40) as usize > args.predicted {
            bail!(
                "--horizons-ms: {h} ms is not a positive multiple of 40 ms within the {} predicted frames",
                args.predicted
            );
        }
    }
    let cfg = CollectConfig {
        subjects: vec![subject.clone()],
        actions,
        protocol: args.protocol,
        frame: args.frame,
        joints: args.joints,
        observed: args.observed,
        predicted: args.predicted,
        samples: args.samples,
        seed: args.seed,
        oms: meta.oms,
    };
    let (records, skipped) = collect(source, &predictor, &cfg)?;
    let scored = if args.oms { Scored::Oms } else { Scored::Mean };
    let t = table(&records, &args.horizons_ms, scored, threshold);
    let name = format!(
        "{}{}{}",
        safehri::predict::Predictor::name(&predictor),
        if args.umd { "+UMD" } else { "" },
        if args.oms { "+OMS" } else { "" }
    );
    let report = EvalReport {
        protocol: args.protocol.to_string(),
        subject,
        joints: args.joints.len(),
        frame: args.frame.to_string(),
        predictor: name,
        horizons_ms: args.horizons_ms.clone(),
        per_action: PerAction(t.per_action.clone()),
        mean: t.mean.clone(),
        skipped,
        windows: PerAction(
            t.counts
                .iter()
                .map(|(a, n, r)| (a.clone(), vec![(*n - *r) as f64]))
                .collect(),
        ),
        data: source.describe(),
        observed: args.observed,
        predicted: args.predicted,
    };
    print!("{}", format_table(&report));
    if args.umd {
        let per: Vec<String> = t
            .counts
            .iter()
            .map(|(a, n, r)| format!("{a} {:.1}%", 100.0 * *r as f64 / (*n).max(1) as f64))
            .collect();
        println!(
            "UMD rejected {:.2}% of windows (D_thd = {:.4e}); per action: {}",
            100.0 * t.rejection_rate,
            threshold.unwrap_or(0.0),
            per.join(", ")
        );
    }
    if let Some(path) = &args.json {
        let mut v = serde_json::to_value(&report)?;
        v["rejection_rate"] = serde_json::json!(t.rejection_rate);
        v["rejected"] = serde_json::json!(
            t.counts
                .iter()
                .map(|(a, n, r)| (a.clone(), (*n, *r)))
                .collect::<std::collections::BTreeMap<_, _>>()
        );
        v["umd_threshold"] = serde_json::json!(threshold);
        v["scored"] = serde_json::json!(if args.oms {
            "oms-selected sample"
        } else {
            "sample mean"
        });
        write_json(path, &v).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn fmt_row(name: &str, v: &[f64]) -> String {
    let mut s = format!("{name:<28}");
    for e in v {
        if e.is_finite() {
            s.push_str(&format!(" {e:>7.4}"));
        } else {
            s.push_str(&format!(" {:>7}", "-"));
        }
    }
    s
}

/// `safehri experiment`.
pub fn experiment(cmd: ExperimentCommand) -> Result<()> {
    use safehri::predict::uq_eval::{CollectConfig, Scored, auroc, collect, summarize, table};
    let horizons = vec![400u32, 800, 1200, 1600, 2000];
    match cmd {
        ExperimentCommand::Table1 {
            data,
            fmp,
            seq2seq,
            protocol,
            samples,
            json,
        } => {
            let source = open_source(&data)?;
            let fmp_p = safehri::predict::registry::load_learned(&fmp)?;
            let threshold = umd_threshold(&fmp_p, &fmp)?;
            let s2s = seq2seq
                .as_ref()
                .map(|p| safehri::predict::registry::load_learned(p))
                .transpose()?;
            let train_subjects: Vec<String> = ["S1", "S6", "S7", "S8", "S9"]
                .iter()
                .map(|s| s.to_string())
                .collect();
            let sets: Vec<(&str, Vec<String>)> = vec![
                ("walking", vec!["S11".into()]),
                ("eating", vec!["S11".into()]),
                ("sittingdown", train_subjects),
            ];
            let mut out = serde_json::Map::new();
            println!(
                "Table 1 ({protocol}, 17 joints, global frame, MPJPE on acceptance in m at 400/800/1200/1600/2000 ms)"
            );
            for (action, subjects) in sets {
                let cfg = CollectConfig {
                    subjects: subjects.clone(),
                    actions: vec![action.to_string()],
                    protocol,
                    frame: FrameConvention::Global,
                    joints: JointSet::J17,
                    observed: 48,
                    predicted: 50,
                    samples,
                    seed: 0,
                    oms: fmp_p.meta().oms,
                };
                let mut rows = serde_json::Map::new();
                let (zr, skipped) =
                    collect(source.as_ref(), &safehri::predict::ZeroVelocity, &cfg)?;
                let z = table(&zr, &horizons, Scored::Mean, None);
                // Name the sequences actually used: a subject without the file is skipped.
                let used: Vec<&String> = subjects
                    .iter()
                    .filter(|sub| !skipped.iter().any(|k| k.starts_with(&format!("{sub}/"))))
                    .collect();
                println!(
                    "-- test set {action} ({}; {} windows; skipped: {})",
                    used.iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(","),
                    zr.len(),
                    if skipped.is_empty() {
                        "none".to_string()
                    } else {
                        skipped.join(", ")
                    }
                );
                rows.insert("skipped".into(), serde_json::to_value(&skipped)?);
                println!("{}", fmt_row("Zero-velocity", &z.mean));
                rows.insert("zero-velocity".into(), serde_json::to_value(&z)?);
                if let Some(s) = &s2s {
                    let (sr, _) = collect(source.as_ref(), s, &cfg)?;
                    let t = table(&sr, &horizons, Scored::Mean, None);
                    println!("{}", fmt_row("Seq2Seq (walking)", &t.mean));
                    rows.insert("seq2seq".into(), serde_json::to_value(&t)?);
                }
                let (fr, _) = collect(source.as_ref(), &fmp_p, &cfg)?;
                let f = table(&fr, &horizons, Scored::Mean, None);
                let fu = table(&fr, &horizons, Scored::Mean, Some(threshold));
                println!("{}", fmt_row("FMP (walking)", &f.mean));
                println!(
                    "{}   detection {:.2}%",
                    fmt_row("FMP+UMD (walking)", &fu.mean),
                    100.0 * fu.rejection_rate
                );
                rows.insert("fmp".into(), serde_json::to_value(&f)?);
                rows.insert("fmp+umd".into(), serde_json::to_value(&fu)?);
                rows.insert(
                    "detection_rate".into(),
                    serde_json::json!(fu.rejection_rate),
                );
                out.insert(action.into(), serde_json::Value::Object(rows));
            }
            if let Some(path) = json {
                write_json(&path, &serde_json::Value::Object(out))
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
        ExperimentCommand::Table2 {
            data,
            fmp,
            seq2seq,
            subject,
            protocol,
            frame,
            horizons_ms,
            samples,
            json,
        } => {
            for &h in &horizons_ms {
                if h == 0 || h % 40 != 0 || h > 2000 {
                    bail!(
                        "--horizons-ms: {h} ms is not a positive multiple of 40 ms up to 2000 ms"
                    );
                }
            }
            let source = open_source(&data)?;
            let fmp_p = safehri::predict::registry::load_learned(&fmp)?;
            let threshold = umd_threshold(&fmp_p, &fmp)?;
            let cfg = CollectConfig {
                subjects: vec![subject.clone()],
                actions: source.actions(),
                protocol,
                frame,
                joints: JointSet::J17,
                observed: 48,
                predicted: 50,
                samples,
                seed: 0,
                oms: fmp_p.meta().oms,
            };
            println!(
                "Table 2: {subject} {protocol}, 17 joints, {frame} frame, mean MPJPE (m) over actions"
            );
            let mut head = format!("{:<28}", "ms");
            for h in &horizons_ms {
                head.push_str(&format!(" {h:>7}"));
            }
            println!("{head}");
            let mut out = serde_json::Map::new();
            let mut add = |name: &str,
                           t: &safehri::predict::uq_eval::ScoredTable,
                           extra: String|
             -> Result<()> {
                println!("{}{extra}", fmt_row(name, &t.mean));
                out.insert(name.into(), serde_json::to_value(t)?);
                Ok(())
            };
            let base: Vec<(&str, Box<dyn safehri::predict::Predictor>)> = vec![
                ("Zero-velocity", Box::new(safehri::predict::ZeroVelocity)),
                (
                    "Constant-velocity",
                    Box::new(safehri::predict::ConstantVelocity),
                ),
            ];
            let mut skipped = Vec::new();
            for (name, p) in &base {
                let (r, sk) = collect(source.as_ref(), p.as_ref(), &cfg)?;
                skipped = sk;
                add(
                    name,
                    &table(&r, &horizons_ms, Scored::Mean, None),
                    String::new(),
                )?;
            }
            if let Some(s) = &seq2seq {
                let p = safehri::predict::registry::load_learned(s)?;
                let (r, _) = collect(source.as_ref(), &p, &cfg)?;
                add(
                    "Seq2Seq",
                    &table(&r, &horizons_ms, Scored::Mean, None),
                    String::new(),
                )?;
            }
            let (r, _) = collect(source.as_ref(), &fmp_p, &cfg)?;
            add(
                "FMP",
                &table(&r, &horizons_ms, Scored::Mean, None),
                String::new(),
            )?;
            let u = table(&r, &horizons_ms, Scored::Mean, Some(threshold));
            add(
                "FMP+UMD",
                &u,
                format!("   rejected {:.2}%", 100.0 * u.rejection_rate),
            )?;
            let uo = table(&r, &horizons_ms, Scored::Oms, Some(threshold));
            add("FMP+UMD+OMS", &uo, String::new())?;
            add(
                "FMP+OMS",
                &table(&r, &horizons_ms, Scored::Oms, None),
                String::new(),
            )?;
            // The peer of the OMS rows: a sample picked without looking at σ.
            add(
                "FMP+UMD+any sample",
                &table(&r, &horizons_ms, Scored::AnySample, Some(threshold)),
                String::new(),
            )?;
            if !skipped.is_empty() {
                println!("skipped (missing files): {}", skipped.join(", "));
            }
            out.insert("skipped".into(), serde_json::json!(skipped));
            out.insert("umd_threshold".into(), serde_json::json!(threshold));
            if let Some(path) = json {
                write_json(&path, &serde_json::Value::Object(out))
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
        ExperimentCommand::Uncertainty {
            data,
            predictor,
            subject,
            protocol,
            heldout,
            samples,
            json,
        } => {
            let source = open_source(&data)?;
            let p = safehri::predict::registry::load_learned(&predictor)?;
            let meta = p.meta().clone();
            let cfg = CollectConfig {
                subjects: vec![subject.clone()],
                actions: meta.training.actions.clone(),
                protocol,
                frame: FrameConvention::Global,
                joints: JointSet::J17,
                observed: meta.net.observed,
                predicted: meta.net.predicted,
                samples,
                seed: 0,
                oms: meta.oms,
            };
            let (records, skipped) = collect(source.as_ref(), &p, &cfg)?;
            let summary = summarize(&records, 40.0)
                .ok_or_else(|| anyhow::anyhow!("the predictor gives no σ"))?;
            println!(
                "{} on {subject} {protocol} ({} windows, trained actions; skipped {:?})",
                predictor.display(),
                summary.windows,
                skipped
            );
            println!(
                "trustworthy length at e_max = {} m, lambda = {}: predicted T* {:.0} ms, real {:.0} ms, mean |diff| {:.0} ms, conservative in {:.1}% of windows",
                meta.oms.e_max,
                meta.oms.lambda,
                summary.t_star_mean_ms,
                summary.t_real_mean_ms,
                summary.t_star_mean_abs_diff_ms,
                100.0 * summary.t_star_conservative
            );
            for (l, c, e) in &summary.coverage {
                println!(
                    "coverage of ±{l}σ: {:.1}% (Gaussian {:.1}%)",
                    100.0 * c,
                    100.0 * e
                );
            }
            println!(
                "Gaussian NLL per coordinate {:.3} nats; AUSE {:.4} m",
                summary.nll, summary.ause
            );
            let mut v = serde_json::json!({ "summary": summary });
            let threshold = meta.umd.as_ref().map(|u| u.threshold);
            if let Some(t) = threshold {
                let r = table(&records, &[400, 1000, 2000], Scored::Mean, Some(t));
                println!(
                    "UMD rejects {:.2}% of these windows",
                    100.0 * r.rejection_rate
                );
                v["rejection_rate_trained"] = serde_json::json!(r.rejection_rate);
            }
            let held: Vec<(String, String)> = if heldout.is_empty() {
                safehri::motion::ACTIONS
                    .iter()
                    .filter(|a| !meta.training.actions.iter().any(|t| t == *a))
                    .map(|a| (subject.clone(), a.to_string()))
                    .collect()
            } else {
                heldout
                    .iter()
                    .map(|h| {
                        h.split_once('/')
                            .map(|(s, a)| (s.to_string(), a.to_string()))
                            .ok_or_else(|| {
                                anyhow::anyhow!("--heldout: '{h}' is not SUBJECT/ACTION")
                            })
                    })
                    .collect::<Result<_>>()?
            };
            if !held.is_empty() {
                let mut d_out = Vec::new();
                let mut rej = Vec::new();
                for (s, a) in &held {
                    let c = CollectConfig {
                        subjects: vec![s.clone()],
                        actions: vec![a.clone()],
                        ..cfg.clone()
                    };
                    let (r, _) = collect(source.as_ref(), &p, &c)?;
                    if let Some(t) = threshold {
                        let rt = table(&r, &[400], Scored::Mean, Some(t));
                        if !r.is_empty() {
                            rej.push((format!("{s}/{a}"), rt.rejection_rate, r.len()));
                        }
                    }
                    d_out.extend(r.iter().filter_map(|x| x.d));
                }
                let d_in: Vec<f64> = records.iter().filter_map(|x| x.d).collect();
                let a = auroc(&d_out, &d_in);
                println!(
                    "UMD AUROC, held-out ({} windows) vs trained ({} windows): {}",
                    d_out.len(),
                    d_in.len(),
                    a.map(|a| format!("{a:.3}")).unwrap_or_else(|| "-".into())
                );
                for (name, r, n) in &rej {
                    println!("  rejection {name}: {:.1}% of {n}", 100.0 * r);
                }
                v["auroc"] = serde_json::json!(a);
                v["heldout_rejection"] = serde_json::json!(rej);
            }
            if let Some(path) = json {
                write_json(&path, &v).with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
    }
}
