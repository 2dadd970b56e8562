//! The networks in burn: a GRU cell with per-sample dropout masks, the FMP
//! (encoder GRU over `[x, v, a]`, decoder GRU + linear head giving velocity
//! and σ, residual integration) and the shared pieces the Seq2Seq baseline
//! reuses (normalisation, input building).

use burn::module::Param;
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::activation::{sigmoid, softplus};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::NetConfig;
use super::masks::{MaskTensors, apply};

/// A linear layer initialised from `rng` with `U(-bound, bound)` (weights and
/// bias), so initial weights depend on the seed alone, not on a backend's
/// random generator.
pub fn uniform_linear(
    d_in: usize,
    d_out: usize,
    bound: f64,
    rng: &mut ChaCha8Rng,
    device: &Device,
) -> Linear {
    let mut draw = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|_| rng.random_range(-bound..bound) as f32)
            .collect()
    };
    let w = draw(d_in * d_out);
    let b = draw(d_out);
    Linear {
        weight: Param::from_tensor(Tensor::from_data(TensorData::new(w, [d_in, d_out]), device)),
        bias: Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b, [d_out]),
            device,
        ))),
    }
}

/// A GRU cell in PyTorch's layout: gates `[r | z | n]` along the output of
/// `ih` (input → 3H) and `hh` (hidden → 3H); `n = tanh(W_in x + b_in + r ⊙
/// (W_hn h + b_hn))`, `h' = (1 - z) ⊙ n + z ⊙ h`.
#[derive(Module, Debug)]
pub struct GruCell {
    /// Input projection, `[d_in, 3H]`.
    pub ih: Linear,
    /// Hidden projection, `[H, 3H]`.
    pub hh: Linear,
}

impl GruCell {
    /// A cell with PyTorch's initialisation `U(-1/√H, 1/√H)`.
    pub fn new(d_in: usize, hidden: usize, rng: &mut ChaCha8Rng, device: &Device) -> Self {
        let k = 1.0 / (hidden as f64).sqrt();
        GruCell {
            ih: uniform_linear(d_in, 3 * hidden, k, rng, device),
            hh: uniform_linear(hidden, 3 * hidden, k, rng, device),
        }
    }

    /// Hidden units.
    pub fn hidden(&self) -> usize {
        self.hh.weight.val().dims()[0]
    }

    /// One step from a precomputed input projection `gi = ih(x)` `[B, 3H]`;
    /// `mask_h` multiplies `h` where it enters the recurrent product
    /// (variational RNN dropout); the convex update uses the unmasked `h`.
    pub fn step(&self, gi: Tensor<2>, h: Tensor<2>, mask_h: &Option<Tensor<2>>) -> Tensor<2> {
        let hs = h.dims()[1];
        let gh = self.hh.forward(apply(h.clone(), mask_h));
        let rz = sigmoid(gi.clone().narrow(1, 0, 2 * hs) + gh.clone().narrow(1, 0, 2 * hs));
        let r = rz.clone().narrow(1, 0, hs);
        let z = rz.narrow(1, hs, hs);
        let n = (gi.narrow(1, 2 * hs, hs) + r * gh.narrow(1, 2 * hs, hs)).tanh();
        n.clone() + z * (h - n)
    }
}

/// Per-feature normalisation of the network inputs, from the training data.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NormStats {
    /// Mean of the dynamics features `[x | v | a]` (metres, per frame): 153
    /// for 17 joints, 198 for 22.
    pub mean: Vec<f32>,
    /// Standard deviation of the same features (at least 1e-3).
    pub std: Vec<f32>,
}

impl NormStats {
    /// Identity statistics (mean 0, std 1) of `config`'s dynamics: for tests
    /// and benchmarks.
    pub fn identity(config: &NetConfig) -> Self {
        NormStats {
            mean: vec![0.0; config.dynamics()],
            std: vec![1.0; config.dynamics()],
        }
    }

    /// Coordinates per frame the statistics are for (a third of the
    /// dynamics features).
    pub fn coords(&self) -> usize {
        self.mean.len() / 3
    }

