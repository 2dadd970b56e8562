//! The MLP's forward pass in plain Rust on `gemm` (through the FMP's native
//! matrix kernel), the same computation as [`super::model::MlpNet::forward`]
//! with the same [`McMasks`]: the runner's hot path. Rows (samples) are
//! independent; with several threads they are split into chunks, each run
//! whole, so a row's result does not depend on its chunk.

use super::dct::{forward_operator, inverse_operator};
use super::model::LAYER_NORM_EPS;
use super::temporal_length;
use crate::predict::fmp::config::NetConfig;
use crate::predict::fmp::fast_math;
use crate::predict::fmp::masks::McMasks;
use crate::predict::fmp::model::NormStats;
use crate::predict::fmp::native::linalg::{Dense, Operand, matmul_acc};

/// Fewest rows worth a chunk of their own on another thread.
const MIN_CHUNK_ROWS: usize = 8;

thread_local! {
    /// This thread's spare work buffers: a forward pass's buffers are a few
    /// hundred kB each, which the allocator maps fresh (and the kernel
    /// zero-fills page by page, one thread at a time) on every call unless
    /// they are kept.
    static SCRATCH: std::cell::RefCell<Vec<Vec<f32>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A buffer of `n` zeros, from this thread's spare buffers where it has one.
fn zeroed(n: usize) -> Vec<f32> {
    let mut v = SCRATCH.with(|s| s.borrow_mut().pop()).unwrap_or_default();
    v.clear();
    v.resize(n, 0.0);
    v
}

/// Keeps `buffers` for this thread's next [`zeroed`].
fn recycle(buffers: impl IntoIterator<Item = Vec<f32>>) {
    SCRATCH.with(|s| s.borrow_mut().extend(buffers));
}

/// One block's weights.
#[derive(Clone, Debug)]
pub(super) struct Block {
    pub(super) temporal: Dense,
    pub(super) gamma: Vec<f32>,
    pub(super) beta: Vec<f32>,
}

/// What a training forward pass keeps for the backward pass
/// ([`super::gradients`]), per chunk of rows.
#[derive(Default)]
pub(super) struct ForwardCache {
    /// The normalised, masked, padded window `[m·C, L]`.
    pub(super) x: Vec<f32>,
    /// Its DCT coefficients `[m·C, L]`.
    pub(super) coef: Vec<f32>,
    /// Each block's input `[m·D, L]`.
    pub(super) block_in: Vec<Vec<f32>>,
    /// Each block's LayerNorm output before scale and shift `[m·D, L]`.
    pub(super) normed: Vec<Vec<f32>>,
    /// Each block's LayerNorm inverse deviation per time coefficient `[m·L]`.
    pub(super) inv_std: Vec<Vec<f32>>,
    /// The last block's output `[m·D, L]`.
    pub(super) h_last: Vec<f32>,
    /// σ's raw values per joint before the softplus `[m·J, F]`.
    pub(super) raw_sigma: Vec<f32>,
}

/// The native MLP.
#[derive(Clone, Debug)]
pub struct NativeMlp {
    pub(super) coords: usize,
    pub(super) hidden: usize,
    pub(super) observed: usize,
    pub(super) predicted: usize,
    pub(super) length: usize,
    mean: Vec<f32>,
    inv_std: Vec<f32>,
    pub(super) std: Vec<f32>,
    pub(super) fc_in: Dense,
    pub(super) blocks: Vec<Block>,
    pub(super) fc_out: Dense,
    pub(super) fc_sigma: Dense,
    pub(super) skip: Option<Dense>,
    dct: Vec<f32>,
    pub(super) sigma_scale: f32,
    sigma_min: f32,
    use_in_masks: bool,
    pub(super) use_block_masks: bool,
}

/// A named weight of an export list ([`super::model::MlpNet::export`]).
fn weight<'a>(
    weights: &'a [(String, Vec<usize>, Vec<f32>)],
    name: &str,
) -> &'a (String, Vec<usize>, Vec<f32>) {
    weights
        .iter()
        .find(|(n, _, _)| n == name)
        .unwrap_or_else(|| panic!("the MLP's export has {name}"))
}

