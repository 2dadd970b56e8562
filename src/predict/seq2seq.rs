//! The Seq2Seq baseline of Martinez et al. 2017 ("residual supervision"):
//! one GRU cell shared by the encoder and the decoder, a linear output added
//! to the previous pose (x_t = x_{t-1} + W h_t), the decoder fed its own
//! predictions, deterministic, trained with MSE on positions. It works in the
//! same anchored frame and with the same normalisation as the FMP, so the two
//! are compared on equal terms; model files, training and inference are
//! shared with the FMP (`predict::fmp`).

use burn::nn::Linear;
use burn::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::model::{GruCell, NetOutput, NormTensors, uniform_linear};

/// Martinez et al.'s residual GRU seq2seq.
#[derive(Module, Debug)]
pub struct Seq2SeqNet {
    /// The GRU cell (C normalised positions → H, C coordinates a frame),
    /// shared by encoder and decoder.
    pub cell: GruCell,
    /// Linear output H → C: the normalised velocity added to the last pose.
    pub head: Linear,
}

impl Seq2SeqNet {
    /// A freshly initialised network; weights depend on `seed` only.
    pub fn new(config: &NetConfig, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let h = config.hidden;
        let c = config.coords();
        let cell = GruCell::new(c, h, &mut rng, device);
        let head = uniform_linear(h, c, 0.1 / (h as f64).sqrt(), &mut rng, device);
        Seq2SeqNet { cell, head }
    }

    /// Predicts `frames` frames from `obs` `[B, T, C]` (working frame, metres).
    pub fn forward(&self, obs: Tensor<3>, norm: &NormTensors, frames: usize) -> NetOutput {
        let [b, t, c] = obs.dims();
        let hs = self.cell.hidden();
        let device = obs.device();
        let x = norm.normalize3(obs.clone());
        let gi_all = self.cell.ih.forward(x.clone().narrow(1, 0, t - 1));
        let mut h = Tensor::<2>::zeros([b, hs], &device);
        for s in 0..t - 1 {
            let gi = gi_all.clone().narrow(1, s, 1).reshape([b, 3 * hs]);
            h = self.cell.step(gi, h, &None);
        }
        let mut x_prev = obs.narrow(1, t - 1, 1).reshape([b, c]);
        let mut input = x.narrow(1, t - 1, 1).reshape([b, c]);
        let mut means = Vec::with_capacity(frames);
        for _ in 0..frames {
            let gi = self.cell.ih.forward(input);
            h = self.cell.step(gi, h, &None);
            let v = self.head.forward(h.clone()) * norm.v_std.clone() + norm.v_mean.clone();
            let xn = x_prev + v;
            input = norm.normalize2(xn.clone());
            means.push(xn.clone());
            x_prev = xn;
        }
        NetOutput {
            mean: Tensor::stack(means, 1),
            sigma: None,
        }
    }
}
