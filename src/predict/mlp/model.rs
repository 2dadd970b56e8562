//! The MLP in burn. Shapes keep time last (`[B, features, L]`) through the
//! blocks, as siMLPe's `b d n` layout: a block's temporal map is then a
//! plain linear layer and its LayerNorm a reduction over the feature axis.
//!
//! The forward pass, for an observation `[B, T, C]` in the working frame:
//! normalise the positions with the position part of the FMP's statistics,
//! apply the whole-joint input mask, pad the window at its start to `L`
//! frames ([`super::temporal_length`]), DCT over time, spatial linear
//! `C → D`, the blocks (`h ← h + m_k ⊙ LN_D(W_k h + b_k)`, `W_k` over the
//! `L` time coefficients, `m_k` block `k`'s mask), spatial linear heads
//! `D → C` (residual) and `D → J` (raw σ), inverse DCT to the predicted
//! frames (plus, with [`super::MlpConfig::linear_skip`], a linear map of the
//! padded window's time axis to the frames), then `x̂ = x_last + residual ·
//! std_x` and `σ = sigma_min + sigma_scale · softplus(raw)` (each joint's σ
//! on its three coordinates).

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::softplus;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dct::{forward_operator, inverse_operator};
use super::{damped_cv_gains, temporal_length};
use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::masks::MaskTensors;
use crate::predict::fmp::model::{NetOutput, NormTensors, uniform_linear};

/// The LayerNorm's ε (siMLPe's).
pub const LAYER_NORM_EPS: f32 = 1e-5;

/// siMLPe's gain of the Xavier-uniform initialisation of the temporal maps:
/// tiny, so that every block starts close to the identity.
const TEMPORAL_GAIN: f64 = 1e-8;

/// A linear layer with the given weights `[d_in, d_out]` and bias `[d_out]`.
fn linear_from(w: Vec<f32>, b: Vec<f32>, d_in: usize, d_out: usize, device: &Device) -> Linear {
    Linear {
        weight: Param::from_tensor(Tensor::from_data(TensorData::new(w, [d_in, d_out]), device)),
        bias: Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b, [d_out]),
            device,
        ))),
    }
}

/// One block: a linear map over the time axis, LayerNorm over the features,
/// added to its input.
#[derive(Module, Debug)]
pub struct MlpBlock {
    /// The temporal map `[L, L]` (time coefficients in, out).
    pub temporal: Linear,
    /// LayerNorm scale `[D]`.
    pub gamma: Param<Tensor<1>>,
    /// LayerNorm shift `[D]`.
    pub beta: Param<Tensor<1>>,
}

impl MlpBlock {
    /// A block for `length` time coefficients and `hidden` features:
    /// siMLPe's initialisation (temporal weights Xavier-uniform with a tiny
    /// gain, zero bias; LayerNorm scale 1 and shift 0).
    fn new(length: usize, hidden: usize, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let bound = TEMPORAL_GAIN * (6.0 / (2 * length) as f64).sqrt();
        let w = (0..length * length)
            .map(|_| rng.random_range(-bound..bound) as f32)
            .collect();
        let temporal = linear_from(w, vec![0.0; length], length, length, device);
        let row = |v: f32| {
            Param::from_tensor(Tensor::from_data(
                TensorData::new(vec![v; hidden], [hidden]),
                device,
            ))
        };
        MlpBlock {
            temporal,
            gamma: row(1.0),
            beta: row(0.0),
        }
    }

    /// `h + mask ⊙ LN(temporal(h))` for `h` `[B, D, L]` and `mask` `[B, D]`.
    fn forward(&self, h: Tensor<3>, mask: Option<Tensor<2>>) -> Tensor<3> {
        let d = h.dims()[1];
        let y = self.temporal.forward(h.clone());
        let mean = y.clone().mean_dim(1);
        let centred = y - mean;
        let var = (centred.clone() * centred.clone()).mean_dim(1);
        let normed = centred / (var + LAYER_NORM_EPS).sqrt();
        let gamma = self.gamma.val().reshape([1, d, 1]);
        let beta = self.beta.val().reshape([1, d, 1]);
        let branch = normed * gamma + beta;
        match mask {
            Some(m) => h + branch * m.unsqueeze_dim(2),
            None => h + branch,
        }
    }
}