/// The dense layer `name` of an export list.
fn dense(weights: &[(String, Vec<usize>, Vec<f32>)], name: &str) -> Dense {
    let w = weight(weights, &format!("{name}.weight"));
    let b = weight(weights, &format!("{name}.bias"));
    Dense {
        w: w.2.clone(),
        b: b.2.clone(),
        d_in: w.1[0],
        d_out: w.1[1],
    }
}

impl NativeMlp {
    /// Builds the native path from an MLP's exported weights
    /// ([`super::model::MlpNet::export`]), its normalisation and config.
    ///
    /// # Panics
    /// If a weight is missing from the export (a caller bug: the export of
    /// an MLP of `config` has them all).
    pub fn from_export(
        weights: &[(String, Vec<usize>, Vec<f32>)],
        norm: &NormStats,
        config: &NetConfig,
    ) -> Self {
        let c = config.coords();
        let blocks = config.mlp.as_ref().map_or(0, |m| m.blocks);
        let length = temporal_length(config.observed, config.predicted);
        let inv_std: Vec<f32> = norm.std[..c].iter().map(|s| 1.0 / s).collect();
        NativeMlp {
            coords: c,
            hidden: config.hidden,
            observed: config.observed,
            predicted: config.predicted,
            length,
            mean: norm.mean[..c].to_vec(),
            std: inv_std.iter().map(|v| 1.0 / v).collect(),
            inv_std,
            fc_in: dense(weights, "fc_in"),
            blocks: (0..blocks)
                .map(|k| Block {
                    temporal: dense(weights, &format!("blocks.{k}.temporal")),
                    gamma: weight(weights, &format!("blocks.{k}.gamma")).2.clone(),
                    beta: weight(weights, &format!("blocks.{k}.beta")).2.clone(),
                })
                .collect(),
            fc_out: dense(weights, "fc_out"),
            fc_sigma: dense(weights, "fc_sigma"),
            skip: config
                .mlp
                .as_ref()
                .is_some_and(|m| m.linear_skip)
                .then(|| dense(weights, "skip")),
            dct: forward_operator(length),
            sigma_scale: config.sigma_scale as f32,
            sigma_min: config.sigma_min as f32,
            use_in_masks: config.p_input > 0.0,
            use_block_masks: config.p_hidden > 0.0,
        }
    }

    /// Predicts `frames` frames for `masks.batch` rows: each group
    /// `(observation, rows)` (observation `[observed, C]`, working frame)
    /// fills that many consecutive rows. Means and σ `[rows, frames, C]`.
    ///
    /// # Panics
    /// If the groups' rows do not add up to `masks.batch`, an observation
    /// is not `observed` frames, or `frames` exceeds the predicted frames
    /// (caller bugs: inference checks them).
    pub fn forward(
        &self,
        groups: &[(&[f32], usize)],
        masks: &McMasks,
        frames: usize,
    ) -> (Vec<f32>, Vec<f32>) {
        assert_eq!(
            groups.iter().map(|g| g.1).sum::<usize>(),
            masks.batch,
            "rows and masks disagree"
        );
        assert!(
            frames <= self.predicted,
            "the MLP predicts {} frames",
            self.predicted
        );
        let c = self.coords;
        let row_obs: Vec<&[f32]> = groups
            .iter()
            .flat_map(|&(obs, n)| {
                assert_eq!(obs.len(), self.observed * c, "observation length");
                std::iter::repeat_n(obs, n)
            })
            .collect();
        let threads = rayon::current_num_threads();
        let per = row_obs.len().div_ceil(threads.max(1)).max(MIN_CHUNK_ROWS);
        if threads < 2 || row_obs.len() <= per {
            return self.forward_rows(&row_obs, masks, frames, None);
        }
        use rayon::prelude::*;
        let starts: Vec<usize> = (0..row_obs.len()).step_by(per).collect();
        let parts: Vec<(Vec<f32>, Vec<f32>)> = starts
            .par_iter()
            .map(|&s| {
                let e = (s + per).min(row_obs.len());
                self.forward_rows(&row_obs[s..e], &masks.rows(s..e), frames, None)
            })
            .collect();
        let (mut mean, mut sigma) = (Vec::new(), Vec::new());
        for (m, s) in parts {
            mean.extend(m);
            sigma.extend(s);
        }
        (mean, sigma)
    }

