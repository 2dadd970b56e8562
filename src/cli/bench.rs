//! Benchmarks (figures, not pass/fail): `bench predict`, `bench train`,
//! `bench load`, `bench plan` and `bench world`.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};

use safehri::motion::dataset::H36mFolder;
use safehri::sim::WorldConfig;

use super::save_json;

/// The `safehri bench` commands.
#[derive(Subcommand)]
pub enum BenchCommand {
    /// Latency of one N-sample prediction of a learned predictor.
    Predict(BenchPredictArgs),
    /// Training throughput (windows/s) of a learned predictor on random windows.
    Train(BenchTrainArgs),
    /// Reading + forward kinematics of every Human3.6M file.
    Load(BenchLoadArgs),
    /// Replanning latency (CHOMP + QP) of the bnn-oms condition with one walking human: median and p99.
    Plan(BenchPlanArgs),
    /// Physics plus monitor with one arm and one human: ticks per second and real-time factor.
    World(BenchWorldArgs),
}

/// Runs a `safehri bench` command.
pub fn bench(cmd: BenchCommand) -> Result<()> {
    match cmd {
        BenchCommand::Predict(args) => bench_predict(args),
        BenchCommand::Train(args) => bench_train(args),
        BenchCommand::Load(args) => bench_load(args),
        BenchCommand::Plan(args) => bench_plan(args),
        BenchCommand::World(args) => bench_world(args),
    }
}