/// The Bayesian MLP (module docs).
#[derive(Module, Debug)]
pub struct MlpNet {
    /// Spatial input layer `C → D` (on the DCT coefficients).
    pub fc_in: Linear,
    /// The blocks.
    pub blocks: Vec<MlpBlock>,
    /// Spatial output layer `D → C`: the residual's DCT coefficients
    /// (normalised by the position std); zero at initialisation.
    pub fc_out: Linear,
    /// Spatial σ head `D → J`: raw σ's DCT coefficients per joint; zero at
    /// initialisation.
    pub fc_sigma: Linear,
    /// The optional linear skip `L → P` over time (the padded, normalised
    /// window to the predicted frames' normalised residual, the same map for
    /// every coordinate); zero at initialisation.
    pub skip: Option<Linear>,
    /// Observed frames the network takes.
    #[module(skip)]
    pub observed: usize,
    /// Frames it predicts.
    #[module(skip)]
    pub predicted: usize,
    /// σ = sigma_min + sigma_scale · softplus(raw).
    #[module(skip)]
    pub sigma_scale: f64,
    /// Smallest σ, metres.
    #[module(skip)]
    pub sigma_min: f64,
}

impl MlpNet {
    /// A freshly initialised network; weights depend on `seed` only.
    ///
    /// # Panics
    /// If `config` has no `mlp` settings (a caller bug: [`NetConfig::new`]
    /// and [`NetConfig::validate`] see to them).
    pub fn new(config: &NetConfig, seed: u64, device: &Device) -> Self {
        let mlp = config.mlp.as_ref().expect("an MLP config has mlp settings");
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (c, d, j) = (config.coords(), config.hidden, config.joint_count());
        let l = temporal_length(config.observed, config.predicted);
        let fc_in = uniform_linear(c, d, 1.0 / (c as f64).sqrt(), &mut rng, device);
        let blocks = (0..mlp.blocks)
            .map(|_| MlpBlock::new(l, d, &mut rng, device))
            .collect();
        MlpNet {
            fc_in,
            blocks,
            fc_out: linear_from(vec![0.0; d * c], vec![0.0; c], d, c, device),
            fc_sigma: linear_from(vec![0.0; d * j], vec![0.0; j], d, j, device),
            skip: mlp.linear_skip.then(|| {
                let p = config.predicted;
                let mut w = vec![0.0; l * p];
                if let Some(tau) = mlp.skip_cv_tau_frames {
                    // Weights [L, P]: the last two padded frames' difference,
                    // scaled per predicted frame. The normalisation's mean
                    // cancels in a difference and its std in the residual's
                    // scaling, so this is damped constant velocity in metres.
                    for (k, g) in damped_cv_gains(p, tau).into_iter().enumerate() {
                        w[(l - 1) * p + k] = g as f32;
                        w[(l - 2) * p + k] = -g as f32;
                    }
                }
                linear_from(w, vec![0.0; p], l, p, device)
            }),
            observed: config.observed,
            predicted: config.predicted,
            sigma_scale: config.sigma_scale,
            sigma_min: config.sigma_min,
        }
    }