    /// The forward pass of rows whose observations are `obs[r]`, under the
    /// masks' rows in order; with `cache`, what the backward pass needs is
    /// kept there (the results are the same either way).
    pub(super) fn forward_rows(
        &self,
        obs: &[&[f32]],
        masks: &McMasks,
        frames: usize,
        mut cache: Option<&mut ForwardCache>,
    ) -> (Vec<f32>, Vec<f32>) {
        let (c, d, l, t) = (self.coords, self.hidden, self.length, self.observed);
        let j = c / 3;
        let m = obs.len();
        let pad = l - t;
        // Normalised, masked, time last and padded at the start: [m·C, L].
        let mut x = zeroed(m * c * l);
        for (r, o) in obs.iter().enumerate() {
            for k in 0..c {
                let keep = if self.use_in_masks {
                    masks.enc_in[r * c + k]
                } else {
                    1.0
                };
                let row = &mut x[(r * c + k) * l..(r * c + k + 1) * l];
                for (s, v) in row.iter_mut().enumerate() {
                    let f = s.saturating_sub(pad);
                    *v = (o[f * c + k] - self.mean[k]) * self.inv_std[k] * keep;
                }
            }
        }
        // The linear skip's normalised residual [m·C, P].
        let skip = self.skip.as_ref().map(|s| {
            let mut out = zeroed(m * c * s.d_out);
            s.forward(&x, m * c, &mut out);
            out
        });
        let mut coef = zeroed(m * c * l);
        matmul_acc(
            &mut coef,
            Operand::plain(&x, l),
            Operand::plain(&self.dct, l),
            m * c,
            l,
            l,
        );
        if let Some(cache) = cache.as_deref_mut() {
            cache.x = x.clone();
            cache.coef = coef.clone();
        }
        // Spatial input layer, features-major: h_r [D, L] = W_inᵀ coef_r + b.
        let mut h = zeroed(m * d * l);
        for r in 0..m {
            let hr = &mut h[r * d * l..(r + 1) * d * l];
            spatial(&self.fc_in, &coef[r * c * l..(r + 1) * c * l], l, hr);
        }
        let mut y = zeroed(m * d * l);
        let stride = self.blocks.len() * d;
        for (k, block) in self.blocks.iter().enumerate() {
            block.temporal.forward(&h, m * d, &mut y);
            let mut kept = cache.as_deref_mut().map(|cache| {
                cache.block_in.push(h.clone());
                (vec![0.0f32; m * d * l], vec![0.0f32; m * l])
            });
            for r in 0..m {
                let mask = self
                    .use_block_masks
                    .then(|| &masks.blocks[r * stride + k * d..r * stride + (k + 1) * d]);
                let (yr, hr) = (
                    &y[r * d * l..(r + 1) * d * l],
                    &mut h[r * d * l..(r + 1) * d * l],
                );
                let keep = kept.as_mut().map(|(n, inv)| {
                    (
                        &mut n[r * d * l..(r + 1) * d * l],
                        &mut inv[r * l..(r + 1) * l],
                    )
                });
                layer_norm_add(yr, hr, (&block.gamma, &block.beta), mask, l, keep);
            }
            if let (Some(cache), Some((n, inv))) = (cache.as_deref_mut(), kept) {
                cache.normed.push(n);
                cache.inv_std.push(inv);
            }
        }
        if let Some(cache) = cache.as_deref_mut() {
            cache.h_last = h.clone();
        }
        let mut out = zeroed(m * c * l);
        let mut raw = zeroed(m * j * l);
        for r in 0..m {
            let hr = &h[r * d * l..(r + 1) * d * l];
            spatial(&self.fc_out, hr, l, &mut out[r * c * l..(r + 1) * c * l]);
            spatial(&self.fc_sigma, hr, l, &mut raw[r * j * l..(r + 1) * j * l]);
        }
        let inverse = inverse_operator(l, frames);
        let mut res = zeroed(m * c * frames);
        matmul_acc(
            &mut res,
            Operand::plain(&out, l),
            Operand::plain(&inverse, frames),
            m * c,
            l,
            frames,
        );
        let mut sig = zeroed(m * j * frames);
        matmul_acc(
            &mut sig,
            Operand::plain(&raw, l),
            Operand::plain(&inverse, frames),
            m * j,
            l,
            frames,
        );
        if let Some(cache) = cache {
            cache.raw_sigma = sig.clone();
        }
        if let Some(skip) = &skip {
            let p = self.predicted;
            for (row, srow) in res.chunks_mut(frames).zip(skip.chunks(p)) {
                for (v, s) in row.iter_mut().zip(srow) {
                    *v += s;
                }
            }
        }
        let mut mean = vec![0.0f32; m * frames * c];
        let mut sigma = vec![0.0f32; m * frames * c];
        for (r, o) in obs.iter().enumerate() {
            let last = &o[(t - 1) * c..t * c];
            for f in 0..frames {
                let at = (r * frames + f) * c;
                for k in 0..c {
                    mean[at + k] = last[k] + res[(r * c + k) * frames + f] * self.std[k];
                    let s = sig[(r * j + k / 3) * frames + f];
                    sigma[at + k] = fast_math::softplus(s) * self.sigma_scale + self.sigma_min;
                }
            }
        }
        recycle([x, coef, h, y, out, raw, res, sig].into_iter().chain(skip));
        (mean, sigma)
    }
}

