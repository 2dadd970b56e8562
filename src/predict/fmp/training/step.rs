//! One optimiser step: the batch as tensors, the optimiser, the draw of
//! step `k`'s windows and masks (a function of `(seed, k)` only), and the
//! forward/backward pass.

use burn::grad_clipping::GradientClippingConfig;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::Backend;
use super::TrainConfig;
use crate::predict::fmp::config::ModelKind;
use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::data::Batch;
use crate::predict::fmp::masks::{McMasks, sample_seed};
use crate::predict::fmp::model::NormStats;
use crate::predict::fmp::native::NativeNet;
use crate::predict::fmp::native::train::{LayerGrad, TrainBatch};
use crate::predict::fmp::{Net, loss};

/// Which code computes a training step's gradients.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainEngine {
    /// The native pass for the FMP and the MLP on a CPU backend, burn
    /// otherwise.
    Auto,
    /// The hand-written forward and backward pass
    /// ([`crate::predict::fmp::native::train`],
    /// [`crate::predict::mlp::gradients`]): the FMP and the MLP on a CPU
    /// backend.
    Native,
    /// burn's autodiff (the reference; every network and backend).
    Burn,
}

impl std::str::FromStr for TrainEngine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(TrainEngine::Auto),
            "native" => Ok(TrainEngine::Native),
            "burn" => Ok(TrainEngine::Burn),
            other => Err(format!(
                "unknown training engine '{other}': expected auto, native or burn"
            )),
        }
    }
}

impl std::fmt::Display for TrainEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            TrainEngine::Auto => "auto",
            TrainEngine::Native => "native",
            TrainEngine::Burn => "burn",
        })
    }
}

impl TrainEngine {
    /// The engine that trains `kind` on `backend`: `Auto` resolved, and an
    /// error for a native request it cannot serve.
    pub fn resolve(self, kind: ModelKind, backend: Backend) -> Result<TrainEngine, String> {
        let cpu = matches!(backend, Backend::Flex | Backend::Ndarray);
        let native = matches!(kind, ModelKind::Fmp | ModelKind::Mlp);
        match self {
            TrainEngine::Auto if native && cpu => Ok(TrainEngine::Native),
            TrainEngine::Auto => Ok(TrainEngine::Burn),
            TrainEngine::Native if !native => Err(format!(
                "the native training engine has the FMP's and the MLP's gradients, not {kind}'s: use --engine burn"
            )),
            TrainEngine::Native if !cpu => Err(format!(
                "the native training engine runs on the CPU, not on backend {backend}: use --engine burn"
            )),
            other => Ok(other),
        }
    }
}

/// Builds tensors for a batch: observed `[B, O, C]` and future `[B, P, C]`.
pub fn batch_tensors(b: &Batch, config: &NetConfig, device: &Device) -> (Tensor<3>, Tensor<3>) {
    let obs = Tensor::<3>::from_data(
        TensorData::new(
            b.observed.clone(),
            [b.size, config.observed, config.coords()],
        ),
        device,
    );
    let fut = Tensor::<3>::from_data(
        TensorData::new(
            b.future.clone(),
            [b.size, config.predicted, config.coords()],
        ),
        device,
    );
    (obs, fut)
}

/// One optimiser step on `net` with gradients from `engine` (resolved: see
/// [`TrainEngine::resolve`]); returns the updated network and the loss.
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
    engine: TrainEngine,
) -> (Net, f64) {
    if engine == TrainEngine::Native
        && let Net::Fmp(n) = &net
    {
        let (g, value) = native_gradients(&net, n, b, masks, norm, config, beta_nll, device);
        let Net::Fmp(n) = net else {
            unreachable!("an FMP, matched above")
        };
        return (Net::Fmp(optim.step(lr, n, g)), value);
    }
    if engine == TrainEngine::Native
        && let Net::Mlp(n) = &net
    {
        let (g, value) = native_mlp_gradients(&net, n, b, masks, norm, config, beta_nll, device);
        let Net::Mlp(n) = net else {
            unreachable!("an MLP, matched above")
        };
        return (Net::Mlp(optim.step(lr, n, g)), value);
    }
    let (obs, fut) = batch_tensors(b, config, device);
    let mt = masks.to_tensors(config, device);
    let nt = norm.to_tensors(config.input_features(), device);
    let out = net.forward(obs, &mt, &nt, config.predicted);
    let l = match &net {
        Net::Mlp(_) => crate::predict::mlp::training_loss(out, fut, beta_nll),
        _ => loss(out, fut, beta_nll),
    };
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
        Net::Mlp(n) => {
            let g = GradientsParams::from_grads(grads, &n);
            Net::Mlp(optim.step(lr, n, g))
        }
    };
    (net, value)
}