    /// Predicts `frames` frames (at most the configured `predicted`; fewer
    /// are the first of them) from `obs` `[B, T, C]` (working frame, metres,
    /// `T` = the configured `observed`) under per-row masks.
    ///
    /// # Panics
    /// If `frames` exceeds the predicted frames or `T` is not the observed
    /// frames (caller bugs: inference checks both).
    pub fn forward(
        &self,
        obs: Tensor<3>,
        masks: &MaskTensors,
        norm: &NormTensors,
        frames: usize,
    ) -> NetOutput {
        let [b, t, c] = obs.dims();
        assert!(
            frames <= self.predicted,
            "the MLP predicts {} frames",
            self.predicted
        );
        assert_eq!(t, self.observed, "the MLP takes {} frames", self.observed);
        let device = obs.device();
        let l = temporal_length(self.observed, self.predicted);
        let j = c / 3;
        let d = self.fc_in.weight.val().dims()[1];
        let last = obs.clone().narrow(1, t - 1, 1); // [B, 1, C]
        let x = norm.normalize3(obs);
        let x = match &masks.enc_in {
            Some(m) => x * m.clone().unsqueeze_dim(1),
            None => x,
        };
        // Time last, padded at the start with the first frame.
        let x = x.swap_dims(1, 2); // [B, C, T]
        let x = if l > t {
            let first = x.clone().narrow(2, 0, 1).repeat_dim(2, l - t);
            Tensor::cat(vec![first, x], 2)
        } else {
            x
        };
        let op = |v: Vec<f32>, rows: usize, cols: usize| {
            Tensor::<2>::from_data(TensorData::new(v, [rows, cols]), &device)
        };
        let skip = self.skip.as_ref().map(|s| {
            s.forward(x.clone().reshape([b * c, l]))
                .narrow(1, 0, frames)
                .reshape([b, c, frames])
                .swap_dims(1, 2)
        });
        let coef = x
            .reshape([b * c, l])
            .matmul(op(forward_operator(l), l, l))
            .reshape([b, c, l]);
        // Spatial input layer on [B, L, C], then features-major.
        let mut h = self.fc_in.forward(coef.swap_dims(1, 2)).swap_dims(1, 2); // [B, D, L]
        for (k, block) in self.blocks.iter().enumerate() {
            let mask = masks.blocks.as_ref().map(|m| m.clone().narrow(1, k * d, d));
            h = block.forward(h, mask);
        }
        let h = h.swap_dims(1, 2); // [B, L, D]
        let inverse = op(inverse_operator(l, frames), l, frames);
        let to_frames = |y: Tensor<3>, width: usize| {
            y.swap_dims(1, 2)
                .reshape([b * width, l])
                .matmul(inverse.clone())
                .reshape([b, width, frames])
                .swap_dims(1, 2)
        };
        let mut residual = to_frames(self.fc_out.forward(h.clone()), c); // [B, F, C]
        if let Some(s) = skip {
            residual = residual + s;
        }
        let x_std = norm.in_inv_std.clone().recip().unsqueeze_dim(0); // [1, 1, C]
        let mean = last + residual * x_std;
        let raw = to_frames(self.fc_sigma.forward(h), j); // [B, F, J]
        let raw = raw
            .reshape([b, frames, j, 1])
            .repeat_dim(3, 3)
            .reshape([b, frames, c]);
        let sigma = softplus(raw, 1.0) * self.sigma_scale + self.sigma_min;
        NetOutput {
            mean,
            sigma: Some(sigma),
        }
    }
}

/// One exported weight: its name, shape and values.
fn entry<const D: usize>(name: String, t: Tensor<D>) -> (String, Vec<usize>, Vec<f32>) {
    let dims = t.dims().to_vec();
    (
        name,
        dims,
        t.into_data().try_to_vec::<f32>().unwrap_or_default(),
    )
}

/// Every weight of `net` as `(name, shape, values)`, in a fixed order:
/// `fc_in`, `blocks.{k}.temporal` / `.gamma` / `.beta`, `fc_out`,
/// `fc_sigma`, `skip` when there is one (linear layers as `.weight` `[d_in, d_out]` and `.bias`).
pub fn export(net: &MlpNet) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let mut out = Vec::new();
    let lin = |name: &str, l: &Linear, out: &mut Vec<_>| {
        out.push(entry(format!("{name}.weight"), l.weight.val()));
        if let Some(b) = &l.bias {
            out.push(entry(format!("{name}.bias"), b.val()));
        }
    };
    lin("fc_in", &net.fc_in, &mut out);
    for (k, b) in net.blocks.iter().enumerate() {
        lin(&format!("blocks.{k}.temporal"), &b.temporal, &mut out);
        out.push(entry(format!("blocks.{k}.gamma"), b.gamma.val()));
        out.push(entry(format!("blocks.{k}.beta"), b.beta.val()));
    }
    lin("fc_out", &net.fc_out, &mut out);
    lin("fc_sigma", &net.fc_sigma, &mut out);
    if let Some(s) = &net.skip {
        lin("skip", s, &mut out);
    }
    out
}
