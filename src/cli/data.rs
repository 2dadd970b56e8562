//! The motion data options the prediction commands share: where the data
//! is, and which actions to use.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use safehri::motion::MotionSource;
use safehri::motion::dataset::H36mFolder;
use safehri::motion::synth::SyntheticSet;
use safehri::predict::input::{ObservationFilter, SensorModel};

/// `--data` / `--synthetic`.
#[derive(Args)]
pub struct DataArgs {
    /// Human3.6M folder (default: $SAFEHRI_DATA, else ../shared/data/h36m).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Use the built-in synthetic set instead of Human3.6M.
    #[arg(long, conflicts_with = "data")]
    pub synthetic: bool,
}

/// `--noise-m` / `--noise-seed` / `--filter`: what the robot's sensor
/// makes of each observed window (the scenario runner's sensing).
#[derive(Args, Clone, Copy)]
pub struct SensorArgs {
    /// Gaussian position noise (m) on every observed joint and frame, as a
    /// scenario's `sensing.position_noise_m` (the future is left clean).
    #[arg(long = "noise-m", default_value_t = 0.0, allow_hyphen_values = true)]
    pub noise_m: f64,
    /// Seed of that noise (each window derives its own).
    #[arg(long, default_value_t = 0)]
    pub noise_seed: u64,
    /// Filter on the observed window before prediction: kalman-ca (a
    /// constant-acceleration Kalman smoother, a no-op without noise) or none;
    /// a scenario's `sensing.filter`.
    #[arg(long, default_value = "kalman-ca")]
    pub filter: ObservationFilter,
}

impl SensorArgs {
    /// The sensor model, or why the flags make none.
    pub fn model(&self) -> Result<SensorModel> {
        if !(self.noise_m >= 0.0 && self.noise_m < 1.0) {
            bail!("--noise-m {}: expected metres in [0, 1)", self.noise_m);
        }
        Ok(SensorModel {
            noise_m: self.noise_m,
            noise_seed: self.noise_seed,
            filter: self.filter,
        })
    }
}

/// The motion source `data` names (Human3.6M by default).
pub fn open_source(data: &DataArgs) -> Result<Box<dyn MotionSource>> {
    if data.synthetic {
        return Ok(Box::new(SyntheticSet));
    }
    let dir = data.data.clone().unwrap_or_else(H36mFolder::default_path);
    Ok(Box::new(H36mFolder::open(&dir)?))
}

/// The actions of an `--actions` value: `all` (every `known` action) or a
/// comma-separated list of known actions (possibly empty).
pub fn select_actions(spec: &str, known: Vec<String>) -> Result<Vec<String>> {
    if spec == "all" {
        return Ok(known);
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
    Ok(list)
}

/// Like [`select_actions`], but an empty list is an error.
pub fn select_some_actions(spec: &str, known: Vec<String>) -> Result<Vec<String>> {
    let list = select_actions(spec, known)?;
    if list.is_empty() {
        bail!("--actions: no actions given");
    }
    Ok(list)
}