/// The native pass's gradients of an FMP step, as burn's optimiser takes
/// them (on the device without autodiff), and the loss.
#[allow(clippy::too_many_arguments)]
fn native_gradients(
    net: &Net,
    n: &crate::predict::fmp::model::FmpNet,
    b: &Batch,
    masks: &McMasks,
    norm: &NormStats,
    config: &NetConfig,
    beta_nll: f64,
    device: &Device,
) -> (GradientsParams, f64) {
    let native = NativeNet::from_net(net, norm, config);
    let g = native.fmp_gradients(train_batch(b, masks), beta_nll);
    let inner = device.clone().inner();
    let mut params = GradientsParams::new();
    let layers = [
        &n.encoder.ih,
        &n.encoder.hh,
        &n.decoder.ih,
        &n.decoder.hh,
        &n.head,
    ];
    for (layer, grad) in layers.into_iter().zip(g.layers) {
        register_linear(&mut params, layer, grad, &inner);
    }
    (params, g.loss)
}

/// The native pass's gradients of an MLP step, as burn's optimiser takes
/// them, and the loss.
#[allow(clippy::too_many_arguments)]
fn native_mlp_gradients(
    net: &Net,
    n: &crate::predict::mlp::MlpNet,
    b: &Batch,
    masks: &McMasks,
    norm: &NormStats,
    config: &NetConfig,
    beta_nll: f64,
    device: &Device,
) -> (GradientsParams, f64) {
    let native = crate::predict::mlp::NativeMlp::from_export(&net.export(), norm, config);
    let g = native.gradients(train_batch(b, masks), beta_nll);
    let inner = device.clone().inner();
    let mut params = GradientsParams::new();
    register_linear(&mut params, &n.fc_in, g.fc_in, &inner);
    register_linear(&mut params, &n.fc_out, g.fc_out, &inner);
    register_linear(&mut params, &n.fc_sigma, g.fc_sigma, &inner);
    if let (Some(s), Some(gs)) = (&n.skip, g.skip) {
        register_linear(&mut params, s, gs, &inner);
    }
    for (block, gb) in n.blocks.iter().zip(g.blocks) {
        register_linear(&mut params, &block.temporal, gb.temporal, &inner);
        for (param, grad) in [(&block.gamma, gb.gamma), (&block.beta, gb.beta)] {
            let d = grad.len();
            params.register(
                param.id,
                Tensor::<1>::from_data(TensorData::new(grad, [d]), &inner),
            );
        }
    }
    (params, g.loss)
}

/// A batch as the native passes take it.
fn train_batch<'a>(b: &'a Batch, masks: &'a McMasks) -> TrainBatch<'a> {
    TrainBatch {
        rows: b.size,
        observed: &b.observed,
        future: &b.future,
        masks,
    }
}

/// Registers a linear layer's weight and bias gradients for burn's
/// optimiser.
fn register_linear(
    params: &mut GradientsParams,
    layer: &burn::nn::Linear,
    grad: LayerGrad,
    inner: &burn::tensor::Device,
) {
    let [d_in, d_out] = layer.weight.val().dims();
    params.register(
        layer.weight.id,
        Tensor::<2>::from_data(TensorData::new(grad.w, [d_in, d_out]), inner),
    );
    if let Some(bias) = &layer.bias {
        params.register(
            bias.id,
            Tensor::<1>::from_data(TensorData::new(grad.b, [d_out]), inner),
        );
    }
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
