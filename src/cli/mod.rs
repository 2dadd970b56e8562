//! The `safehri` command line: one file per command group, each with its
//! clap definitions beside the code that calls the library and prints.

use std::path::Path;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use serde::Serialize;

mod bench;
mod data;
mod eval;
mod experiment;
mod export;
mod reach;
mod replay;
mod robot;
mod scenario;
mod settle;
mod train;

/// The command line.
#[derive(Parser)]
#[command(
    name = "safehri",
    version,
    about = "A workbench for safe robot trajectories around people"
)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    command: Command,
}

/// The commands, in the order `--help` lists them.
#[derive(Subcommand)]
enum Command {
    /// Scores a predictor's MPJPE on Human3.6M (or the synthetic set) under a test protocol.
    Eval(eval::EvalArgs),
    /// Benchmarks (figures, not pass/fail).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Robot descriptions.
    #[command(subcommand)]
    Robot(robot::RobotCommand),
    /// Replays a human beside the arm (holding still or on a scripted path) and reports collisions and clearance.
    Replay(replay::ReplayArgs),
    /// Runs every condition and seed of a scenario and prints the comparison.
    Run(scenario::RunArgs),
    /// Runs scenarios/demo.toml (synthetic people, no data needed) and prints its report.
    Demo(scenario::DemoArgs),
    /// Runs a suite: scenarios × conditions × seeds, one result file per episode.
    Suite(scenario::SuiteArgs),
    /// Merges suite output folders (e.g. shards) into one.
    Merge(scenario::MergeArgs),
    /// Writes the report of a suite output folder: markdown, CSV, JSON and plots.
    Report(scenario::ReportArgs),
    /// Compares a suite output folder with a baseline; exits non-zero on a regression.
    Check(scenario::CheckArgs),
    /// Trains the FMP (or the Seq2Seq baseline) on Human3.6M.
    Train(train::TrainArgs),
    /// Computes a model's UMD threshold (95th percentile of D over training windows) into its metadata.
    Calibrate(train::CalibrateArgs),
    /// Fits the shield's person bounds (speeds, travel envelope) on recorded subjects and prints them as a `[shield]` table.
    FitReach(reach::FitReachArgs),
    /// Measures how fast and how long an arm still moves after the shield's commanded stop and prints it as `[shield]` keys.
    FitSettle(settle::FitSettleArgs),
    /// Writes a model folder's weights, normalisation and calibration as JSON (for a PyTorch twin and ONNX export).
    ExportWeights(export::ExportWeightsArgs),
    /// The paper's experiments that need more than one `eval` (Table 1, uncertainty figures).
    #[command(subcommand)]
    Experiment(experiment::ExperimentCommand),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(args) => eval::eval(args),
        Command::Bench(cmd) => bench::bench(cmd),
        Command::Robot(cmd) => robot::robot(cmd),
        Command::Replay(args) => replay::replay(args),
        Command::Run(args) => scenario::run(args),
        Command::Demo(args) => scenario::demo(args),
        Command::Suite(args) => scenario::suite(args),
        Command::Merge(args) => scenario::merge(args),
        Command::Report(args) => scenario::report(args),
        Command::Check(args) => scenario::check(args),
        Command::Train(args) => train::train(args),
        Command::Calibrate(args) => train::calibrate(args),
        Command::FitReach(args) => reach::fit_reach_command(args),
        Command::FitSettle(args) => settle::fit_settle_command(args),
        Command::ExportWeights(args) => export::export_weights(args),
        Command::Experiment(cmd) => experiment::experiment(cmd),
    }
}

/// Writes `value` as JSON to `path` when one was given (a `--json` option).
fn save_json(path: Option<&Path>, value: &impl Serialize) -> Result<()> {
    if let Some(path) = path {
        safehri::io::write_json(path, value)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// The command-line flag that fixes a library error, where one does: the
/// library's messages name scenario keys and configuration fields, the CLI
/// adds its own spelling.
pub fn flag_hint(error: &anyhow::Error) -> Option<&'static str> {
    use safehri::motion::MotionError;
    use safehri::predict::eval::EvalError;
    use safehri::predict::fmp::training::TrainError;
    error.chain().find_map(|cause| {
        match cause.downcast_ref::<TrainError>() {
            Some(TrainError::Diverged { .. }) => {
                return Some("try a lower --lr or a higher --grad-clip");
            }
            Some(TrainError::Config(m)) if m.starts_with("batch") => return Some("set --batch N"),
            _ => {}
        }
        let motion = cause.downcast_ref::<MotionError>().or_else(|| {
            match cause.downcast_ref::<EvalError>() {
                Some(EvalError::Motion(m)) => Some(m),
                _ => None,
            }
        });
        if let Some(MotionError::MissingFolder { .. }) = motion {
            return Some("pass --data DIR (or set SAFEHRI_DATA)");
        }
        match cause.downcast_ref::<EvalError>() {
            Some(EvalError::Config(m)) if m.starts_with("horizons_ms") => {
                Some("set the horizons with --horizons-ms")
            }
            Some(EvalError::Config(m)) if m.starts_with("samples") => {
                Some("set the samples with --samples N")
            }
            Some(EvalError::Config(m)) if m.contains("-joint set") => {
                Some("pick the joint set with --joints 17|22|32")
            }
            _ => None,
        }
    })
}
