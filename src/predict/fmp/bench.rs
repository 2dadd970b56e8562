//! Benchmarks of the learned predictors (`safehri bench predict`, `safehri
//! bench train`): figures, never assertions.

use std::path::Path;
use std::time::Instant;

use nalgebra::Vector3;
use serde::Serialize;

use super::Net;
use super::config::{ModelKind, NetConfig};
use super::data::Batch;
use super::inference::LearnedPredictor;
use super::masks::McMasks;
use super::model::NormStats;
use super::peer::{PeerComparison, PeerRound, ThreadSummary, TorchPeer, range};
use super::training::{Backend, TrainConfig, TrainEngine, optimizer, train_step};
use crate::motion::{JointSet, Motion};
use crate::predict::PredictRequest;
use crate::predict::model_file::{self, ModelMeta};
use crate::predict::oms::OmsConfig;

/// Result of `safehri bench predict`.
#[derive(Clone, Debug, Serialize)]
pub struct PredictBench {
    /// People predicted per replan (in one batched pass, as the runner
    /// does).
    pub people: usize,
    /// Median wall time of predicting every person once, batched, ms.
    pub median_ms: f64,
    /// Median wall time of predicting them one after another instead (the
    /// same predictions), ms, measured in the same rounds.
    pub sequential_median_ms: f64,
    /// 95th percentile, ms.
    pub p95_ms: f64,
    /// Median of the batched forward pass alone, ms.
    pub forward_median_ms: f64,
    /// Samples per prediction.
    pub samples: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Backend.
    pub backend: String,
    /// Inference engine (native or burn).
    pub engine: String,
    /// Observed frames.
    pub observed: usize,
    /// Predicted frames.
    pub predicted: usize,
    /// Timed iterations (after warm-up).
    pub iters: usize,
    /// Rayon threads.
    pub threads: usize,
    /// Model folder, or "random weights".
    pub model: String,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

/// A predictor with random weights and identity-ish normalisation, for
/// timing a size no trained model exists for.
pub fn random_predictor(
    kind: ModelKind,
    hidden: usize,
    backend: Backend,
) -> Result<LearnedPredictor, String> {
    let device = backend.device()?;
    let net_cfg = NetConfig::new(kind, hidden);
    let net = Net::new(&net_cfg, 1, &device);
    let mut norm = NormStats::identity(&net_cfg);
    norm.std.iter_mut().for_each(|s| *s = 0.1);
    let meta = ModelMeta {
        format: model_file::FORMAT.into(),
        version: model_file::VERSION,
        net: net_cfg,
        norm,
        weights_bytes: 0,
        weights_fnv1a64: String::new(),
        umd: None,
        oms: OmsConfig::default(),
        sigma_calibration: None,
        conformal: None,
        conformal_by_noise: Vec::new(),
        training: Default::default(),
        validation: None,
    };
    Ok(LearnedPredictor::from_parts(
        format!("random-{kind}-{hidden}"),
        net,
        meta,
        device,
        backend,
    ))
}

/// A plausible 17-joint observation: a standing skeleton drifting forward.
pub fn test_observation(frames: usize) -> Motion {
    test_observation_of(frames, JointSet::J17.len())
}

/// [`test_observation`] with `joints` joints.
pub fn test_observation_of(frames: usize, joints: usize) -> Motion {
    let mut pos = Vec::with_capacity(frames * joints);
    for t in 0..frames {
        for j in 0..joints {
            let x = 0.02 * t as f64 + 0.05 * (j as f64 * 0.7).sin();
            pos.push(Vector3::new(
                x,
                0.1 * (j as f64).cos(),
                0.9 + 0.05 * j as f64,
            ));
        }
    }
    Motion::new(joints, pos)
}

/// Times `iters` rounds of predictions of `samples` samples (after 3
/// warm-up runs) for each count of `people`: a round predicts that many
/// people in one batched pass (each its own observation and seed, as the
/// runner does), and once more one after another. The counts and the two
/// ways alternate within every iteration, so that the machine's load falls
/// on all of them alike.
pub fn bench_predict(
    predictor: &LearnedPredictor,
    samples: usize,
    iters: usize,
    model: String,
    people: &[usize],
) -> Result<Vec<PredictBench>, crate::predict::PredictError> {
    let cfg = &predictor.meta().net;
    let most = people.iter().copied().max().unwrap_or(1);
    // Each person seen from a place of their own: the test window shifted.
    let observations: Vec<Motion> = (0..most)
        .map(|p| {
            let base = test_observation_of(cfg.observed, cfg.joint_count());
            let shift = Vector3::new(0.3 * p as f64, -0.2 * p as f64, 0.0);
            Motion::new(
                base.joints(),
                base.positions().iter().map(|q| q + shift).collect(),
            )
        })
        .collect();
    let req = PredictRequest {
        frames: cfg.predicted,
        samples,
        seed: 7,
    };
    for _ in 0..3 {
        predictor.predict_many_timed(&observations[..most], &vec![req; most])?;
    }
    let mut total = vec![Vec::with_capacity(iters); people.len()];
    let mut sequential = vec![Vec::with_capacity(iters); people.len()];
    let mut fwd = vec![Vec::with_capacity(iters); people.len()];
    for i in 0..iters.max(1) {
        for (c, &n) in people.iter().enumerate() {
            let requests: Vec<PredictRequest> = (0..n)
                .map(|p| PredictRequest {
                    seed: i as u64 * 16 + p as u64,
                    ..req
                })
                .collect();
            let t = Instant::now();
            let (_, timing) = predictor.predict_many_timed(&observations[..n], &requests)?;
            total[c].push(t.elapsed().as_secs_f64() * 1e3);
            fwd[c].push(timing.forward_ms);
            let t = Instant::now();
            for (obs, r) in observations[..n].iter().zip(&requests) {
                predictor.predict_timed(obs, r)?;
            }
            sequential[c].push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(people
        .iter()
        .zip(
            total
                .iter_mut()
                .zip(fwd.iter_mut())
                .zip(sequential.iter_mut()),
        )
        .map(|(&n, ((total, fwd), sequential))| PredictBench {
            people: n,
            median_ms: percentile(&mut total.clone(), 0.5),
            sequential_median_ms: percentile(sequential, 0.5),
            p95_ms: percentile(total, 0.95),
            forward_median_ms: percentile(fwd, 0.5),
            samples,
            hidden: cfg.hidden,
            backend: predictor.backend().to_string(),
            engine: format!("{:?}", predictor.engine()).to_lowercase(),
            observed: cfg.observed,
            predicted: cfg.predicted,
            iters: iters.max(1),
            threads: rayon::current_num_threads(),
            model: model.clone(),
        })
        .collect())
}

/// Result of `safehri bench train`.
#[derive(Clone, Debug, Serialize)]
pub struct TrainBench {
    /// Training windows per second (forward + backward + Adam step).
    pub windows_per_s: f64,
    /// Median step time, ms.
    pub step_median_ms: f64,
    /// Batch size.
    pub batch: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Model kind.
    pub model: String,
    /// Backend.
    pub backend: String,
    /// The gradients' code (native or burn).
    pub engine: String,
    /// Timed steps (after one warm-up step).
    pub steps: usize,
    /// Rayon threads.
    pub threads: usize,
}

/// Times `steps` optimiser steps on random windows.
pub fn bench_train(
    kind: ModelKind,
    hidden: usize,
    batch: usize,
    steps: usize,
    backend: Backend,
    engine: TrainEngine,
) -> Result<TrainBench, String> {
    let engine = engine.resolve(kind, backend)?;
    let net_cfg = NetConfig::new(kind, hidden);
    let device = backend.device()?.autodiff();
    let mut cfg = TrainConfig::new(net_cfg.clone(), std::env::temp_dir());
    cfg.batch = batch;
    let mut optim = optimizer(&cfg);
    let mut net = Net::new(&net_cfg, 1, &device);
    let len = batch * net_cfg.coords();
    let b = Batch {
        size: batch,
        observed: (0..len * net_cfg.observed)
            .map(|i| ((i % 97) as f32) * 0.01)
            .collect(),
        future: (0..len * net_cfg.predicted)
            .map(|i| ((i % 89) as f32) * 0.01)
            .collect(),
    };
    let norm = NormStats::identity(&net_cfg);
    let mut times = Vec::new();
    for s in 0..steps.max(1) + 1 {
        let masks = McMasks::for_prediction(&net_cfg, s as u64, batch);
        let t = Instant::now();
        let (n, _) = train_step(
            net, &mut optim, &b, &masks, &norm, &net_cfg, 1e-4, 0.0, &device, engine,
        );
        net = n;
        if s > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    let total: f64 = times.iter().sum();
    let mut ms: Vec<f64> = times.iter().map(|t| t * 1e3).collect();
    Ok(TrainBench {
        windows_per_s: (batch * times.len()) as f64 / total,
        step_median_ms: percentile(&mut ms, 0.5),
        batch,
        hidden,
        model: kind.to_string(),
        backend: backend.to_string(),
        engine: engine.to_string(),
        steps: times.len(),
        threads: rayon::current_num_threads(),
    })
}

/// Floating-point operations of one FMP row (a sample of a prediction, or a
/// training window) through the forward pass: twice the multiply-adds of
/// its matrix products (the element-wise work is not counted).
pub fn fmp_flop_per_row(cfg: &NetConfig) -> f64 {
    let (h, d) = (cfg.hidden as f64, cfg.dynamics() as f64);
    let g = 3.0 * h;
    let enc_steps = cfg.observed.saturating_sub(3) as f64;
    let frames = cfg.predicted as f64;
    let step = d * g + h * g;
    2.0 * (enc_steps * step + frames * (step + h * 2.0 * cfg.coords() as f64))
}

/// Multiply-adds ×2 of one row (sample) of the MLP's forward pass: the
/// DCT, the spatial layers, the blocks' temporal maps, the inverse DCT of
/// both heads and the optional skip.
pub fn mlp_flop_per_row(cfg: &NetConfig) -> f64 {
    let (c, d, j) = (
        cfg.coords() as f64,
        cfg.hidden as f64,
        cfg.joint_count() as f64,
    );
    let l = crate::predict::mlp::temporal_length(cfg.observed, cfg.predicted) as f64;
    let f = cfg.predicted as f64;
    let mlp = cfg.mlp.as_ref();
    let blocks = mlp.map_or(0, |m| m.blocks) as f64;
    let skip = if mlp.is_some_and(|m| m.linear_skip) {
        c * l * f
    } else {
        0.0
    };
    2.0 * (c * l * l + l * c * d + blocks * d * l * l + l * d * (c + j) + (c + j) * l * f + skip)
}

/// The forward pass's multiply-adds ×2 per row of `cfg`'s network (the FMP
/// or the MLP; the peers' two kinds).
pub fn flop_per_row(cfg: &NetConfig) -> Result<f64, String> {
    match cfg.kind {
        ModelKind::Fmp => Ok(fmp_flop_per_row(cfg)),
        ModelKind::Mlp => Ok(mlp_flop_per_row(cfg)),
        other => Err(format!(
            "the PyTorch peers are the FMP's (benches/fmp_torch.py) and the MLP's (benches/mlp_torch.py); this model is {other}"
        )),
    }
}

/// `gemm`'s single-precision rate on `n × n` products on the current rayon
/// threads, GFLOP/s: the median of 5 products after one warm-up.
pub fn sgemm_gflops(n: usize) -> f64 {
    let a: Vec<f32> = (0..n * n).map(|i| ((i % 13) as f32) * 0.01).collect();
    let b: Vec<f32> = (0..n * n).map(|i| ((i % 7) as f32) * 0.02).collect();
    let mut c = vec![0.0f32; n * n];
    let threads = rayon::current_num_threads();
    let par = if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    let mut times = Vec::new();
    for i in 0..6 {
        let t = Instant::now();
        // SAFETY: three n × n row-major matrices, `c` distinct from `a`, `b`.
        unsafe {
            gemm::gemm(
                n,
                n,
                n,
                c.as_mut_ptr(),
                1,
                n as isize,
                false,
                a.as_ptr(),
                1,
                n as isize,
                b.as_ptr(),
                1,
                n as isize,
                0.0f32,
                1.0f32,
                false,
                false,
                false,
                par,
            );
        }
        if i > 0 {
            times.push(t.elapsed().as_secs_f64());
        }
    }
    std::hint::black_box(&c);
    2.0 * (n as f64).powi(3) / percentile(&mut times, 0.5) / 1e9
}

/// A rayon pool of `threads` threads.
fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("a pool of {threads} threads: {e}"))
}

/// Side size of the SGEMM reference products.
const SGEMM_N: usize = 1536;

/// The SGEMM rates (the faster of `gemm` and the peer's) per thread count.
fn sgemm_rates(peer: &TorchPeer, threads: &[usize]) -> Result<Vec<(f64, f64)>, String> {
    threads
        .iter()
        .map(|&t| {
            let ours = pool(t)?.install(|| sgemm_gflops(SGEMM_N));
            let theirs = peer.sgemm_gflops(SGEMM_N, t).map_err(|e| e.to_string())?;
            Ok((ours, theirs))
        })
        .collect()
}

/// Rounds of `measure` (safehri) and `peer_measure` alternating, each
/// thread count in turn within a round, summarised.
#[allow(clippy::too_many_arguments)]
fn compare(
    benchmark: &str,
    measure: &str,
    lower_is_better: bool,
    flop_per_unit: f64,
    peer: &TorchPeer,
    threads: &[usize],
    rounds: usize,
    ours: impl Fn() -> Result<f64, String> + Sync,
    mut theirs: impl FnMut(usize) -> Result<f64, String>,
) -> Result<PeerComparison, String> {
    let pools: Vec<rayon::ThreadPool> =
        threads.iter().map(|&t| pool(t)).collect::<Result<_, _>>()?;
    let sgemm = sgemm_rates(peer, threads)?;
    let gflops = |v: f64| {
        if lower_is_better {
            flop_per_unit / (v / 1e3) / 1e9
        } else {
            flop_per_unit * v / 1e9
        }
    };
    let mut all = Vec::new();
    for round in 1..=rounds.max(1) {
        for (&t, pool) in threads.iter().zip(&pools) {
            let s = pool.install(&ours)?;
            let p = theirs(t)?;
            all.push(PeerRound {
                round,
                threads: t,
                safehri: s,
                peer: p,
                ratio: s / p,
                safehri_gflops: gflops(s),
            });
        }
    }
    let summary = threads
        .iter()
        .zip(&sgemm)
        .map(|(&t, &(gemm_rate, torch_rate))| {
            let mine: Vec<&PeerRound> = all.iter().filter(|r| r.threads == t).collect();
            let best = gemm_rate.max(torch_rate);
            ThreadSummary {
                threads: t,
                rounds: mine.len(),
                ratio_range: range(mine.iter().map(|r| r.ratio)),
                safehri_range: range(mine.iter().map(|r| r.safehri)),
                peer_range: range(mine.iter().map(|r| r.peer)),
                gflops_range: range(mine.iter().map(|r| r.safehri_gflops)),
                sgemm_gflops: best,
                sgemm_gemm_gflops: gemm_rate,
                sgemm_torch_gflops: torch_rate,
                sgemm_fraction_range: range(mine.iter().map(|r| r.safehri_gflops / best)),
            }
        })
        .collect();
    Ok(PeerComparison {
        benchmark: benchmark.into(),
        measure: measure.into(),
        lower_is_better,
        flop_per_unit,
        rounds: all,
        summary,
        peer: format!("{} {}", peer.python.display(), peer.script.display()),
    })
}

/// `bench predict` against the PyTorch peer: one person, `samples`
/// samples, `iters` timed predictions a round, on each of `threads`.
/// `weights` (a `safehri export-weights` file of the same model) gives the
/// peer the same network.
#[allow(clippy::too_many_arguments)]
pub fn compare_predict(
    predictor: &LearnedPredictor,
    peer: &TorchPeer,
    weights: Option<&Path>,
    samples: usize,
    iters: usize,
    rounds: usize,
    threads: &[usize],
    model: &str,
) -> Result<PeerComparison, String> {
    let cfg = predictor.meta().net.clone();
    let flop = flop_per_row(&cfg)? * samples as f64;
    compare(
        "predict",
        &format!("median ms of an N = {samples} prediction (one person, {iters} timed a round)"),
        true,
        flop,
        peer,
        threads,
        rounds,
        || {
            bench_predict(predictor, samples, iters, model.to_string(), &[1])
                .map(|b| b[0].median_ms)
                .map_err(|e| e.to_string())
        },
        |t| {
            peer.predict_ms(cfg.hidden, samples, iters, t, weights)
                .map_err(|e| e.to_string())
        },
    )
}

/// `bench train` against the PyTorch peer: windows per second of the FMP at
/// `hidden` units, batch `batch`, `steps` timed steps a round, on each of
/// `threads`, with safehri's `engine`.
#[allow(clippy::too_many_arguments)]
pub fn compare_train(
    peer: &TorchPeer,
    hidden: usize,
    batch: usize,
    steps: usize,
    rounds: usize,
    threads: &[usize],
    backend: Backend,
    engine: TrainEngine,
) -> Result<PeerComparison, String> {
    let cfg = NetConfig::new(ModelKind::Fmp, hidden);
    // Forward, and the backward pass's two products per forward product.
    let flop = 3.0 * fmp_flop_per_row(&cfg);
    compare(
        "train",
        &format!("training windows per second (batch {batch}, {steps} timed steps a round)"),
        false,
        flop,
        peer,
        threads,
        rounds,
        || {
            bench_train(ModelKind::Fmp, hidden, batch, steps, backend, engine)
                .map(|b| b.windows_per_s)
        },
        |t| {
            peer.train_windows_per_s(hidden, batch, steps, t)
                .map_err(|e| e.to_string())
        },
    )
}
