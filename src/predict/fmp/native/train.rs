//! The FMP's training loss and its gradients by hand: the forward pass of
//! [`super::super::model::FmpNet::forward`] keeping what the backward pass
//! needs, and backpropagation through time over the decoder's feedback
//! (each predicted frame's position, velocity and acceleration are the next
//! input) and the encoder.
//!
//! Why: with burn's autodiff the products took a fifth of a training step;
//! copies and allocation of the per-step tensors, scalar libm
//! nonlinearities and per-operation dispatch took the rest (perf, figures in
//! results/PREDICTION.md). Here the weight gradients of every
//! step are one large product per layer at the end, and the batch is cut in
//! chunks of [`CHUNK_ROWS`] rows that run in parallel; the chunks are fixed
//! and summed in order, so the gradients do not depend on the thread count.
//! A test checks the gradients against burn's autodiff.

use rayon::prelude::*;

use super::NativeNet;
use super::linalg::{Dense, gru_gates_backward};
use crate::predict::fmp::config::ModelKind;
use crate::predict::fmp::fast_math;
use crate::predict::fmp::masks::McMasks;

/// Rows of a chunk: the unit of parallel work (a fixed size, so that
/// results do not depend on the threads).
pub const CHUNK_ROWS: usize = 32;

/// Gradients of one dense layer.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerGrad {
    /// Weight gradient `[d_in, d_out]`.
    pub w: Vec<f32>,
    /// Bias gradient `[d_out]`.
    pub b: Vec<f32>,
}

impl LayerGrad {
    /// Zeros shaped as `d`'s weight and bias.
    pub(crate) fn zeros(d: &Dense) -> Self {
        LayerGrad {
            w: vec![0.0; d.d_in * d.d_out],
            b: vec![0.0; d.d_out],
        }
    }

    /// Adds `other` element by element.
    pub(crate) fn add(&mut self, other: &LayerGrad) {
        for (a, b) in self.w.iter_mut().zip(&other.w) {
            *a += b;
        }
        for (a, b) in self.b.iter_mut().zip(&other.b) {
            *a += b;
        }
    }
}

/// The loss of a batch and its gradients, one [`LayerGrad`] per layer in the
/// order of [`crate::predict::fmp::Net::export`]: encoder input and hidden
/// projections, decoder input and hidden projections, head.
#[derive(Clone, Debug)]
pub struct FmpGradients {
    /// The mean loss (Eq. 3, β-weighted as [`crate::predict::fmp::heteroscedastic_loss`]).
    pub loss: f64,
    /// `[encoder.ih, encoder.hh, decoder.ih, decoder.hh, head]`.
    pub layers: [LayerGrad; 5],
}

/// A training batch in the network's working frame: observed `[rows, T,
/// C]` and future `[rows, F, C]` (C coordinates a frame), with a mask row
/// per window.
#[derive(Clone, Copy, Debug)]
pub struct TrainBatch<'a> {
    /// Windows.
    pub rows: usize,
    /// Observed positions.
    pub observed: &'a [f32],
    /// Future positions (the targets).
    pub future: &'a [f32],
    /// Each window's dropout masks.
    pub masks: &'a McMasks,
}

impl NativeNet {
    /// The FMP's training loss on `batch` and its gradients; `beta` is the
    /// β of the β-NLL weighting (0: Eq. 3).
    ///
    /// # Panics
    /// On a Seq2Seq network, or when the batch's lengths disagree with its
    /// row count (caller bugs).
    pub fn fmp_gradients(&self, batch: TrainBatch, beta: f64) -> FmpGradients {
        assert_eq!(self.kind, ModelKind::Fmp, "native gradients are the FMP's");
        let rows = batch.rows;
        assert_eq!(batch.masks.batch, rows, "a mask row per window");
        assert!(rows > 0, "an empty batch");
        let nc = self.coords();
        let t = batch.observed.len() / (rows * nc);
        let frames = batch.future.len() / (rows * nc);
        assert_eq!(batch.observed.len(), rows * t * nc);
        assert_eq!(batch.future.len(), rows * frames * nc);
        let scale = 1.0 / (rows * frames * nc) as f32;
        let chunk = |start: usize| {
            let end = (start + CHUNK_ROWS).min(rows);
            self.chunk_gradients(
                &batch.observed[start * t * nc..end * t * nc],
                &batch.future[start * frames * nc..end * frames * nc],
                &batch.masks.rows(start..end),
                beta as f32,
                scale,
            )
        };
        let starts: Vec<usize> = (0..rows).step_by(CHUNK_ROWS).collect();
        let parts: Vec<FmpGradients> = if rayon::current_num_threads() < 2 {
            starts.iter().map(|&s| chunk(s)).collect()
        } else {
            starts.par_iter().map(|&s| chunk(s)).collect()
        };
        let mut parts = parts.into_iter();
        let mut total = parts.next().expect("at least one chunk");
        for p in parts {
            total.loss += p.loss;
            for (a, b) in total.layers.iter_mut().zip(&p.layers) {
                a.add(b);
            }
        }
        total
    }

