//! `safehri fit-settle`: how fast and how long an arm still moves after the
//! shield's commanded stop, measured in the simulated world and printed as
//! `[shield]` keys.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use nalgebra::Isometry3;
use serde::Serialize;

use safehri::shield::SETTLE_FLOOR_M_S;
use safehri::shield::fit::with_spare;
use safehri::shield::settling::{
    SettleModel, SettleSample, SettleStep, SettleSweep, fit_settling, fit_settling_split,
    measure_settling,
};
use safehri::sim::WorldConfig;

use super::robot::load_robot;

/// `fit-settle` options.
#[derive(Args)]
pub struct FitSettleArgs {
    /// The arm's URDF.
    urdf: PathBuf,
    /// Extra folder searched for package:// meshes (repeatable).
    #[arg(long = "package-path")]
    package_path: Vec<PathBuf>,
    /// Braking trials per speed (a random configuration and direction each).
    #[arg(long, default_value_t = 40)]
    trials: usize,
    /// The shield's braking deceleration, rad/s² (`shield.braking_rad_s2`).
    #[arg(long, default_value_t = 8.0)]
    braking: f64,
    /// The command rate, Hz (`timing.control_hz`).
    #[arg(long, default_value_t = 50)]
    control_hz: u32,
    /// Seed of the configurations and directions.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Room to spare: the fitted gain and time are multiplied by this.
    #[arg(long, default_value_t = 1.1)]
    spare: f64,
    /// The share of trials the settling time covers, in (0, 1] (1: every
    /// trial; below 1 the premise is not a bound, and the episodes count
    /// the brakings that overrun it).
    #[arg(long, default_value_t = 1.0)]
    duration_quantile: f64,
    /// Fit a second staircase for the brakings that start with this joint
    /// (an index among the moving joints, 0-based) at |q| ≥
    /// --split-abs-rad (`[shield.settle_away]`).
    #[arg(long)]
    split_joint: Option<usize>,
    /// The |q| (rad) of --split-joint from which the second staircase
    /// applies.
    #[arg(long, default_value_t = 0.5)]
    split_abs_rad: f64,
    /// The share of the second staircase's trials its settling time covers.
    #[arg(long, default_value_t = 1.0)]
    away_quantile: f64,
    /// Write the trials and the fit (before the spare) here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// What `--json` holds.
#[derive(Serialize)]
struct SettleFitRecord<'a> {
    robot: String,
    sweep: &'a SettleSweep,
    fit: SettleModel,
    samples: &'a [SettleSample],
}

/// Measures, fits and prints the `[shield]` keys with the spare.
pub fn fit_settle_command(args: FitSettleArgs) -> Result<()> {
    if !(args.spare.is_finite() && args.spare >= 1.0) {
        bail!("--spare {}: expected a factor of at least 1", args.spare);
    }
    if !(args.braking.is_finite() && args.braking > 0.0) {
        bail!(
            "--braking {}: expected a positive deceleration",
            args.braking
        );
    }
    if !(args.duration_quantile > 0.0 && args.duration_quantile <= 1.0) {
        bail!(
            "--duration-quantile {}: expected a share in (0, 1]",
            args.duration_quantile
        );
    }
    if !(args.away_quantile > 0.0 && args.away_quantile <= 1.0) {
        bail!(
            "--away-quantile {}: expected a share in (0, 1]",
            args.away_quantile
        );
    }
    if !(args.split_abs_rad.is_finite() && args.split_abs_rad >= 0.0) {
        bail!(
            "--split-abs-rad {}: expected a non-negative angle",
            args.split_abs_rad
        );
    }
    if args.trials == 0 || args.control_hz == 0 {
        bail!("--trials and --control-hz must be at least 1");
    }
    let model = load_robot(&args.urdf, args.package_path.clone())?;
    if let Some(j) = args.split_joint.filter(|&j| j >= model.dof()) {
        bail!(
            "--split-joint {j}: {} has {} moving joints (0-based indices 0..{})",
            model.name,
            model.dof(),
            model.dof()
        );
    }
    let sweep = SettleSweep {
        trials: args.trials,
        seed: args.seed,
        braking_rad_s2: args.braking,
        control_hz: args.control_hz,
        ..SettleSweep::default()
    };
    let samples = measure_settling(
        &model,
        Isometry3::identity(),
        &WorldConfig::default(),
        &sweep,
    )?;
    let censored = samples.iter().filter(|s| s.censored).count();
    if censored > 0 {
        bail!(
            "{}: {censored} of {} trials were still moving {} s after the stop; no settling time can be fitted",
            args.urdf.display(),
            samples.len(),
            sweep.window_s
        );
    }
    let fit = match args.split_joint {
        Some(j) => fit_settling_split(
            &samples,
            SETTLE_FLOOR_M_S,
            (args.duration_quantile, args.away_quantile),
            j,
            args.split_abs_rad,
        )
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--split-joint {j} --split-abs-rad {}: every trial falls on one side of the split",
                args.split_abs_rad
            )
        })?,
        None => fit_settling(&samples, SETTLE_FLOOR_M_S, args.duration_quantile),
    };
    let spare = |steps: &mut Vec<SettleStep>| {
        for step in steps {
            step.gain = with_spare(step.gain, args.spare, 0.01);
            step.until_s = with_spare(step.until_s, args.spare, 0.01);
        }
    };
    let mut spared = fit.clone();
    spare(&mut spared.steps);
    if let Some(a) = spared.away.as_mut() {
        spare(&mut a.steps);
    }
    let later = samples
        .iter()
        .filter(|s| s.still_after_s > spared.along(&s.q_brake, &s.q_stop).duration_s())
        .count();
    super::save_json(
        args.json.as_deref(),
        &SettleFitRecord {
            robot: model.name.clone(),
            sweep: &sweep,
            fit: fit.clone(),
            samples: &samples,
        },
    )?;
    let speeds = samples.iter().map(|s| s.start_speed);
    let list = |v: Vec<f64>| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "# {}: {} braking trials from {:.3}-{:.2} m/s (fastest proxy) at {} rad/s², {} Hz commands;\n\
         # still after {:.3} s in {:.0}% of trials{}, {:.3} s at the latest; {later} trials settle after their settle_s.\n\
         # x{} and rounded up (the windows' ends too):\n[shield]\nsettle_s = [{}]\nsettle_gain = [{}]\nsettle_floor_m_s = {}{}",
        model.name,
        samples.len(),
        speeds.clone().fold(f64::INFINITY, f64::min),
        speeds.fold(0.0, f64::max),
        args.braking,
        args.control_hz,
        fit.duration_s(),
        100.0 * args.duration_quantile,
        if fit.away.is_some() { " below the split" } else { "" },
        samples.iter().map(|s| s.still_after_s).fold(0.0, f64::max),
        args.spare,
        list(spared.steps.iter().map(|s| s.until_s).collect()),
        list(spared.steps.iter().map(|s| s.gain).collect()),
        fit.floor_m_s,
        spared.away.as_ref().map_or(String::new(), |a| {
            let n = samples
                .iter()
                .filter(|s| a.holds_along(&s.q_brake, &s.q_stop))
                .count();
            format!(
                "\n# the {n} trials whose braking keeps joint {} at |q| >= {} rad:\n[shield.settle_away]\njoint = {}\nmin_abs_rad = {}\nsettle_s = [{}]\nsettle_gain = [{}]",
                a.joint,
                a.min_abs_rad,
                a.joint,
                a.min_abs_rad,
                list(a.steps.iter().map(|s| s.until_s).collect()),
                list(a.steps.iter().map(|s| s.gain).collect()),
            )
        }),
    );
    Ok(())
}