    /// Checks the lengths (`config`'s dynamics) and values (used on metadata
    /// read from disk).
    pub fn validate(&self, config: &NetConfig) -> Result<(), String> {
        let expected = config.dynamics();
        if self.mean.len() != expected || self.std.len() != expected {
            return Err(format!(
                "normalisation has {} means and {} stds; expected {expected} each ({} joints)",
                self.mean.len(),
                self.std.len(),
                config.joint_count()
            ));
        }
        if self.mean.iter().chain(&self.std).any(|v| !v.is_finite())
            || self.std.iter().any(|&s| s <= 0.0)
        {
            return Err("normalisation values must be finite, with positive stds".into());
        }
        Ok(())
    }

    /// The statistics as tensors for a network taking `features` inputs (the
    /// dynamics, or the positions alone).
    pub fn to_tensors(&self, features: usize, device: &Device) -> NormTensors {
        let c = self.coords();
        let row =
            |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [1, v.len()]), device);
        let inv: Vec<f32> = self.std.iter().map(|s| 1.0 / s).collect();
        NormTensors {
            in_mean: row(&self.mean[..features]),
            in_inv_std: row(&inv[..features]),
            v_mean: row(&self.mean[c..2 * c]),
            v_std: row(&self.std[c..2 * c]),
            a_std: row(&self.std[2 * c..3 * c]),
        }
    }
}

/// [`NormStats`] as tensors.
#[derive(Clone, Debug)]
pub struct NormTensors {
    /// Input means `[1, F]`.
    pub in_mean: Tensor<2>,
    /// Inverse input stds `[1, F]`.
    pub in_inv_std: Tensor<2>,
    /// Velocity means `[1, C]` (C coordinates a frame): the head's velocity
    /// output is de-normalised with them.
    pub v_mean: Tensor<2>,
    /// Velocity stds `[1, C]`.
    pub v_std: Tensor<2>,
    /// Acceleration stds `[1, C]`: a residual head's output is
    /// de-normalised with them.
    pub a_std: Tensor<2>,
}

impl NormTensors {
    /// Normalises `[B, F]` features.
    pub fn normalize2(&self, x: Tensor<2>) -> Tensor<2> {
        (x - self.in_mean.clone()) * self.in_inv_std.clone()
    }

    /// Normalises `[B, T, F]` features.
    pub fn normalize3(&self, x: Tensor<3>) -> Tensor<3> {
        (x - self.in_mean.clone().unsqueeze_dim(0)) * self.in_inv_std.clone().unsqueeze_dim(0)
    }
}

/// The dynamics `[x_t, v_t, a_t]` of frames `2..T` of `[B, T, C]` positions
/// (C coordinates a frame): `[B, T-2, 3C]`.
pub fn dynamics(obs: Tensor<3>) -> Tensor<3> {
    let t = obs.dims()[1];
    let v = obs.clone().narrow(1, 1, t - 1) - obs.clone().narrow(1, 0, t - 1);
    let a = v.clone().narrow(1, 1, t - 2) - v.clone().narrow(1, 0, t - 2);
    Tensor::cat(vec![obs.narrow(1, 2, t - 2), v.narrow(1, 1, t - 2), a], 2)
}

/// What a forward pass returns: positions `[B, F, C]` (the means) and, for
/// the FMP, σ `[B, F, C]`.
#[derive(Clone, Debug)]
pub struct NetOutput {
    /// Predicted positions (means), in the working frame, metres.
    pub mean: Tensor<3>,
    /// Predicted standard deviations, metres; `None` for Seq2Seq.
    pub sigma: Option<Tensor<3>>,
}

/// The Bayesian future motion predictor.
#[derive(Module, Debug)]
pub struct FmpNet {
    /// Encoder GRU over the observed dynamics (3C → H).
    pub encoder: GruCell,
    /// Decoder GRU over the predicted dynamics (3C → H), started from the
    /// encoder's last state.
    pub decoder: GruCell,
    /// Linear head H → 2C: velocity (C, normalised) then raw σ (C).
    pub head: Linear,
    /// σ = sigma_min + sigma_scale · softplus(raw).
    #[module(skip)]
    pub sigma_scale: f64,
    /// Smallest σ, metres.
    #[module(skip)]
    pub sigma_min: f64,
    /// Whether the head gives a change of the previous velocity
    /// ([`super::config::VelocityHead::Residual`]).
    #[module(skip)]
    pub residual_velocity: bool,
}