/// `safehri bench load`.
#[derive(Args)]
pub struct BenchLoadArgs {
    /// Human3.6M folder (default: $SAFEHRI_DATA, else ../shared/data/h36m).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Also time the same work on one thread, side by side.
    #[arg(long)]
    single_thread_peer: bool,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// `safehri bench plan`.
#[derive(Args)]
pub struct BenchPlanArgs {
    /// The arm's URDF.
    #[arg(long, default_value = "robots/panda_like.urdf")]
    robot: PathBuf,
    /// Replans to measure.
    #[arg(long, default_value_t = 200)]
    replans: usize,
    /// Waypoints the QP certifies at most (default 25, 1 s; 50 certifies
    /// the whole trusted horizon of the 2 s plan).
    #[arg(long)]
    max_certified: Option<usize>,
    /// People around the arm: one count, or several (e.g. 1,2,4) run side
    /// by side, replan by replan.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    people: Vec<usize>,
    /// Write the figures as JSON here (an array when several people counts run).
    #[arg(long)]
    json: Option<PathBuf>,
}

/// `safehri bench world`.
#[derive(Args)]
pub struct BenchWorldArgs {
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
    #[arg(long, default_value_t = WorldConfig::default().solver_iterations)]
    solver_iterations: usize,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The PyTorch peer of `bench predict` and `bench train`.
#[derive(Args)]
pub struct PeerArgs {
    /// Run the PyTorch twin (`benches/fmp_torch.py` for the FMP,
    /// `benches/mlp_torch.py` for the MLP) beside safehri, round after
    /// round, and report both and their ratio (needs torch).
    #[arg(long)]
    pub peer: Option<PathBuf>,
    /// The Python interpreter of the peer.
    #[arg(long, default_value = "python3")]
    pub python: PathBuf,
    /// Rounds of the comparison.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Thread counts of the comparison, alternating within each round
    /// (both sides on the same count).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
}

impl PeerArgs {
    /// The peer, checked, if one is asked for.
    fn peer(&self) -> Result<Option<safehri::predict::fmp::peer::TorchPeer>> {
        let Some(script) = &self.peer else {
            return Ok(None);
        };
        if !script.is_file() {
            bail!("--peer {}: no such script", script.display());
        }
        if self.threads.is_empty() || self.threads.contains(&0) {
            bail!(
                "--threads {:?}: each count must be at least 1",
                self.threads
            );
        }
        Ok(Some(safehri::predict::fmp::peer::TorchPeer {
            python: self.python.clone(),
            script: script.clone(),
        }))
    }
}

/// Prints a side-by-side comparison.
fn print_comparison(c: &safehri::predict::fmp::peer::PeerComparison) {
    println!("{} against {}: {}", c.benchmark, c.peer, c.measure);
    for r in &c.rounds {
        println!(
            "  round {} ({} threads): safehri {:.2}, PyTorch {:.2}, ratio {:.2} ({:.1} GFLOP/s)",
            r.round, r.threads, r.safehri, r.peer, r.ratio, r.safehri_gflops
        );
    }
    for s in &c.summary {
        println!(
            "  {} threads, {} rounds: ratio {:.2}-{:.2}; {:.1}-{:.1} GFLOP/s = {:.0}-{:.0}% of the SGEMM rate {:.1} GFLOP/s (gemm {:.1}, PyTorch {:.1})",
            s.threads,
            s.rounds,
            s.ratio_range[0],
            s.ratio_range[1],
            s.gflops_range[0],
            s.gflops_range[1],
            100.0 * s.sgemm_fraction_range[0],
            100.0 * s.sgemm_fraction_range[1],
            s.sgemm_gflops,
            s.sgemm_gemm_gflops,
            s.sgemm_torch_gflops
        );
    }
}

/// `safehri bench predict`.
#[derive(Args)]
pub struct BenchPredictArgs {
    /// Model folder or `.onnx` file (default: random weights of --hidden units).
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
    /// flex, or ndarray, cuda, wgpu with the cargo features of the same names.
    #[arg(long)]
    pub backend: Option<safehri::predict::fmp::training::Backend>,
    /// native (hand-written CPU path, default) or burn.
    #[arg(long, default_value = "native")]
    pub engine: safehri::predict::fmp::Engine,
    /// People predicted per round: one count, or several (e.g. 1,2,4)
    /// alternating within every iteration.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub people: Vec<usize>,
    /// The PyTorch peer (one person).
    #[command(flatten)]
    pub peer: PeerArgs,
    /// Write the figures as JSON here (an array when several people counts
    /// run; the comparison with --peer).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `safehri bench train`.
#[derive(Args)]
pub struct BenchTrainArgs {
    /// fmp, seq2seq or mlp.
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
    /// flex, or ndarray, cuda, wgpu with the cargo features of the same names.
    #[arg(long, default_value = "flex")]
    pub backend: safehri::predict::fmp::training::Backend,
    /// The gradients' code: auto, native or burn (as `safehri train`).
    #[arg(long, default_value = "auto")]
    pub engine: safehri::predict::fmp::training::TrainEngine,
    /// The PyTorch peer.
    #[command(flatten)]
    pub peer: PeerArgs,
    /// Write the figures as JSON here (the comparison with --peer).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// `safehri bench predict`.
fn bench_predict(args: BenchPredictArgs) -> Result<()> {
    let BenchPredictArgs {
        predictor,
        hidden,
        samples,
        iters,
        backend,
        engine,
        people,
        peer,
        json,
    } = args;
    if people.is_empty()
        || people
            .iter()
            .any(|&n| n == 0 || n > safehri::motion::MAX_PEOPLE)
    {
        bail!(
            "--people {people:?}: each count must be 1 to {}",
            safehri::motion::MAX_PEOPLE
        );
    }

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
    if let Some(torch) = peer.peer()? {
        if people != [1] {
            bail!("--peer compares one person's prediction: leave --people out");
        }
        // The peer gets the same weights where there are any.
        let weights = tempfile::NamedTempFile::new()?;
        let weights = match &predictor {
            Some(dir) if dir.is_dir() => {
                super::export::export_weights(super::export::ExportWeightsArgs {
                    model: dir.clone(),
                    json: weights.path().to_path_buf(),
                })?;
                Some(weights)
            }
            _ => None,
        };
        let c = safehri::predict::fmp::bench::compare_predict(
            &p,
            &torch,
            weights.as_ref().map(|w| w.path()),
            samples,
            iters,
            peer.rounds,
            &peer.threads,
            &model,
        )
        .map_err(anyhow::Error::msg)?;
        print_comparison(&c);
        return save_json(json.as_deref(), &c);
    }
    let runs = bench_predict(&p, samples, iters, model, &people)?;
    for b in &runs {
        println!(
            "{} samples, hidden {}, {} in / {} out, {} ({} engine), {} people: median {:.2} ms, p95 {:.2} ms (forward {:.2} ms) over {} runs, {} threads",
            b.samples,
            b.hidden,
            b.observed,
            b.predicted,
            b.backend,
            b.engine,
            b.people,
            b.median_ms,
            b.p95_ms,
            b.forward_median_ms,
            b.iters,
            b.threads
        );
    }
    if let [one] = runs.as_slice() {
        return save_json(json.as_deref(), one);
    }
    for b in &runs[1..] {
        println!(
            "median prediction time, {} people against {}: {:.2}x batched ({:.2} ms), {:.2}x one after another ({:.2} ms)",
            b.people,
            runs[0].people,
            b.median_ms / runs[0].median_ms,
            b.median_ms,
            b.sequential_median_ms / runs[0].median_ms,
            b.sequential_median_ms
        );
    }
    save_json(json.as_deref(), &runs)
}

/// `safehri bench train`.
fn bench_train(args: BenchTrainArgs) -> Result<()> {
    let BenchTrainArgs {
        model,
        hidden,
        batch,
        steps,
        backend,
        engine,
        peer,
        json,
    } = args;
    if let Some(torch) = peer.peer()? {
        if model != safehri::predict::fmp::config::ModelKind::Fmp {
            bail!("--peer: the PyTorch twin is the FMP's; leave --model out");
        }
        let c = safehri::predict::fmp::bench::compare_train(
            &torch,
            hidden,
            batch,
            steps,
            peer.rounds,
            &peer.threads,
            backend,
            engine,
        )
        .map_err(anyhow::Error::msg)?;
        print_comparison(&c);
        return save_json(json.as_deref(), &c);
    }

    let b = safehri::predict::fmp::bench::bench_train(model, hidden, batch, steps, backend, engine)
        .map_err(anyhow::Error::msg)?;
    println!(
        "{} hidden {} batch {} on {} ({} engine): {:.1} windows/s (median step {:.1} ms over {} steps, {} threads)",
        b.model,
        b.hidden,
        b.batch,
        b.backend,
        b.engine,
        b.windows_per_s,
        b.step_median_ms,
        b.steps,
        b.threads
    );
    save_json(json.as_deref(), &b)
}

/// `safehri bench load`.
fn bench_load(args: BenchLoadArgs) -> Result<()> {
    let data = args.data.unwrap_or_else(H36mFolder::default_path);
    let b = safehri::bench::bench_load(&data, args.single_thread_peer)?;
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
    save_json(args.json.as_deref(), &b)
}

/// `safehri bench plan`.
fn bench_plan(args: BenchPlanArgs) -> Result<()> {
    if args.replans == 0 {
        bail!("--replans must be at least 1");
    }
    let runs = safehri::plan::bench::bench_plan(
        &args.robot,
        args.replans,
        args.max_certified,
        &args.people,
    )
    .map_err(|e| anyhow::anyhow!("--people: {e}"))?;
    for b in &runs {
        println!(
            "{} ({} dof, {} waypoints, {} people, {} capsules per frame): {} replans, median {:.2} ms, p99 {:.2} ms (CHOMP {:.2} / {:.2} ms, QP {:.2} / {:.2} ms median / p99; CHOMP iterations median {:.0}, max {:.0} of {}, budget hit in {} replans; {} fallbacks; min planned clearance {:.3} m)",
            b.robot,
            b.dof,
            b.waypoints,
            b.people,
            b.capsules,
            b.replans,
            b.median_ms,
            b.p99_ms,
            b.chomp_ms,
            b.chomp_p99_ms,
            b.qp_ms,
            b.qp_p99_ms,
            b.chomp_iterations,
            b.chomp_iterations_max,
            b.chomp_budget,
            b.chomp_budget_hits,
            b.fallbacks,
            b.min_planned_clearance
        );
    }
    if let [one] = runs.as_slice() {
        return save_json(args.json.as_deref(), one);
    }
    let first = &runs[0];
    for b in &runs[1..] {
        println!(
            "median replanning time, {} people against {}: {:.2}x",
            b.people,
            first.people,
            b.median_ms / first.median_ms
        );
    }
    save_json(args.json.as_deref(), &runs)
}

/// `safehri bench world`.
fn bench_world(args: BenchWorldArgs) -> Result<()> {
    let mode = safehri::scenario::replay::parse_mode(&args.mode).map_err(anyhow::Error::msg)?;
    let report = safehri::sim::bench::bench_world_with_peer(
        &args.robot,
        args.seconds,
        mode,
        args.solver_iterations,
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
    save_json(args.json.as_deref(), &report)
}
