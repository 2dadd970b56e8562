//! One optimiser step: the batch as tensors, the optimiser, the draw of
//! step `k`'s windows and masks (a function of `(seed, k)` only), and the
//! forward/backward pass.

use burn::grad_clipping::GradientClippingConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::TrainConfig;
use crate::predict::fmp::config::{COORDS, NetConfig};
use crate::predict::fmp::data::Batch;
use crate::predict::fmp::masks::{McMasks, sample_seed};
use crate::predict::fmp::model::NormStats;
use crate::predict::fmp::{Net, loss};

/// Builds tensors for a batch: observed `[B, O, 51]` and future `[B, P, 51]`.
pub fn batch_tensors(b: &Batch, config: &NetConfig, device: &Device) -> (Tensor<3>, Tensor<3>) {
    let obs = Tensor::<3>::from_data(
        TensorData::new(b.observed.clone(), [b.size, config.observed, COORDS]),
        device,
    );
    let fut = Tensor::<3>::from_data(
        TensorData::new(b.future.clone(), [b.size, config.predicted, COORDS]),
        device,
    );
    (obs, fut)
}

/// One optimiser step on `net`; returns the updated network and the loss.
#[allow(clippy::too_many_arguments)]
pub fn train_step(
    net: Net,
    optim: &mut ModuleOptimizer,
    b: &Batch,
    masks: &McMasks,
    norm: &NormStats,
    config: &NetConfig,
    lr: f64,
    beta_nll: f64,
    device: &Device,
) -> (Net, f64) {
    let (obs, fut) = batch_tensors(b, config, device);
    let mt = masks.to_tensors(config, device);
    let nt = norm.to_tensors(config.input_features(), device);
    let out = net.forward(obs, &mt, &nt, config.predicted);
    let l = loss(out, fut, beta_nll);
    let value = l.clone().into_scalar::<f32>() as f64;
    let grads = l.backward();
    let net = match net {
        Net::Fmp(n) => {
            let g = GradientsParams::from_grads(grads, &n);
            Net::Fmp(optim.step(lr, n, g))
        }
        Net::Seq2Seq(n) => {
            let g = GradientsParams::from_grads(grads, &n);
            Net::Seq2Seq(optim.step(lr, n, g))
        }
    };
    (net, value)
}

/// The optimiser of a config.
pub fn optimizer(config: &TrainConfig) -> ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(1e-8)
        .with_weight_decay(
            (config.weight_decay > 0.0).then(|| WeightDecayConfig::new(config.weight_decay as f32)),
        )
        .with_grad_clipping(
            (config.grad_clip > 0.0)
                .then_some(GradientClippingConfig::Norm(config.grad_clip as f32)),
        )
        .init()
}

/// The refs and masks of step `step`.
pub fn step_draw(config: &TrainConfig, n_windows: usize, step: usize) -> (Vec<usize>, McMasks) {
    let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(config.seed, step as u64));
    let idx: Vec<usize> = (0..config.batch)
        .map(|_| rng.random_range(0..n_windows))
        .collect();
    let seeds: Vec<u64> = (0..config.batch)
        .map(|i| sample_seed(config.seed ^ 0x5eed_3a5c, (step * config.batch + i) as u64))
        .collect();
    (idx, McMasks::draw(&config.net, &seeds))
}