    /// The loss (summed, times `scale`) and gradients of one chunk.
    fn chunk_gradients(
        &self,
        observed: &[f32],
        future: &[f32],
        masks: &McMasks,
        beta: f32,
        scale: f32,
    ) -> FmpGradients {
        let m = masks.batch;
        let hs = self.hidden;
        let g3 = 3 * hs;
        let (nc, nd) = (self.coords(), 3 * self.coords());
        let t = observed.len() / (m * nc);
        let frames = future.len() / (m * nc);
        let steps = t - 2;
        let enc_steps = steps - 1;
        let dec = self.decoder.as_ref().expect("the FMP has a decoder");
        let enc = &self.encoder;
        let obs = |r: usize| &observed[r * t * nc..(r + 1) * t * nc];
        let feats: Vec<Vec<f32>> = (0..m).map(|r| self.dynamics(obs(r))).collect();

        // Forward, keeping each step's state, masked state, recurrent
        // projection and gates.
        let x_enc = self.encoder_inputs(|r| &feats[r][..], masks, enc_steps);
        let mut gi_enc = vec![0.0f32; enc_steps * m * g3];
        enc.ih.forward(&x_enc, enc_steps * m, &mut gi_enc);
        let all_steps = enc_steps + frames;
        let mut h_in = vec![0.0f32; all_steps * m * hs]; // state before each step
        let mut hm_in = vec![0.0f32; all_steps * m * hs]; // its masked copy
        let mut gh_all = vec![0.0f32; all_steps * m * g3];
        let mut gates = vec![0.0f32; all_steps * m * g3];
        let mut h = vec![0.0f32; m * hs];
        let (mut hm, mut gh) = (Vec::new(), Vec::new());
        let enc_h = self.use_h_masks.then_some(&masks.enc_h[..]);
        for s in 0..enc_steps {
            h_in[s * m * hs..(s + 1) * m * hs].copy_from_slice(&h);
            enc.step(
                &gi_enc[s * m * g3..(s + 1) * m * g3],
                &mut h,
                enc_h,
                m,
                &mut hm,
                &mut gh,
                Some(&mut gates[s * m * g3..(s + 1) * m * g3]),
            );
            hm_in[s * m * hs..(s + 1) * m * hs].copy_from_slice(&hm);
            gh_all[s * m * g3..(s + 1) * m * g3].copy_from_slice(&gh);
        }
        let mut d = self.decoder_start(
            obs,
            |r| &feats[r][(steps - 1) * nd..steps * nd],
            masks,
            frames,
        );
        let dec_h = self.use_h_masks.then_some(&masks.dec_h[..]);
        let mut x_dec = vec![0.0f32; frames * m * nd]; // each frame's input
        let mut head_in = vec![0.0f32; frames * m * hs];
        let mut head_out = vec![0.0f32; frames * m * 2 * nc];
        let mut gi = vec![0.0f32; m * g3];
        for k in 0..frames {
            let s = enc_steps + k;
            x_dec[k * m * nd..(k + 1) * m * nd].copy_from_slice(&d.input);
            dec.ih.forward(&d.input, m, &mut gi);
            h_in[s * m * hs..(s + 1) * m * hs].copy_from_slice(&h);
            dec.step(
                &gi,
                &mut h,
                dec_h,
                m,
                &mut hm,
                &mut gh,
                Some(&mut gates[s * m * g3..(s + 1) * m * g3]),
            );
            hm_in[s * m * hs..(s + 1) * m * hs].copy_from_slice(&hm);
            gh_all[s * m * g3..(s + 1) * m * g3].copy_from_slice(&gh);
            let ho = &mut head_in[k * m * hs..(k + 1) * m * hs];
            if self.use_h_masks {
                for ((o, a), b) in ho.iter_mut().zip(&h).zip(&masks.out) {
                    *o = a * b;
                }
            } else {
                ho.copy_from_slice(&h);
            }
            let out = &mut head_out[k * m * 2 * nc..(k + 1) * m * 2 * nc];
            self.head.forward(ho, m, out);
            self.integrate(out, k, &mut d, masks);
        }
        let (mean, sigma) = (&d.mean, &d.sigma);

        // The loss and its gradients with respect to each frame's mean and
        // the head's raw σ output.
        let mut loss = 0.0f64;
        let mut g_mean = vec![0.0f32; m * frames * nc];
        let mut g_raw_sigma = vec![0.0f32; m * frames * nc];
        for r in 0..m {
            for k in 0..frames {
                let base = (r * frames + k) * nc;
                let raw = &head_out[(k * m + r) * 2 * nc + nc..(k * m + r + 1) * 2 * nc];
                for c in 0..nc {
                    let (x, s, y) = (mean[base + c], sigma[base + c], future[base + c]);
                    let w = if beta > 0.0 { s.powf(2.0 * beta) } else { 1.0 };
                    let d = y - x;
                    let var = s * s;
                    loss += ((d * d / (2.0 * var) + s.ln()) * w) as f64;
                    g_mean[base + c] = -d / var * w * scale;
                    let g_s = (-(d * d) / (var * s) + 1.0 / s) * w * scale;
                    // d softplus / dx is the logistic function.
                    g_raw_sigma[base + c] = g_s * self.sigma_scale * fast_math::sigmoid(raw[c]);
                }
            }
        }

        // Backward through the decoder.
        let mut grads = [
            LayerGrad::zeros(&enc.ih),
            LayerGrad::zeros(&enc.hh),
            LayerGrad::zeros(&dec.ih),
            LayerGrad::zeros(&dec.hh),
            LayerGrad::zeros(&self.head),
        ];
        let mut dgi_all = vec![0.0f32; all_steps * m * g3];
        let mut dgh_all = vec![0.0f32; all_steps * m * g3];
        let mut d_out = vec![0.0f32; frames * m * 2 * nc];
        let mut dh = vec![0.0f32; m * hs];
        let mut dtmp = vec![0.0f32; m * hs];
        let mut g_x_next = vec![0.0f32; m * nc];
        let mut g_a_next = vec![0.0f32; m * nc];
        // Residual head: v_{k+1} = v_k + ·, so frame k + 1's velocity gradient
        // flows into frame k's.
        let mut g_v_next = vec![0.0f32; m * nc];
        let v_scale = self.velocity_scale();
        let mut d_input = vec![0.0f32; m * nd]; // gradient of input k + 1
        for k in (0..frames).rev() {
            let s = enc_steps + k;
            for r in 0..m {
                let base = (r * frames + k) * nc;
                let di = &d_input[r * nd..(r + 1) * nd];
                let mask = &masks.dec_in[r * nd..(r + 1) * nd];
                let feature = |i: usize| {
                    let g = di[i] * self.inv_std[i];
                    if self.use_in_masks { g * mask[i] } else { g }
                };
                let o = &mut d_out[(k * m + r) * 2 * nc..(k * m + r + 1) * 2 * nc];
                for c in 0..nc {
                    let gx = g_mean[base + c] + feature(c) + g_x_next[r * nc + c];
                    let ga = feature(2 * nc + c);
                    let mut gv = feature(nc + c) + gx + ga - g_a_next[r * nc + c];
                    if self.residual_velocity {
                        gv += g_v_next[r * nc + c];
                        g_v_next[r * nc + c] = gv;
                    }
                    g_x_next[r * nc + c] = gx;
                    g_a_next[r * nc + c] = ga;
                    o[c] = gv * v_scale[c];
                    o[nc + c] = g_raw_sigma[base + c];
                }
            }
            // Through the head into h, then through the decoder's step.
            dtmp.fill(0.0);
            self.head
                .backward_input(&d_out[k * m * 2 * nc..(k + 1) * m * 2 * nc], m, &mut dtmp);
            add_masked(&mut dh, &dtmp, self.use_h_masks.then_some(&masks.out[..]));
            self.step_backward(
                dec,
                s,
                m,
                &mut dh,
                &mut dtmp,
                dec_h,
                &h_in,
                &gates,
                &gh_all,
                &mut dgi_all,
                &mut dgh_all,
            );
            d_input.fill(0.0);
            if k > 0 {
                dec.ih
                    .backward_input(&dgi_all[s * m * g3..(s + 1) * m * g3], m, &mut d_input);
            }
        }
        for s in (0..enc_steps).rev() {
            self.step_backward(
                enc,
                s,
                m,
                &mut dh,
                &mut dtmp,
                enc_h,
                &h_in,
                &gates,
                &gh_all,
                &mut dgi_all,
                &mut dgh_all,
            );
        }

        // Every step's weight gradients in one product per layer.
        let dec_rows = frames * m;
        let enc_rows = enc_steps * m;
        let (dgi_enc, dgi_dec) = dgi_all.split_at(enc_rows * g3);
        let (dgh_enc, dgh_dec) = dgh_all.split_at(enc_rows * g3);
        let (hm_enc, hm_dec) = hm_in.split_at(enc_rows * hs);
        let [g_eih, g_ehh, g_dih, g_dhh, g_head] = &mut grads;
        enc.ih
            .backward_params(&x_enc, dgi_enc, enc_rows, &mut g_eih.w, &mut g_eih.b);
        enc.hh
            .backward_params(hm_enc, dgh_enc, enc_rows, &mut g_ehh.w, &mut g_ehh.b);
        dec.ih
            .backward_params(&x_dec, dgi_dec, dec_rows, &mut g_dih.w, &mut g_dih.b);
        dec.hh
            .backward_params(hm_dec, dgh_dec, dec_rows, &mut g_dhh.w, &mut g_dhh.b);
        self.head
            .backward_params(&head_in, &d_out, dec_rows, &mut g_head.w, &mut g_head.b);
        FmpGradients {
            loss: loss * scale as f64,
            layers: grads,
        }
    }

