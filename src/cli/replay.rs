//! `safehri replay`: a human beside the arm, holding still or on a scripted
//! path; reports collisions and clearance.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use safehri::robot::RobotModel;
use safehri::scenario::replay::{
    ReplayHuman, ReplayReport, ReplaySpec, parse_mode, parse_path_csv, run,
};
use safehri::sim::{JointPath, Placement, SsmParams, WorldConfig};

use super::robot::load_robot;
use super::save_json;

/// `safehri replay`.
#[derive(Args)]
pub struct ReplayArgs {
    /// The arm's URDF.
    #[arg(long, default_value = "robots/panda_like.urdf")]
    robot: PathBuf,
    /// Extra folder searched for package:// meshes (repeatable).
    #[arg(long = "package-path")]
    package_path: Vec<PathBuf>,
    /// none, stand, synth:ACTION[:SUB] or h36m:SUBJECT/ACTION/SUB.
    #[arg(long, default_value = "stand")]
    human: ReplayHuman,
    /// Human3.6M folder for h36m: humans (default: $SAFEHRI_DATA, else ../shared/data/h36m).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Human placement x,y (m) on the floor.
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', default_values_t = [0.9, 0.0])]
    at: Vec<f64>,
    /// Human yaw, degrees.
    #[arg(long, allow_hyphen_values = true, default_value_t = 180.0)]
    yaw_deg: f64,
    /// Simulation time at which the motion starts, s.
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    time_offset: f64,
    /// Playback rate.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Table URDF to place (optional).
    #[arg(long)]
    table: Option<PathBuf>,
    /// Table pose x,y,yaw_deg.
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', default_values_t = [0.6, 0.0, 0.0])]
    table_at: Vec<f64>,
    /// Hold this configuration (comma-separated joint values) instead of the neutral one.
    #[arg(
        long,
        allow_hyphen_values = true,
        value_delimiter = ',',
        conflicts_with = "path"
    )]
    hold: Option<Vec<f64>>,
    /// A scripted joint path: CSV rows time,q0,q1,...
    #[arg(long)]
    path: Option<PathBuf>,
    /// Episode length, s.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Physics rate, Hz.
    #[arg(long, default_value_t = 500.0)]
    hz: f64,
    /// dynamic (joint motors) or kinematic.
    #[arg(long, default_value = "dynamic")]
    mode: String,
    /// Write a Rerun recording here.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Record every N-th tick.
    #[arg(long, default_value_t = 10)]
    record_every: u64,
    /// Also write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// `safehri replay`.
pub fn replay(a: ReplayArgs) -> Result<()> {
    check_args(&a)?;
    let mode = parse_mode(&a.mode).map_err(anyhow::Error::msg)?;
    let model = load_robot(&a.robot, a.package_path.clone())?;
    let path = joint_path(&a, &model)?;
    let spec = ReplaySpec {
        robot: a.robot.clone(),
        package_paths: a.package_path.clone(),
        human: a.human.clone(),
        data: a.data.clone(),
        placement: Placement {
            x: a.at[0],
            y: a.at[1],
            yaw: a.yaw_deg.to_radians(),
            time_offset: a.time_offset,
            rate: a.rate,
        },
        table: a.table.clone().map(|t| {
            (
                t,
                [a.table_at[0], a.table_at[1], a.table_at[2].to_radians()],
            )
        }),
        path,
        duration: a.duration,
        world: WorldConfig {
            dt: 1.0 / a.hz,
            mode,
            ..Default::default()
        },
        ssm: SsmParams::default(),
        record: a.record.clone().map(|r| (r, a.record_every)),
    };
    let report = run(&spec).map_err(|e| anyhow::anyhow!("{e}"))?;
    print_report(&report, &a);
    save_json(a.json.as_deref(), &report)
}

/// The checks clap cannot make: rates, lengths and value counts.
fn check_args(a: &ReplayArgs) -> Result<()> {
    if !(a.hz.is_finite() && a.hz >= 20.0) {
        bail!("--hz must be at least 20, got {}", a.hz);
    }
    if !(a.duration.is_finite() && a.duration > 0.0) {
        bail!("--duration must be positive, got {}", a.duration);
    }
    if a.at.len() != 2 {
        bail!("--at needs x,y (2 values), got {}", a.at.len());
    }
    if a.table_at.len() != 3 {
        bail!(
            "--table-at needs x,y,yaw_deg (3 values), got {}",
            a.table_at.len()
        );
    }
    if a.record_every == 0 {
        bail!("--record-every must be at least 1");
    }
    Ok(())
}

/// The arm's joint path: `--path` (a CSV file), `--hold` (one
/// configuration), or none (the neutral configuration).
fn joint_path(a: &ReplayArgs, model: &RobotModel) -> Result<Option<JointPath>> {
    match (&a.path, &a.hold) {
        (Some(p), _) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Ok(Some(
                parse_path_csv(p, &text, model.dof()).map_err(anyhow::Error::msg)?,
            ))
        }
        (None, Some(q)) => {
            if q.len() != model.dof() {
                bail!(
                    "--hold: {} has {} joints, got {} values",
                    model.name,
                    model.dof(),
                    q.len()
                );
            }
            Ok(Some(JointPath::hold(q.clone())))
        }
        (None, None) => Ok(None),
    }
}

/// Prints the replay's summary: clearance, contacts and each contact event.
fn print_report(report: &ReplayReport, a: &ReplayArgs) {
    let s = &report.summary;
    println!(
        "{}: {:.2} s at {:.0} Hz, {} ticks",
        report.robot,
        report.duration,
        1.0 / report.dt,
        s.ticks
    );
    match &s.min_clearance_pair {
        Some(p) => println!(
            "minimum clearance {:.4} m at t = {:.3} s between {} and human{}/{}",
            s.min_clearance, s.min_clearance_time, p.robot_link, p.human, p.segment
        ),
        None => println!("no human: no clearance"),
    }
    println!(
        "contacts: {} robot-human, {} self, {} environment; SSM violated on {} ticks",
        s.robot_human_contacts, s.self_contacts, s.environment_contacts, s.ssm_violation_ticks
    );
    for e in &s.events {
        println!(
            "  {:<12} {} <-> {}  from {:.3} s to {:.3} s ({:.3} s{}), max depth {:.1} mm",
            e.kind.as_str(),
            e.a,
            e.b,
            e.start,
            e.end,
            e.duration,
            if e.open { ", still in contact" } else { "" },
            e.max_depth * 1e3
        );
    }
    if let Some(n) = report.recorded_ticks {
        println!(
            "recorded {n} ticks to {}",
            a.record
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        );
    }
}
