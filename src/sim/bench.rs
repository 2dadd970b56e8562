//! `safehri bench world`: physics plus monitor with one arm and one human,
//! as ticks per second and real-time factor. A figure, never an assertion.

use std::path::Path;
use std::time::Instant;

use nalgebra::Isometry3;
use serde::Serialize;

use super::human::{HumanReplay, Placement};
use super::monitor::Monitor;
use super::ssm::SsmParams;
use super::world::{ArmMode, JointPath, World, WorldConfig};
use crate::motion::synth::{SynthAction, SynthScript};
use crate::robot::{LoadOptions, load_urdf};

/// Result of `safehri bench world`.
#[derive(Clone, Debug, Serialize)]
pub struct WorldBench {
    /// The arm's URDF.
    pub robot: String,
    /// Arm mode (`dynamic` or `kinematic`).
    pub mode: String,
    /// Physics step, s.
    pub dt: f64,
    /// Rapier solver iterations per step.
    pub solver_iterations: usize,
    /// Ticks run (each: command, physics step, monitor).
    pub ticks: u64,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Wall-clock seconds of the loop.
    pub wall_seconds: f64,
    /// Ticks per wall-clock second.
    pub ticks_per_s: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
    /// Share of the wall time spent in the monitor.
    pub monitor_share: f64,
    /// Minimum clearance seen (a sanity figure), m.
    pub min_clearance: f64,
    /// Root-mean-square joint tracking error against the commanded sweep,
    /// over every joint and tick, rad (what the solver setting costs in
    /// fidelity).
    pub tracking_rms_rad: f64,
    /// Largest joint tracking error over the run, rad.
    pub tracking_max_rad: f64,
}

/// `safehri bench world`'s report: the requested run and, side by side in
/// the same process, the kinematic arm as a peer (same human, path and
/// monitor, no multibody dynamics), since timings on a shared machine drift.
#[derive(Clone, Debug, Serialize)]
pub struct WorldBenchReport {
    /// The requested run (its fields sit at the top level of the JSON).
    #[serde(flatten)]
    pub run: WorldBench,
    /// The kinematic-arm peer.
    pub peer: WorldBench,
    /// The run's ticks per second over the peer's.
    pub speed_vs_peer: f64,
}

/// Runs [`bench_world`] as asked, then its kinematic peer.
pub fn bench_world_with_peer(
    urdf: &Path,
    seconds: f64,
    mode: ArmMode,
    solver_iterations: usize,
) -> Result<WorldBenchReport, Box<dyn std::error::Error + Send + Sync>> {
    let run = bench_world(urdf, seconds, mode, solver_iterations)?;
    let peer = bench_world(urdf, seconds, ArmMode::Kinematic, solver_iterations)?;
    Ok(WorldBenchReport {
        speed_vs_peer: run.ticks_per_s / peer.ticks_per_s,
        run,
        peer,
    })
}

/// A human walking back and forth 0.5–1.2 m in front of the arm.
pub fn passing_human(
    seconds: f64,
) -> Result<HumanReplay, Box<dyn std::error::Error + Send + Sync>> {
    let mut actions = Vec::new();
    let mut t = 0.0;
    while t < seconds {
        actions.push(SynthAction::Walk {
            waypoints: vec![[0.8, 1.5]],
            speed: 1.0,
        });
        actions.push(SynthAction::Walk {
            waypoints: vec![[0.8, -1.5]],
            speed: 1.0,
        });
        t += 7.0;
    }
    let script = SynthScript {
        start: [0.8, -1.5],
        heading_deg: 90.0,
        actions,
    };
    let motion = script.generate()?;
    Ok(HumanReplay::new(&motion, Placement::default())?)
}

/// A slow sweep of every joint around the neutral configuration.
pub fn sweep_path(neutral: &[f64], limits: &[(f64, f64)], seconds: f64) -> JointPath {
    let n = (seconds / 0.1).ceil() as usize + 1;
    let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
    let points = times
        .iter()
        .map(|t| {
            neutral
                .iter()
                .zip(limits)
                .enumerate()
                .map(|(i, (q, (lo, hi)))| (q + 0.4 * (0.7 * t + i as f64).sin()).clamp(*lo, *hi))
                .collect()
        })
        .collect();
    JointPath::new(times, points, neutral.len()).expect("valid sweep")
}

/// Runs the benchmark: `seconds` of simulated time of `urdf` (dynamic or
/// kinematic arm) with one passing human.
pub fn bench_world(
    urdf: &Path,
    seconds: f64,
    mode: ArmMode,
    solver_iterations: usize,
) -> Result<WorldBench, Box<dyn std::error::Error + Send + Sync>> {
    let model = load_urdf(urdf, &LoadOptions::default())?;
    let human = passing_human(seconds)?;
    let config = WorldConfig {
        mode,
        solver_iterations,
        // As in scenario episodes: the person is measured, not pushed against.
        solid_humans: false,
        ..Default::default()
    };
    let path = sweep_path(&model.neutral(), &model.dof_limits(), seconds);
    // Start on the path, so the tracking error measures tracking only.
    let q0 = path.sample(0.0).0;
    let mut world = World::new(
        &model,
        &q0,
        vec![human],
        Vec::<(_, Isometry3<f64>)>::new(),
        config,
    )?;
    let mut monitor = Monitor::new(&world, SsmParams::default());
    let steps = (seconds / world.config().dt).round() as u64;
    let mut monitor_time = 0.0;
    let (mut sq_error, mut max_error) = (0.0, 0.0f64);
    let start = Instant::now();
    for _ in 0..steps {
        let (q, qd) = path.sample(world.time() + world.config().dt);
        world.set_command(&q, &qd)?;
        world.step()?;
        let m0 = Instant::now();
        monitor.observe(&world);
        monitor_time += m0.elapsed().as_secs_f64();
        for (measured, commanded) in world.joint_positions().iter().zip(&q) {
            let e = measured - commanded;
            sq_error += e * e;
            max_error = max_error.max(e.abs());
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let sim = world.time();
    Ok(WorldBench {
        robot: urdf.display().to_string(),
        mode: match mode {
            ArmMode::Dynamic => "dynamic".into(),
            ArmMode::Kinematic => "kinematic".into(),
        },
        dt: world.config().dt,
        solver_iterations,
        ticks: steps,
        sim_seconds: sim,
        wall_seconds: wall,
        ticks_per_s: steps as f64 / wall,
        real_time_factor: sim / wall,
        monitor_share: monitor_time / wall,
        min_clearance: monitor.summary().min_clearance,
        tracking_rms_rad: (sq_error / (steps.max(1) as usize * q0.len()) as f64).sqrt(),
        tracking_max_rad: max_error,
    })
}