    /// The backward pass of step `s` of `cell` for `m` rows: `dh` holds the
    /// gradient of the step's new state and leaves with that of its old
    /// state; the step's projection gradients go to `dgi_all`, `dgh_all`.
    #[allow(clippy::too_many_arguments)]
    fn step_backward(
        &self,
        cell: &super::Cell,
        s: usize,
        m: usize,
        dh: &mut [f32],
        dtmp: &mut [f32],
        mask_h: Option<&[f32]>,
        h_in: &[f32],
        gates: &[f32],
        gh_all: &[f32],
        dgi_all: &mut [f32],
        dgh_all: &mut [f32],
    ) {
        let hs = self.hidden;
        let g3 = 3 * hs;
        let r3 = s * m * g3..(s + 1) * m * g3;
        gru_gates_backward(
            dh,
            &h_in[s * m * hs..(s + 1) * m * hs],
            &gates[r3.clone()],
            &gh_all[r3.clone()],
            &mut dgi_all[r3.clone()],
            &mut dgh_all[r3.clone()],
            hs,
        );
        dtmp.fill(0.0);
        cell.hh.backward_input(&dgh_all[r3], m, dtmp);
        add_masked(dh, dtmp, mask_h);
    }
}

/// `acc += g ⊙ mask` (or `+= g` without a mask).
fn add_masked(acc: &mut [f32], g: &[f32], mask: Option<&[f32]>) {
    match mask {
        Some(mask) => {
            for ((a, g), mk) in acc.iter_mut().zip(g).zip(mask) {
                *a += g * mk;
            }
        }
        None => {
            for (a, g) in acc.iter_mut().zip(g) {
                *a += g;
            }
        }
    }
}