impl FmpNet {
    /// A freshly initialised network; weights depend on `seed` only.
    pub fn new(config: &NetConfig, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let h = config.hidden;
        let (coords, dynamics) = (config.coords(), config.dynamics());
        let encoder = GruCell::new(dynamics, h, &mut rng, device);
        let decoder = GruCell::new(dynamics, h, &mut rng, device);
        // A small head: the first predictions are close to the mean velocity
        // with a moderate σ, which keeps the heteroscedastic loss stable.
        let head = uniform_linear(h, 2 * coords, 0.1 / (h as f64).sqrt(), &mut rng, device);
        FmpNet {
            encoder,
            decoder,
            head,
            sigma_scale: config.sigma_scale,
            sigma_min: config.sigma_min,
            residual_velocity: config.velocity == super::config::VelocityHead::Residual,
        }
    }

    /// Predicts `frames` frames from `obs` `[B, T, C]` (working frame,
    /// metres) under per-row masks. Every row is one sample; repeat an
    /// observation N times to draw N samples in one pass.
    pub fn forward(
        &self,
        obs: Tensor<3>,
        masks: &MaskTensors,
        norm: &NormTensors,
        frames: usize,
    ) -> NetOutput {
        let [b, t, coords] = obs.dims();
        let h_units = self.encoder.hidden();
        let device = obs.device();
        let feats = dynamics(obs.clone()); // frames 2..T
        let steps = t - 2;
        let feats = norm.normalize3(feats);
        // Frames 2..T-1 go through the encoder (one batched input projection);
        // frame T-1 is the decoder's first input, as in Martinez et al.
        let enc_feats = feats.clone().narrow(1, 0, steps - 1);
        let enc_feats = match &masks.enc_in {
            Some(m) => enc_feats * m.clone().unsqueeze_dim(1),
            None => enc_feats,
        };
        let gi_all = self.encoder.ih.forward(enc_feats);
        let mut h = Tensor::<2>::zeros([b, h_units], &device);
        for s in 0..steps - 1 {
            let gi = gi_all.clone().narrow(1, s, 1).reshape([b, 3 * h_units]);
            h = self.encoder.step(gi, h, &masks.enc_h);
        }
        let mut x_prev = obs.clone().narrow(1, t - 1, 1).reshape([b, coords]);
        let mut v_prev = x_prev.clone() - obs.narrow(1, t - 2, 1).reshape([b, coords]);
        let mut input = apply(
            feats.narrow(1, steps - 1, 1).reshape([b, 3 * coords]),
            &masks.dec_in,
        );
        let mut means = Vec::with_capacity(frames);
        let mut sigmas = Vec::with_capacity(frames);
        for _ in 0..frames {
            let gi = self.decoder.ih.forward(input);
            h = self.decoder.step(gi, h, &masks.dec_h);
            let out = self.head.forward(apply(h.clone(), &masks.out));
            let o_v = out.clone().narrow(1, 0, coords);
            let v = if self.residual_velocity {
                o_v * norm.a_std.clone() + v_prev.clone()
            } else {
                o_v * norm.v_std.clone() + norm.v_mean.clone()
            };
            let sigma =
                softplus(out.narrow(1, coords, coords), 1.0) * self.sigma_scale + self.sigma_min;
            let x = x_prev + v.clone();
            let a = v.clone() - v_prev;
            let dynamics = norm.normalize2(Tensor::cat(vec![x.clone(), v.clone(), a], 1));
            input = apply(dynamics, &masks.dec_in);
            means.push(x.clone());
            sigmas.push(sigma);
            x_prev = x;
            v_prev = v;
        }
        NetOutput {
            mean: Tensor::stack(means, 1),
            sigma: Some(Tensor::stack(sigmas, 1)),
        }
    }
}
