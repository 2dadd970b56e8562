//! `safehri experiment`: the paper's Table 1, Table 2 and uncertainty
//! experiment. What each runs and how it is scored is in
//! `safehri::experiment::{tables, uncertainty}`; this file parses and prints.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Subcommand;

use safehri::experiment::tables::{self, Table1Options, Table1Set, Table2Options, TableModels};
use safehri::experiment::uncertainty::{self, TrainedActions, UncertaintyOptions};
use safehri::motion::FrameConvention;
use safehri::motion::protocol::Protocol;
use safehri::predict::fmp::LearnedPredictor;
use safehri::predict::registry::load_learned;

use super::data::{DataArgs, SensorArgs, open_source};
use super::save_json;

/// The `safehri experiment` commands.
#[derive(Subcommand)]
pub enum ExperimentCommand {
    /// The paper's Table 1: walking-only models on walking, eating (S11) and sittingdown (training subjects).
    Table1 {
        #[command(flatten)]
        data: DataArgs,
        #[command(flatten)]
        sensor: SensorArgs,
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
        #[command(flatten)]
        sensor: SensorArgs,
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
        #[command(flatten)]
        sensor: SensorArgs,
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

/// Runs a `safehri experiment` command.
pub fn experiment(cmd: ExperimentCommand) -> Result<()> {
    match cmd {
        ExperimentCommand::Table1 {
            data,
            sensor,
            fmp,
            seq2seq,
            protocol,
            samples,
            json,
        } => table1(
            &data,
            &fmp,
            seq2seq.as_deref(),
            Table1Options {
                protocol,
                samples,
                sensor: sensor.model()?,
            },
            json.as_deref(),
        ),
        ExperimentCommand::Table2 {
            data,
            sensor,
            fmp,
            seq2seq,
            subject,
            protocol,
            frame,
            horizons_ms,
            samples,
            json,
        } => {
            let options = Table2Options {
                subject,
                protocol,
                frame,
                horizons_ms,
                samples,
                sensor: sensor.model()?,
            };
            table2(&data, &fmp, seq2seq.as_deref(), &options, json.as_deref())
        }
        ExperimentCommand::Uncertainty {
            data,
            sensor,
            predictor,
            subject,
            protocol,
            heldout,
            samples,
            json,
        } => {
            let options = UncertaintyOptions {
                subject,
                protocol,
                samples,
                sensor: sensor.model()?,
            };
            uncertainty(&data, &predictor, &options, &heldout, json.as_deref())
        }
    }
}

/// The models a table runs, loaded once: the calibrated FMP and, if
/// given, the Seq2Seq baseline.
struct LoadedModels {
    fmp: LearnedPredictor,
    umd_threshold: f64,
    seq2seq: Option<LearnedPredictor>,
}

impl LoadedModels {
    fn load(fmp: &Path, seq2seq: Option<&Path>) -> Result<Self> {
        let model = load_learned(fmp)?;
        Ok(LoadedModels {
            umd_threshold: umd_threshold(&model, fmp)?,
            fmp: model,
            seq2seq: seq2seq.map(load_learned).transpose()?,
        })
    }

    fn models(&self) -> TableModels<'_> {
        TableModels {
            fmp: &self.fmp,
            umd_threshold: self.umd_threshold,
            seq2seq: self.seq2seq.as_ref(),
        }
    }
}

/// The calibrated UMD threshold of the model at `path`.
fn umd_threshold(model: &LearnedPredictor, path: &Path) -> Result<f64> {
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

/// A table row: the name, then each value (`-` where every window was rejected).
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

/// `safehri experiment table1`.
fn table1(
    data: &DataArgs,
    fmp: &Path,
    seq2seq: Option<&Path>,
    options: Table1Options,
    json: Option<&Path>,
) -> Result<()> {
    let source = open_source(data)?;
    let loaded = LoadedModels::load(fmp, seq2seq)?;
    let models = loaded.models();
    println!(
        "Table 1 ({}, 17 joints, global frame, MPJPE on acceptance in m at 400/800/1200/1600/2000 ms)",
        options.protocol
    );
    let table = tables::table1(source.as_ref(), &models, &options, print_table1_set)?;
    save_json(json, &table.json())
}

/// One test set of Table 1: what it was scored on, then its rows.
fn print_table1_set(s: &Table1Set) {
    println!(
        "-- test set {} ({}; {} windows; skipped: {})",
        s.action,
        s.used_subjects.join(","),
        s.windows,
        if s.skipped.is_empty() {
            "none".to_string()
        } else {
            s.skipped.join(", ")
        }
    );
    println!("{}", fmt_row("Zero-velocity", &s.zero_velocity.mean));
    if let Some(t) = &s.seq2seq {
        println!("{}", fmt_row("Seq2Seq (walking)", &t.mean));
    }
    println!("{}", fmt_row("FMP (walking)", &s.fmp.mean));
    println!(
        "{}   detection {:.2}%",
        fmt_row("FMP+UMD (walking)", &s.fmp_umd.mean),
        100.0 * s.detection_rate()
    );
}

/// `safehri experiment table2`.
fn table2(
    data: &DataArgs,
    fmp: &Path,
    seq2seq: Option<&Path>,
    options: &Table2Options,
    json: Option<&Path>,
) -> Result<()> {
    options
        .validate()
        .map_err(|e| anyhow::anyhow!("--horizons-ms: {e}"))?;
    let source = open_source(data)?;
    let loaded = LoadedModels::load(fmp, seq2seq)?;
    let models = loaded.models();
    println!(
        "Table 2: {} {}, 17 joints, {} frame, mean MPJPE (m) over actions",
        options.subject, options.protocol, options.frame
    );
    let mut head = format!("{:<28}", "ms");
    for h in &options.horizons_ms {
        head.push_str(&format!(" {h:>7}"));
    }
    println!("{head}");
    let table = tables::table2(source.as_ref(), &models, options, |row, t| {
        let extra = if row.note_rejection {
            format!("   rejected {:.2}%", 100.0 * t.rejection_rate)
        } else {
            String::new()
        };
        println!("{}{extra}", fmt_row(row.name, &t.mean));
    })?;
    if !table.skipped.is_empty() {
        println!("skipped (missing files): {}", table.skipped.join(", "));
    }
    save_json(json, &table.json())
}

/// The `--heldout` sequences as (subject, action) pairs.
fn parse_heldout(heldout: &[String]) -> Result<Vec<(String, String)>> {
    heldout
        .iter()
        .map(|h| {
            h.split_once('/')
                .map(|(s, a)| (s.to_string(), a.to_string()))
                .ok_or_else(|| anyhow::anyhow!("--heldout: '{h}' is not SUBJECT/ACTION"))
        })
        .collect()
}

/// `safehri experiment uncertainty`.
fn uncertainty(
    data: &DataArgs,
    predictor: &Path,
    options: &UncertaintyOptions,
    heldout: &[String],
    json: Option<&Path>,
) -> Result<()> {
    let source = open_source(data)?;
    let p = load_learned(predictor)?;
    let held = if heldout.is_empty() {
        uncertainty::default_heldout(&p, &options.subject)
    } else {
        parse_heldout(heldout)?
    };
    let figures = uncertainty::uncertainty(source.as_ref(), &p, options, &held, |t| {
        print_trained(t, &p, predictor, options)
    })?;
    if let Some(h) = &figures.heldout {
        println!(
            "UMD AUROC, held-out ({} windows) vs trained ({} windows): {}",
            h.heldout_windows,
            h.trained_windows,
            h.auroc
                .map(|a| format!("{a:.3}"))
                .unwrap_or_else(|| "-".into())
        );
        for (name, r, n) in &h.rejection {
            println!("  rejection {name}: {:.1}% of {n}", 100.0 * r);
        }
    }
    save_json(json, &figures.json())
}

/// The figures on the trained actions: trustworthy length, coverage, NLL,
/// AUSE and the UMD's rejection rate.
fn print_trained(
    t: &TrainedActions,
    p: &LearnedPredictor,
    predictor: &Path,
    options: &UncertaintyOptions,
) {
    let summary = &t.summary;
    let oms = &p.meta().oms;
    println!(
        "{} on {} {} ({} windows, trained actions; skipped {:?})",
        predictor.display(),
        options.subject,
        options.protocol,
        summary.windows,
        t.skipped
    );
    println!(
        "trustworthy length at e_max = {} m, lambda = {}: predicted T* {:.0} ms, real {:.0} ms, mean |diff| {:.0} ms, conservative in {:.1}% of windows",
        oms.e_max,
        oms.lambda,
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
    if let Some(r) = t.rejection_rate {
        println!("UMD rejects {:.2}% of these windows", 100.0 * r);
    }
    for c in &t.oms {
        let mm = |m: &safehri::experiment::stats::MeanInterval| {
            format!(
                "{:+.1} mm [{:+.1}, {:+.1}]",
                1e3 * m.mean,
                1e3 * m.lower,
                1e3 * m.upper
            )
        };
        println!(
            "OMS pick at {} ms ({} windows, {} sequences): vs the sample mean {}, vs a blind pick {}",
            c.horizon_ms,
            c.windows,
            c.vs_mean.n,
            mm(&c.vs_mean),
            mm(&c.vs_any)
        );
    }
    let (windows, regions) = &t.regions;
    if let Some(n) = &t.conformal_note {
        println!("conformal regions: {n}");
    }
    println!(
        "regions of the OMS sample on the {windows} windows the UMD accepts (every joint inside; per predicted frame):"
    );
    for r in regions {
        let at = |ms: usize| r.per_frame.get(ms / 40 - 1).map_or(f64::NAN, |c| 100.0 * c);
        let region = match r.calibrated_noise_m {
            Some(n) => format!("{} at {} mm", r.region, 1000.0 * n),
            None => r.region.clone(),
        };
        println!(
            "  {:<22} target {:>6}: {:.1}-{:.1}% over frames (80/400/1000/2000 ms {:.1}/{:.1}/{:.1}/{:.1}%); T* {:.0} ms, conservative in {:.1}%",
            region,
            r.target
                .map_or("-".into(), |t| format!("{:.1}%", 100.0 * t)),
            100.0 * r.min,
            100.0 * r.max,
            at(80),
            at(400),
            at(1000),
            at(2000),
            r.t_star_mean_ms,
            100.0 * r.t_star_conservative
        );
    }
}
