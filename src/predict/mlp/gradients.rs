//! The MLP's training loss and its gradients by hand: the native forward
//! pass ([`NativeMlp`]) keeping what the backward pass needs, then
//! backpropagation through the heads, the inverse DCT, the blocks (each
//! LayerNorm, mask and temporal map) and the spatial input layer.
//!
//! Why: the FMP's native gradients train it about twice as fast as burn's
//! autodiff on the same CPU (results/PREDICTION.md); the MLP's forward pass
//! was already native. The batch is cut in chunks of [`CHUNK_ROWS`] rows
//! that run in parallel and are summed in order, so the gradients do not
//! depend on the thread count. `tests/it/native_training.rs` checks them
//! against burn's autodiff.

use rayon::prelude::*;

use super::loss::{POSITION_WEIGHT, VELOCITY_WEIGHT};
use super::native::{ForwardCache, NativeMlp};
use crate::predict::fmp::native::linalg::{Operand, matmul_acc};
use crate::predict::fmp::native::train::{CHUNK_ROWS, LayerGrad, TrainBatch};

/// Under the square roots of the L2 terms, as [`super::loss`].
const NORM_EPS: f32 = 1e-12;

/// The gradients of one block.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockGrad {
    /// The temporal map's weight `[L, L]` and bias `[L]`.
    pub temporal: LayerGrad,
    /// The LayerNorm's scale `[D]`.
    pub gamma: Vec<f32>,
    /// The LayerNorm's shift `[D]`.
    pub beta: Vec<f32>,
}

/// The loss of a batch ([`super::training_loss`]) and its gradients, one per
/// parameter of [`super::MlpNet`].
#[derive(Clone, Debug, PartialEq)]
pub struct MlpGradients {
    /// The mean loss.
    pub loss: f64,
    /// The spatial input layer `[C, D]`.
    pub fc_in: LayerGrad,
    /// The blocks, in order.
    pub blocks: Vec<BlockGrad>,
    /// The residual head `[D, C]`.
    pub fc_out: LayerGrad,
    /// The σ head `[D, J]`.
    pub fc_sigma: LayerGrad,
    /// The linear skip `[L, P]`, if the network has one.
    pub skip: Option<LayerGrad>,
}

impl MlpGradients {
    fn zeros(net: &NativeMlp) -> Self {
        MlpGradients {
            loss: 0.0,
            fc_in: LayerGrad::zeros(&net.fc_in),
            blocks: net
                .blocks
                .iter()
                .map(|b| BlockGrad {
                    temporal: LayerGrad::zeros(&b.temporal),
                    gamma: vec![0.0; b.gamma.len()],
                    beta: vec![0.0; b.beta.len()],
                })
                .collect(),
            fc_out: LayerGrad::zeros(&net.fc_out),
            fc_sigma: LayerGrad::zeros(&net.fc_sigma),
            skip: net.skip.as_ref().map(LayerGrad::zeros),
        }
    }

    fn add(&mut self, other: &MlpGradients) {
        self.loss += other.loss;
        self.fc_in.add(&other.fc_in);
        for (a, b) in self.blocks.iter_mut().zip(&other.blocks) {
            a.temporal.add(&b.temporal);
            add_into(&mut a.gamma, &b.gamma);
            add_into(&mut a.beta, &b.beta);
        }
        self.fc_out.add(&other.fc_out);
        self.fc_sigma.add(&other.fc_sigma);
        if let (Some(a), Some(b)) = (self.skip.as_mut(), other.skip.as_ref()) {
            a.add(b);
        }
    }
}

