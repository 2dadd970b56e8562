//! `safehri fit-reach`: the shield's person bounds (speeds and travel
//! envelope) fitted on recorded subjects, printed as a `[shield]` table.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use safehri::scenario::spec::TravelSpec;
use safehri::shield::fit::{FittedReach, fit_reach, with_spare};
use safehri::shield::reach::MAX_TRAVEL_FRAMES;

use super::data::{DataArgs, open_source};

/// `fit-reach` options.
#[derive(Args)]
pub struct FitReachArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Subjects to fit on (never the subject the figures are reported on).
    #[arg(long, default_value = "S1,S6,S7,S8,S9")]
    subjects: String,
    /// Frames of travel to fit (25 fps; at most 50).
    #[arg(long, default_value_t = 25)]
    frames: usize,
    /// Room to spare: every fitted figure is multiplied by this.
    #[arg(long, default_value_t = 1.1)]
    spare: f64,
    /// Write the raw fit (before the spare) here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Fits and prints the `[shield]` keys with the spare.
pub fn fit_reach_command(args: FitReachArgs) -> Result<()> {
    if !(1..=MAX_TRAVEL_FRAMES).contains(&args.frames) {
        bail!(
            "--frames {}: expected 1 to {MAX_TRAVEL_FRAMES}",
            args.frames
        );
    }
    if !(args.spare.is_finite() && args.spare >= 1.0) {
        bail!("--spare {}: expected a factor of at least 1", args.spare);
    }
    let source = open_source(&args.data)?;
    let subjects: Vec<&str> = args.subjects.split(',').map(str::trim).collect();
    let fit = fit_reach(source.as_ref(), &subjects, args.frames)?;
    if fit.clips == 0 {
        bail!("no clip of {} in {}", args.subjects, source.describe());
    }
    super::save_json(args.json.as_deref(), &fit)?;
    print!("{}", shield_table(&fit, args.spare, &args.subjects));
    Ok(())
}

/// The `[shield]` keys of a fit with `spare`: speeds to 0.1 m/s and travel
/// to the centimetre, rounded up.
fn shield_table(fit: &FittedReach, spare: f64, subjects: &str) -> String {
    let [trunk, arms, legs] = fit.speed.map(|v| with_spare(v, spare, 0.1));
    let round = |v: &[f64]| {
        v.iter()
            .map(|&d| with_spare(d, spare, 0.01))
            .collect::<Vec<_>>()
    };
    let spec = TravelSpec {
        step_s: fit.step_s,
        trunk_m: round(&fit.travel[0]),
        arms_m: round(&fit.travel[1]),
        legs_m: round(&fit.travel[2]),
    };
    let list = |v: &[f64]| {
        v.iter()
            .map(|d| format!("{d}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    format!(
        "# Fitted on {subjects} ({} clips), x{spare} and rounded up: the fastest\n\
         # capsule points {:.2} / {:.2} / {:.2} m/s ({}; {}; {}).\n\
         [shield]\ntrunk_speed_m_s = {trunk}\nhuman_speed_m_s = {arms}\nleg_speed_m_s = {legs}\n\n\
         [shield.travel]\nstep_s = {}\ntrunk_m = [{}]\narms_m = [{}]\nlegs_m = [{}]\n",
        fit.clips,
        fit.speed[0],
        fit.speed[1],
        fit.speed[2],
        fit.speed_clips[0],
        fit.speed_clips[1],
        fit.speed_clips[2],
        spec.step_s,
        list(&spec.trunk_m),
        list(&spec.arms_m),
        list(&spec.legs_m),
    )
}