/// A spatial layer on features-major data: `out [d_out, L] = Wᵀ x + b` for
/// `x` `[d_in, L]` and the layer's `W` `[d_in, d_out]`.
fn spatial(layer: &Dense, x: &[f32], l: usize, out: &mut [f32]) {
    for (row, b) in out.chunks_mut(l).zip(&layer.b) {
        row.fill(*b);
    }
    matmul_acc(
        out,
        Operand::transposed(&layer.w, layer.d_out),
        Operand::plain(x, l),
        layer.d_out,
        layer.d_in,
        l,
    );
}

/// `h += mask ⊙ LN(y)` for one row, `y` and `h` `[D, L]`, the LayerNorm over
/// the `D` features of each time coefficient; with `keep`, the normalised
/// values `[D, L]` and each coefficient's inverse deviation `[L]` go there.
fn layer_norm_add(
    y: &[f32],
    h: &mut [f32],
    (gamma, beta): (&[f32], &[f32]),
    mask: Option<&[f32]>,
    l: usize,
    mut keep: Option<(&mut [f32], &mut [f32])>,
) {
    let d = gamma.len();
    let mut mean = vec![0.0f32; l];
    for row in y.chunks(l) {
        for (a, v) in mean.iter_mut().zip(row) {
            *a += v;
        }
    }
    mean.iter_mut().for_each(|a| *a /= d as f32);
    let mut var = vec![0.0f32; l];
    for row in y.chunks(l) {
        for ((a, v), mu) in var.iter_mut().zip(row).zip(&mean) {
            let z = v - mu;
            *a += z * z;
        }
    }
    let inv: Vec<f32> = var
        .iter()
        .map(|v| 1.0 / (v / d as f32 + LAYER_NORM_EPS).sqrt())
        .collect();
    for (i, (hrow, yrow)) in h.chunks_mut(l).zip(y.chunks(l)).enumerate() {
        let on = mask.map_or(1.0, |m| m[i]);
        for s in 0..l {
            let normed = (yrow[s] - mean[s]) * inv[s];
            if let Some((n, _)) = keep.as_mut() {
                n[i * l + s] = normed;
            }
            hrow[s] += (normed * gamma[i] + beta[i]) * on;
        }
    }
    if let Some((_, kept_inv)) = keep {
        kept_inv.copy_from_slice(&inv);
    }
}
