//! The `safehri` command line: parse, call the library, print.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};

use safehri::io::write_json;
use safehri::motion::dataset::H36mFolder;
use safehri::motion::protocol::{DEFAULT_OBSERVED, DEFAULT_PREDICTED, Protocol};
use safehri::motion::synth::SyntheticSet;
use safehri::motion::{FrameConvention, JointSet, MotionSource};
use safehri::predict::eval::{EvalConfig, evaluate, format_table};
use safehri::predict::predictor_from_spec;

mod predict_cli;

#[derive(Parser)]
#[command(
    name = "safehri",
    version,
    about = "A workbench for safe robot trajectories around people"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Scores a predictor's MPJPE on Human3.6M (or the synthetic set) under a test protocol.
    Eval(EvalArgs),
    /// Benchmarks (figures, not pass/fail).
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Robot descriptions.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// Replays a human beside the arm (holding still or on a scripted path) and reports collisions and clearance.
    Replay(ReplayArgs),
    /// Runs every condition and seed of a scenario and prints the comparison.
    Run {
        /// Scenario file.
        scenario: PathBuf,
        /// Comma-separated conditions (default: the scenario's).
        #[arg(long, value_delimiter = ',')]
        conditions: Option<Vec<String>>,
        /// Record the first seed of each condition (OUT.rrd, or OUT-<condition>.rrd for several).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Human3.6M folder for h36m people (default: $SAFEHRI_DATA, else ../shared/data/h36m).
        #[arg(long)]
        data: Option<PathBuf>,
    },
    /// Runs scenarios/demo.toml (synthetic people, no data needed) and prints its report.
    Demo {
        /// Write the report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Where the recording goes (one file per condition beside it).
        #[arg(long, default_value = "out/demo.rrd")]
        record: PathBuf,
    },
    /// Runs a suite: scenarios × conditions × seeds, one result file per episode.
    Suite {
        /// Suite file.
        suite: PathBuf,
        /// Episodes run at once.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Run only shard i of n (i/n, 0-based).
        #[arg(long)]
        shard: Option<safehri::experiment::suite::Shard>,
        /// Output folder (resumable: finished episodes are kept and skipped).
        #[arg(long)]
        out: PathBuf,
        /// Human3.6M folder for h36m people.
        #[arg(long)]
        data: Option<PathBuf>,
    },
    /// Merges suite output folders (e.g. shards) into one.
    Merge {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Suite output folders to merge.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
    /// Writes the report of a suite output folder: markdown, CSV, JSON and plots.
    Report {
        /// Suite output folder.
        dir: PathBuf,
        /// Where the report goes (default: DIR/report).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Compares a suite output folder with a baseline; exits non-zero on a regression.
    Check {
        /// Suite output folder, or a report JSON (from run, demo or report).
        dir: PathBuf,
        /// Baseline JSON.
        #[arg(long)]
        baseline: PathBuf,
        /// Also write JUnit XML here.
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Write the baseline from this run instead of checking (default tolerances).
        #[arg(long)]
        update: bool,
    },
    /// Trains the FMP (or the Seq2Seq baseline) on Human3.6M.
    Train(predict_cli::TrainArgs),
    /// Computes a model's UMD threshold (95th percentile of D over training windows) into its metadata.
    Calibrate(predict_cli::CalibrateArgs),
    /// The paper's experiments that need more than one `eval` (Table 1, uncertainty figures).
    #[command(subcommand)]
    Experiment(predict_cli::ExperimentCommand),
}

#[derive(Subcommand)]
enum RobotCommand {
    /// Prints a URDF's joints, links, colliders, main chain and collision proxies.
    Info {
        /// The URDF file.
        urdf: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Extra folder searched for package:// meshes (repeatable).
        #[arg(long = "package-path")]
        package_path: Vec<PathBuf>,
    },
}

#[derive(Args)]
struct ReplayArgs {
    /// The arm's URDF.
    #[arg(long, default_value = "robots/panda_like.urdf")]
    robot: PathBuf,
    /// Extra folder searched for package:// meshes (repeatable).
    #[arg(long = "package-path")]
    package_path: Vec<PathBuf>,
    /// none, stand, synth:ACTION[:SUB] or h36m:SUBJECT/ACTION/SUB.
    #[arg(long, default_value = "stand")]
    human: safehri::scenario::replay::ReplayHuman,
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

#[derive(Args)]
struct EvalArgs {
    /// Human3.6M folder (default: $SAFEHRI_DATA, else ../shared/data/h36m; the synthetic set if that is absent).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Evaluate on the built-in synthetic set instead of Human3.6M.
    #[arg(long, conflicts_with = "data")]
    synthetic: bool,
    /// Subject folder.
    #[arg(long, default_value = "S11")]
    subject: String,
    /// `all` or a comma-separated list of actions.
    #[arg(long, default_value = "all")]
    actions: String,
    /// srnn8, mao256 or stride:N.
    #[arg(long, default_value = "srnn8")]
    protocol: Protocol,
    /// Joint set: 17, 22 or 32.
    #[arg(long, default_value = "17")]
    joints: JointSet,
    /// local (root-relative, the literature's) or global (root trajectory included).
    #[arg(long, default_value = "local")]
    frame: FrameConvention,
    /// zero-velocity, constant-velocity, or a model folder.
    #[arg(long, default_value = "zero-velocity")]
    predictor: String,
    /// Horizons in milliseconds (multiples of 40).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "80,160,320,400,560,800,1000,1200,1600,2000"
    )]
    horizons_ms: Vec<u32>,
    /// Observed frames per window (25 fps).
    #[arg(long, default_value_t = DEFAULT_OBSERVED)]
    observed: usize,
    /// Predicted frames per window (25 fps).
    #[arg(long, default_value_t = DEFAULT_PREDICTED)]
    predicted: usize,
    /// Samples drawn from a probabilistic predictor (the sample mean is scored).
    #[arg(long, default_value_t = 1)]
    samples: usize,
    /// Base seed for the predictor's random draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Score only windows the unseen motion detector accepts (D < the model's calibrated D_thd); report the rejection rate.
    #[arg(long)]
    umd: bool,
    /// Score the OMS-selected sample (least summed σ) instead of the sample mean.
    #[arg(long)]
    oms: bool,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Latency of one N-sample prediction of a learned predictor.
    Predict(predict_cli::BenchPredictArgs),
    /// Training throughput (windows/s) of a learned predictor on random windows.
    Train(predict_cli::BenchTrainArgs),
    /// Reading + forward kinematics of every Human3.6M file.
    Load {
        /// Human3.6M folder (default: $SAFEHRI_DATA, else ../shared/data/h36m).
        #[arg(long)]
        data: Option<PathBuf>,
        /// Also time the same work on one thread, side by side.
        #[arg(long)]
        single_thread_peer: bool,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Replanning latency (CHOMP + QP) of the bnn-oms condition with one walking human: median and p99.
    Plan {
        /// The arm's URDF.
        #[arg(long, default_value = "robots/panda_like.urdf")]
        robot: PathBuf,
        /// Replans to measure.
        #[arg(long, default_value_t = 200)]
        replans: usize,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Physics plus monitor with one arm and one human: ticks per second and real-time factor.
    World {
        /// The arm's URDF.
        #[arg(long, default_value = "robots/panda_like.urdf")]
        robot: PathBuf,
        /// Simulated seconds.
        #[arg(long, default_value_t = 20.0)]
        seconds: f64,
        /// dynamic (joint motors) or kinematic.
        #[arg(long, default_value = "dynamic")]
        mode: String,
        /// Rapier solver iterations per step (the episodes' default).
        #[arg(long, default_value_t = safehri::sim::WorldConfig::default().solver_iterations)]
        solver_iterations: usize,
        /// Write the figures as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`| head`) would
    // panic; the default action ends the process quietly, as other tools do.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to SIG_DFL before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(args) => eval(args),
        Command::Train(args) => predict_cli::train(args),
        Command::Calibrate(args) => predict_cli::calibrate(args),
        Command::Experiment(cmd) => predict_cli::experiment(cmd),
        Command::Bench(BenchCommand::Predict(args)) => predict_cli::bench_predict(args),
        Command::Bench(BenchCommand::Train(args)) => predict_cli::bench_train(args),
        Command::Robot(RobotCommand::Info {
            urdf,
            json,
            package_path,
        }) => robot_info(&urdf, json, package_path),
        Command::Replay(args) => replay(args),
        Command::Run {
            scenario,
            conditions,
            record,
            json,
            data,
        } => run_scenario_cli(
            &scenario,
            conditions.as_deref(),
            record.as_deref(),
            json.as_deref(),
            data,
        ),
        Command::Demo { json, record } => run_scenario_cli(
            std::path::Path::new("scenarios/demo.toml"),
            None,
            Some(&record),
            json.as_deref(),
            None,
        ),
        Command::Suite {
            suite,
            jobs,
            shard,
            out,
            data,
        } => {
            use safehri::experiment::suite::{SuiteSpec, run_episodes};
            let (spec, scenarios) = SuiteSpec::load(&suite)?;
            let mut episodes = spec.episodes(&scenarios);
            if let Some(s) = shard {
                episodes = safehri::experiment::suite::shard(episodes, s);
            }
            let runner = safehri::scenario::runner::ScenarioRunner {
                context: safehri::scenario::runner::RunContext::new(data),
            };
            let summary = run_episodes(&episodes, &runner, &out, jobs, true)?;
            println!(
                "suite {}: {} episodes run, {} already done, results in {}",
                spec.name,
                summary.ran,
                summary.already_done,
                out.display()
            );
            Ok(())
        }
        Command::Merge { out, inputs } => {
            let n = safehri::experiment::suite::merge(&inputs, &out)?;
            println!(
                "merged {} folders into {}: {n} new episode files",
                inputs.len(),
                out.display()
            );
            Ok(())
        }
        Command::Report { dir, out } => report(&dir, out),
        Command::Check {
            dir,
            baseline,
            junit,
            update,
        } => check(&dir, &baseline, junit.as_deref(), update),
        Command::Bench(BenchCommand::World {
            robot,
            seconds,
            mode,
            solver_iterations,
            json,
        }) => {
            let mode = safehri::scenario::replay::parse_mode(&mode).map_err(anyhow::Error::msg)?;
            let report = safehri::sim::bench::bench_world_with_peer(
                &robot,
                seconds,
                mode,
                solver_iterations,
            )
            .map_err(|e| anyhow::anyhow!("{e}"))?;
            for b in [&report.run, &report.peer] {
                println!(
                    "{} ({}, {} solver iterations): {} ticks at {:.0} Hz in {:.3} s: {:.0} ticks/s, real-time factor {:.1} (monitor {:.0}% of the time); tracking error RMS {:.2e} rad, max {:.2e} rad",
                    b.robot,
                    b.mode,
                    b.solver_iterations,
                    b.ticks,
                    1.0 / b.dt,
                    b.wall_seconds,
                    b.ticks_per_s,
                    b.real_time_factor,
                    100.0 * b.monitor_share,
                    b.tracking_rms_rad,
                    b.tracking_max_rad
                );
            }
            println!(
                "speed against the kinematic peer in this run: {:.2}",
                report.speed_vs_peer
            );
            if let Some(path) = json {
                write_json(&path, &report)
                    .with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Plan {
            robot,
            replans,
            json,
        }) => {
            if replans == 0 {
                bail!("--replans must be at least 1");
            }
            let b = safehri::plan::bench::bench_plan(&robot, replans)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            println!(
                "{} ({} dof, {} waypoints, {} capsules per frame): {} replans, median {:.2} ms, p99 {:.2} ms (CHOMP {:.2} ms, QP {:.2} ms medians; {} fallbacks; min planned clearance {:.3} m)",
                b.robot,
                b.dof,
                b.waypoints,
                b.capsules,
                b.replans,
                b.median_ms,
                b.p99_ms,
                b.chomp_ms,
                b.qp_ms,
                b.fallbacks,
                b.min_planned_clearance
            );
            if let Some(path) = json {
                write_json(&path, &b).with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
        Command::Bench(BenchCommand::Load {
            data,
            single_thread_peer,
            json,
        }) => {
            let data = data.unwrap_or_else(H36mFolder::default_path);
            let b = safehri::bench::bench_load(&data, single_thread_peer)?;
            println!(
                "loaded {} files, {} frames at 50 fps ({} at 25 fps, both conventions) in {:.3} s on {} threads",
                b.files, b.frames, b.frames_25fps, b.seconds, b.threads
            );
            if let Some(single) = b.seconds_single_thread {
                println!(
                    "same work on 1 thread: {single:.3} s (speed-up {:.2}x)",
                    single / b.seconds
                );
            }
            if let Some(path) = json {
                write_json(&path, &b).with_context(|| format!("writing {}", path.display()))?;
            }
            Ok(())
        }
    }
}

fn robot_info(urdf: &std::path::Path, json: bool, package_paths: Vec<PathBuf>) -> Result<()> {
    let options = safehri::robot::LoadOptions {
        package_paths,
        ..Default::default()
    };
    let model = safehri::robot::load_urdf(urdf, &options)?;
    let proxies = safehri::robot::compute_proxies(&model);
    let info = safehri::robot::RobotInfo::new(&model, &proxies);
    if json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print!("{}", info.to_text());
    }
    Ok(())
}

fn replay(a: ReplayArgs) -> Result<()> {
    use safehri::scenario::replay::{ReplaySpec, parse_mode, parse_path_csv, run};
    use safehri::sim::{JointPath, Placement, SsmParams, WorldConfig};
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
    let mode = parse_mode(&a.mode).map_err(anyhow::Error::msg)?;
    let options = safehri::robot::LoadOptions {
        package_paths: a.package_path.clone(),
        ..Default::default()
    };
    let model = safehri::robot::load_urdf(&a.robot, &options)?;
    let path = match (&a.path, &a.hold) {
        (Some(p), _) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Some(parse_path_csv(p, &text, model.dof()).map_err(anyhow::Error::msg)?)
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
            Some(JointPath::hold(q.clone()))
        }
        (None, None) => None,
    };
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
    if let Some(path) = &a.json {
        write_json(path, &report).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn eval(args: EvalArgs) -> Result<()> {
    let synthetic_set = SyntheticSet;
    let folder;
    let (source, subject): (&dyn MotionSource, String) = if args.synthetic {
        (&synthetic_set, "synthetic".into())
    } else if let Some(dir) = &args.data {
        folder = H36mFolder::open(dir)?;
        (&folder, args.subject.clone())
    } else {
        let dir = H36mFolder::default_path();
        match H36mFolder::open(&dir) {
            Ok(f) => {
                folder = f;
                (&folder, args.subject.clone())
            }
            Err(_) => {
                eprintln!(
                    "note: no Human3.6M folder at {} (set --data or SAFEHRI_DATA); evaluating on the built-in synthetic set",
                    dir.display()
                );
                (&synthetic_set, "synthetic".into())
            }
        }
    };
    let known = source.actions();
    let actions: Vec<String> = if args.actions == "all" {
        known
    } else {
        let list: Vec<String> = args
            .actions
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
        list
    };
    if args.umd || args.oms {
        let scored = predict_cli::ScoredEvalArgs {
            predictor: args.predictor.clone(),
            protocol: args.protocol,
            joints: args.joints,
            frame: args.frame,
            horizons_ms: args.horizons_ms.clone(),
            observed: args.observed,
            predicted: args.predicted,
            samples: args.samples,
            seed: args.seed,
            json: args.json.clone(),
            umd: args.umd,
            oms: args.oms,
        };
        return predict_cli::eval_scored(&scored, source, subject, actions);
    }
    let predictor = predictor_from_spec(&args.predictor)?;
    let config = EvalConfig {
        subject,
        actions,
        protocol: args.protocol,
        joints: args.joints,
        frame: args.frame,
        horizons_ms: args.horizons_ms,
        observed: args.observed,
        predicted: args.predicted,
        samples: args.samples,
        seed: args.seed,
    };
    let report = evaluate(source, predictor.as_ref(), &config)?;
    print!("{}", format_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Reads a suite output folder's episodes into a report (an empty folder is an error).
/// A report from a suite output folder, or from the JSON file that `run`,
/// `demo` and `report` write.
fn load_report(dir: &std::path::Path) -> Result<safehri::experiment::report::Report> {
    if dir.is_file() {
        let text =
            std::fs::read_to_string(dir).with_context(|| format!("reading {}", dir.display()))?;
        return serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not a safehri report (the JSON of run, demo or report)",
                dir.display()
            )
        });
    }
    let episodes = safehri::experiment::suite::collect_episodes(dir)?;
    if episodes.is_empty() {
        bail!("{}: no episode results under episodes/", dir.display());
    }
    Ok(safehri::experiment::report::Report::from_episodes(
        &episodes,
    ))
}

fn report(dir: &std::path::Path, out: Option<PathBuf>) -> Result<()> {
    let report = load_report(dir)?;
    let out = out.unwrap_or_else(|| dir.join("report"));
    let write = |name: &str, text: &str| {
        let p = out.join(name);
        safehri::io::write_atomic(&p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display()))
    };
    let markdown = report.markdown();
    write("report.md", &markdown)?;
    write("report.csv", &report.csv())?;
    write_json(&out.join("report.json"), &report)
        .with_context(|| format!("writing {}", out.display()))?;
    print!("{markdown}");
    match safehri::experiment::plots::write_plots(&report, &out) {
        Ok(files) => println!("\nwrote {} and {} plot files", out.display(), files.len()),
        Err(e) => eprintln!("warning: plots not written: {e}"),
    }
    Ok(())
}

fn check(
    dir: &std::path::Path,
    baseline: &std::path::Path,
    junit: Option<&std::path::Path>,
    update: bool,
) -> Result<()> {
    use safehri::experiment::check::{Baseline, Tolerances, junit_xml};
    let report = load_report(dir)?;
    if update {
        let b = Baseline::from_report(&report, Tolerances::default());
        write_json(baseline, &b).with_context(|| format!("writing {}", baseline.display()))?;
        println!(
            "wrote baseline {} ({} conditions)",
            baseline.display(),
            b.conditions.len()
        );
        return Ok(());
    }
    let text = std::fs::read_to_string(baseline)
        .with_context(|| format!("reading {}", baseline.display()))?;
    let b: Baseline = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a baseline file", baseline.display()))?;
    let items = b.check(&report);
    for i in &items {
        println!("{} {}", if i.passed { "ok  " } else { "FAIL" }, i.message);
    }
    if let Some(path) = junit {
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("suite");
        let xml = junit_xml(name, &items).map_err(anyhow::Error::msg)?;
        safehri::io::write_atomic(path, xml.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let failed = items.iter().filter(|i| !i.passed).count();
    if failed > 0 {
        bail!(
            "{failed} of {} checks regressed against {}",
            items.len(),
            baseline.display()
        );
    }
    println!(
        "{} checks passed against {}",
        items.len(),
        baseline.display()
    );
    Ok(())
}

fn run_scenario_cli(
    scenario: &std::path::Path,
    conditions: Option<&[String]>,
    record: Option<&std::path::Path>,
    json: Option<&std::path::Path>,
    data: Option<PathBuf>,
) -> Result<()> {
    let spec = safehri::scenario::ScenarioSpec::load(scenario)?;
    let ctx = safehri::scenario::runner::RunContext::new(data);
    let start = std::time::Instant::now();
    let (episodes, report) =
        safehri::experiment::batch::run_scenario(&spec, conditions, &ctx, record)
            .map_err(anyhow::Error::msg)?;
    println!(
        "{}: {} episodes in {:.1} s\n",
        spec.name,
        episodes.len(),
        start.elapsed().as_secs_f64()
    );
    print!("{}", safehri::experiment::report::table(&report.conditions));
    if let Some(r) = record {
        println!("\nrecording(s) beside {}", r.display());
    }
    if let Some(path) = json {
        write_json(path, &report).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