fn add_into(a: &mut [f32], b: &[f32]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

/// The denominators of the loss's three means over the whole batch.
#[derive(Clone, Copy)]
struct Means {
    coords: f64,
    joints: f64,
    velocities: f64,
}

impl NativeMlp {
    /// The training loss of `batch` (every predicted frame) with β-NLL
    /// weight `beta`, and its gradients.
    pub fn gradients(&self, batch: TrainBatch, beta: f64) -> MlpGradients {
        let (c, f) = (self.coords, self.predicted);
        let j = c / 3;
        let rows = batch.rows;
        let means = Means {
            coords: (rows * f * c).max(1) as f64,
            joints: (rows * f * j).max(1) as f64,
            velocities: (rows * f.saturating_sub(1) * j).max(1) as f64,
        };
        let starts: Vec<usize> = (0..rows).step_by(CHUNK_ROWS).collect();
        let parts: Vec<MlpGradients> = starts
            .par_iter()
            .map(|&s| {
                let e = (s + CHUNK_ROWS).min(rows);
                self.chunk_gradients(&batch, s..e, beta, means)
            })
            .collect();
        let mut total = MlpGradients::zeros(self);
        for p in &parts {
            total.add(p);
        }
        total
    }

    fn chunk_gradients(
        &self,
        batch: &TrainBatch,
        range: std::ops::Range<usize>,
        beta: f64,
        means: Means,
    ) -> MlpGradients {
        let (c, d, l, t, f) = (
            self.coords,
            self.hidden,
            self.length,
            self.observed,
            self.predicted,
        );
        let j = c / 3;
        let m = range.len();
        let obs: Vec<&[f32]> = range
            .clone()
            .map(|r| &batch.observed[r * t * c..(r + 1) * t * c])
            .collect();
        let target = &batch.future[range.start * f * c..range.end * f * c];
        let masks = batch.masks.rows(range);
        let mut cache = ForwardCache::default();
        let (mean, sigma) = self.forward_rows(&obs, &masks, f, Some(&mut cache));
        let mut g = MlpGradients::zeros(self);
        let (dmean, dsigma) = loss_gradients(&mean, &sigma, target, (c, f), beta, means, &mut g);
        // Back to the residual [m·C, F] and σ's raw values [m·J, F].
        let mut dres = vec![0.0f32; m * c * f];
        let mut draw = vec![0.0f32; m * j * f];
        for r in 0..m {
            for fr in 0..f {
                let at = (r * f + fr) * c;
                for k in 0..c {
                    dres[(r * c + k) * f + fr] = dmean[at + k] * self.std[k];
                    let ri = (r * j + k / 3) * f + fr;
                    let slope = 1.0 / (1.0 + (-cache.raw_sigma[ri]).exp());
                    draw[ri] += dsigma[at + k] * self.sigma_scale * slope;
                }
            }
        }
        if let (Some(skip), Some(gs)) = (&self.skip, g.skip.as_mut()) {
            skip.backward_params(&cache.x, &dres, m * c, &mut gs.w, &mut gs.b);
        }
        // Through the inverse DCT: [m·C, L] and [m·J, L].
        let inverse = super::dct::inverse_operator(l, f);
        let through_inverse = |dy: &[f32], width: usize| {
            let mut out = vec![0.0f32; m * width * l];
            matmul_acc(
                &mut out,
                Operand::plain(dy, f),
                Operand::transposed(&inverse, f),
                m * width,
                f,
                l,
            );
            out
        };
        let dout = through_inverse(&dres, c);
        let draw_l = through_inverse(&draw, j);
        // The spatial heads.
        let mut dh = vec![0.0f32; m * d * l];
        for r in 0..m {
            let hr = &cache.h_last[r * d * l..(r + 1) * d * l];
            let dhr = &mut dh[r * d * l..(r + 1) * d * l];
            spatial_backward(
                &self.fc_out.w,
                (c, l),
                hr,
                &dout[r * c * l..(r + 1) * c * l],
                &mut g.fc_out,
                dhr,
            );
            spatial_backward(
                &self.fc_sigma.w,
                (j, l),
                hr,
                &draw_l[r * j * l..(r + 1) * j * l],
                &mut g.fc_sigma,
                dhr,
            );
        }
        // The blocks, last first: h_out = h_in + mask ⊙ (γ n + β), n the
        // LayerNorm of y = h_in W + b over the features.
        let stride = self.blocks.len() * d;
        let mut dy = vec![0.0f32; m * d * l];
        for k in (0..self.blocks.len()).rev() {
            let block = &self.blocks[k];
            let (normed, inv) = (&cache.normed[k], &cache.inv_std[k]);
            let gk = &mut g.blocks[k];
            for r in 0..m {
                let mask = self
                    .use_block_masks
                    .then(|| &masks.blocks[r * stride + k * d..r * stride + (k + 1) * d]);
                let base = r * d * l;
                // dn = dh ⊙ mask ⊙ γ, kept in dy for the moment.
                for i in 0..d {
                    let on = mask.map_or(1.0, |mk| mk[i]);
                    for s in 0..l {
                        let at = base + i * l + s;
                        let db = dh[at] * on;
                        gk.gamma[i] += db * normed[at];
                        gk.beta[i] += db;
                        dy[at] = db * block.gamma[i];
                    }
                }
                // LayerNorm backward per time coefficient: dy = inv (dn −
                // mean(dn) − n mean(dn n)) over the features.
                for s in 0..l {
                    let (mut mean_dn, mut mean_dnn) = (0.0f32, 0.0f32);
                    for i in 0..d {
                        let at = base + i * l + s;
                        mean_dn += dy[at];
                        mean_dnn += dy[at] * normed[at];
                    }
                    mean_dn /= d as f32;
                    mean_dnn /= d as f32;
                    let scale = inv[r * l + s];
                    for i in 0..d {
                        let at = base + i * l + s;
                        dy[at] = scale * (dy[at] - mean_dn - normed[at] * mean_dnn);
                    }
                }
            }
            block.temporal.backward_params(
                &cache.block_in[k],
                &dy,
                m * d,
                &mut gk.temporal.w,
                &mut gk.temporal.b,
            );
            // dh (the residual path) += dy Wᵀ.
            block.temporal.backward_input(&dy, m * d, &mut dh);
        }
        // The spatial input layer: h0 [D, L] = W_inᵀ coef + b.
        for r in 0..m {
            let dhr = &dh[r * d * l..(r + 1) * d * l];
            matmul_acc(
                &mut g.fc_in.w,
                Operand::plain(&cache.coef[r * c * l..(r + 1) * c * l], l),
                Operand::transposed(dhr, l),
                c,
                l,
                d,
            );
            for (gb, row) in g.fc_in.b.iter_mut().zip(dhr.chunks(l)) {
                *gb += row.iter().sum::<f32>();
            }
        }
        g
    }
}

/// The backward pass of a spatial layer on features-major data, `out
/// [width, L] = Wᵀ h + b` with `W` `[D, width]`: the weight and bias
/// gradients into `g`, and `W dout` added to `dh` `[D, L]`.
fn spatial_backward(
    w: &[f32],
    (width, l): (usize, usize),
    h: &[f32],
    dout: &[f32],
    g: &mut LayerGrad,
    dh: &mut [f32],
) {
    let d = h.len() / l;
    matmul_acc(
        &mut g.w,
        Operand::plain(h, l),
        Operand::transposed(dout, l),
        d,
        l,
        width,
    );
    for (gb, row) in g.b.iter_mut().zip(dout.chunks(l)) {
        *gb += row.iter().sum::<f32>();
    }
    matmul_acc(
        dh,
        Operand::plain(w, width),
        Operand::plain(dout, l),
        d,
        width,
        l,
    );
}

/// The loss terms of a chunk (added to `g.loss`, as shares of the batch's
/// means) and their gradients with respect to the mean and σ `[m, F, C]`:
/// β-NLL, the joints' position L2 and their frame differences' L2.
fn loss_gradients(
    mean: &[f32],
    sigma: &[f32],
    target: &[f32],
    (c, f): (usize, usize),
    beta: f64,
    means: Means,
    g: &mut MlpGradients,
) -> (Vec<f32>, Vec<f32>) {
    let mut dmean = vec![0.0f32; mean.len()];
    let mut dsigma = vec![0.0f32; mean.len()];
    let mut loss = 0.0f64;
    let n = means.coords as f32;
    for i in 0..mean.len() {
        let (s, diff) = (sigma[i], target[i] - mean[i]);
        let weight = if beta > 0.0 {
            s.powf(2.0 * beta as f32)
        } else {
            1.0
        };
        let var = s * s;
        loss += ((diff * diff / (2.0 * var) + s.ln()) * weight) as f64;
        dmean[i] = -diff / var * weight / n;
        dsigma[i] = (1.0 / s - diff * diff / (var * s)) * weight / n;
    }
    let mut total = loss / means.coords;
    let rows = mean.len() / (f * c);
    let joints = c / 3;
    // Position: mean over joints and frames of ‖x̂ − x‖.
    let mut position = 0.0f64;
    let wp = POSITION_WEIGHT as f32 / means.joints as f32;
    for r in 0..rows {
        for fr in 0..f {
            for jt in 0..joints {
                let at = (r * f + fr) * c + 3 * jt;
                let e: [f32; 3] = std::array::from_fn(|a| mean[at + a] - target[at + a]);
                let norm = (e.iter().map(|v| v * v).sum::<f32>() + NORM_EPS).sqrt();
                position += norm as f64;
                for a in 0..3 {
                    dmean[at + a] += wp * e[a] / norm;
                }
            }
        }
    }
    total += POSITION_WEIGHT * position / means.joints;
    // Velocity: the same of the frame differences.
    if f > 1 {
        let mut velocity = 0.0f64;
        let wv = VELOCITY_WEIGHT as f32 / means.velocities as f32;
        for r in 0..rows {
            for fr in 0..f - 1 {
                for jt in 0..joints {
                    let at = (r * f + fr) * c + 3 * jt;
                    let next = at + c;
                    let e: [f32; 3] = std::array::from_fn(|a| {
                        (mean[next + a] - mean[at + a]) - (target[next + a] - target[at + a])
                    });
                    let norm = (e.iter().map(|v| v * v).sum::<f32>() + NORM_EPS).sqrt();
                    velocity += norm as f64;
                    for a in 0..3 {
                        let gv = wv * e[a] / norm;
                        dmean[next + a] += gv;
                        dmean[at + a] -= gv;
                    }
                }
            }
        }
        total += VELOCITY_WEIGHT * velocity / means.velocities;
    }
    g.loss = total;
    (dmean, dsigma)
}
