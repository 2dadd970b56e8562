//! A hand-written CPU inference path over the exported weights: the same
//! computation as the burn forward ([`super::model::FmpNet::forward`],
//! [`crate::predict::seq2seq::Seq2SeqNet::forward`]) with the same
//! [`McMasks`], on `gemm` (the matrix kernel burn's flex backend uses).
//!
//! Why: an N = 64 prediction is ~100 small steps of a few matrix products
//! each; burn's per-operation dispatch on CPU costs about as much as the
//! arithmetic at the shipped size. This path does the arithmetic in place, with
//! one batched input projection for the encoder. Its outputs equal burn's to
//! float rounding (a test checks 1e-4 m); burn stays the reference and the
//! path for training and GPUs.

use super::Net;
use super::config::{COORDS, DYNAMICS, ModelKind, NetConfig};
use super::fast_math;
use super::masks::McMasks;
use super::model::NormStats;

/// A dense layer `y = x W + b`, `W` row-major `[d_in, d_out]`.
#[derive(Clone, Debug)]
struct Dense {
    w: Vec<f32>,
    b: Vec<f32>,
    d_in: usize,
    d_out: usize,
}

/// Products with more multiply-adds than this run on the rayon pool.
const PARALLEL_MULTIPLY_ADDS: usize = 16_000_000;
/// GRU gate updates over more values than this (samples × hidden) run on it.
const PARALLEL_GATE_VALUES: usize = 32_768;

impl Dense {
    /// `out[m, d_out] = x[m, d_in] W + b`.
    fn forward(&self, x: &[f32], m: usize, out: &mut [f32]) {
        debug_assert_eq!(x.len(), m * self.d_in);
        debug_assert_eq!(out.len(), m * self.d_out);
        for row in out.chunks_mut(self.d_out) {
            row.copy_from_slice(&self.b);
        }
        let threads = rayon::current_num_threads();
        // Forking costs more than it saves on small products: at the shipped
        // size (64 × 96 × 288, 1.8 M multiply-adds) two threads were 1.5 times
        // slower than one (`safehri bench predict`, 57 vs 37 ms).
        let par = if threads > 1 && m * self.d_in * self.d_out > PARALLEL_MULTIPLY_ADDS {
            gemm::Parallelism::Rayon(threads)
        } else {
            gemm::Parallelism::None
        };
        // SAFETY: the slices hold m×d_in, d_in×d_out and m×d_out f32 values
        // in row-major order (column stride 1, row stride = width), as the
        // strides passed say; `out` does not alias `x` or `self.w`.
        unsafe {
            gemm::gemm(
                m,
                self.d_out,
                self.d_in,
                out.as_mut_ptr(),
                1,
                self.d_out as isize,
                true,
                x.as_ptr(),
                1,
                self.d_in as isize,
                self.w.as_ptr(),
                1,
                self.d_out as isize,
                1.0f32,
                1.0f32,
                false,
                false,
                false,
                par,
            );
        }
    }
}

/// A GRU cell in the layout of [`super::model::GruCell`].
#[derive(Clone, Debug)]
struct Cell {
    ih: Dense,
    hh: Dense,
}

/// The GRU update of one row: `h ← n + z (h − n)` from the input and
/// recurrent projections `gi`, `gh` (`[3H]` each: reset, update, new).
#[inline(always)]
fn gru_gates_row(h: &mut [f32], gi: &[f32], gh: &[f32]) {
    let hs = h.len();
    let (gi_r, rest) = gi.split_at(hs);
    let (gi_z, gi_n) = rest.split_at(hs);
    let (gh_r, rest) = gh.split_at(hs);
    let (gh_z, gh_n) = rest.split_at(hs);
    for k in 0..hs {
        let rg = fast_math::sigmoid(gi_r[k] + gh_r[k]);
        let z = fast_math::sigmoid(gi_z[k] + gh_z[k]);
        let n = fast_math::tanh(gi_n[k] + rg * gh_n[k]);
        h[k] = n + z * (h[k] - n);
    }
}

/// The same loop compiled for AVX2 (8 lanes instead of SSE2's 4).
///
/// # Safety
/// The CPU must support AVX2 (checked by the caller).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gru_gates_row_avx2(h: &mut [f32], gi: &[f32], gh: &[f32]) {
    gru_gates_row(h, gi, gh)
}

/// [`gru_gates_row`] on the widest vectors the CPU has; the results are the
/// same either way (element-wise arithmetic, no fused multiply-add).
fn gru_gates(h: &mut [f32], gi: &[f32], gh: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present.
        return unsafe { gru_gates_row_avx2(h, gi, gh) };
    }
    gru_gates_row(h, gi, gh)
}

impl Cell {
    /// One step for `m` rows: `gi` = input projection `[m, 3H]`, `h` updated
    /// in place; `mask_h` multiplies `h` in the recurrent product.
    fn step(
        &self,
        gi: &[f32],
        h: &mut [f32],
        mask_h: Option<&[f32]>,
        m: usize,
        hm: &mut Vec<f32>,
        gh: &mut Vec<f32>,
    ) {
        let hs = self.hh.d_in;
        hm.clear();
        match mask_h {
            Some(mask) => hm.extend(h.iter().zip(mask).map(|(a, b)| a * b)),
            None => hm.extend_from_slice(h),
        }
        gh.resize(m * 3 * hs, 0.0);
        self.hh.forward(hm, m, gh);
        let gate = |((h, gi), gh): ((&mut [f32], &[f32]), &[f32])| gru_gates(h, gi, gh);
        let h = &mut h[..m * hs];
        if m * hs > PARALLEL_GATE_VALUES && rayon::current_num_threads() > 1 {
            use rayon::prelude::*;
            h.par_chunks_mut(hs)
                .zip(gi.par_chunks(3 * hs))
                .zip(gh.par_chunks(3 * hs))
                .for_each(gate);
        } else {
            h.chunks_mut(hs)
                .zip(gi.chunks(3 * hs))
                .zip(gh.chunks(3 * hs))
                .for_each(gate);
        }
    }
}

/// The native network: FMP or Seq2Seq.
#[derive(Clone, Debug)]
pub struct NativeNet {
    kind: ModelKind,
    hidden: usize,
    encoder: Cell,
    decoder: Option<Cell>,
    head: Dense,
    mean: Vec<f32>,
    inv_std: Vec<f32>,
    v_mean: Vec<f32>,
    v_std: Vec<f32>,
    sigma_scale: f32,
    sigma_min: f32,
    use_in_masks: bool,
    use_h_masks: bool,
}

impl NativeNet {
    /// Builds the native path from a burn network's weights.
    pub fn from_net(net: &Net, norm: &NormStats, config: &NetConfig) -> Self {
        let weights = net.export();
        let get = |name: &str| -> Dense {
            let w = weights
                .iter()
                .find(|(n, _, _)| n == &format!("{name}.weight"))
                .expect("exported weight");
            let b = weights
                .iter()
                .find(|(n, _, _)| n == &format!("{name}.bias"))
                .expect("exported bias");
            Dense {
                w: w.2.clone(),
                b: b.2.clone(),
                d_in: w.1[0],
                d_out: w.1[1],
            }
        };
        let (encoder, decoder) = match config.kind {
            ModelKind::Fmp => (
                Cell {
                    ih: get("encoder.ih"),
                    hh: get("encoder.hh"),
                },
                Some(Cell {
                    ih: get("decoder.ih"),
                    hh: get("decoder.hh"),
                }),
            ),
            ModelKind::Seq2Seq => (
                Cell {
                    ih: get("cell.ih"),
                    hh: get("cell.hh"),
                },
                None,
            ),
        };
        let features = config.input_features();
        NativeNet {
            kind: config.kind,
            hidden: encoder.hh.d_in,
            encoder,
            decoder,
            head: get("head"),
            mean: norm.mean[..features].to_vec(),
            inv_std: norm.std[..features].iter().map(|s| 1.0 / s).collect(),
            v_mean: norm.mean[COORDS..2 * COORDS].to_vec(),
            v_std: norm.std[COORDS..2 * COORDS].to_vec(),
            sigma_scale: config.sigma_scale as f32,
            sigma_min: config.sigma_min as f32,
            use_in_masks: config.kind == ModelKind::Fmp && config.p_input > 0.0,
            use_h_masks: config.kind == ModelKind::Fmp && config.p_hidden > 0.0,
        }
    }

    fn normalize(&self, x: &mut [f32]) {
        let f = self.mean.len();
        for row in x.chunks_mut(f) {
            for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.inv_std) {
                *v = (*v - m) * s;
            }
        }
    }

    /// Predicts `frames` frames for `masks.batch` rows: each group
    /// `(observation, rows)` of `groups` (observation `[T, 51]`, working
    /// frame; every group the same `T`) fills that many consecutive rows: a
    /// group per person, each person's rows computed as they would be alone.
    /// Means and σ `[rows, frames, 51]` (σ empty for Seq2Seq).
    ///
    /// # Panics
    /// If the groups' rows do not add up to `masks.batch` (a caller bug).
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
        match self.kind {
            ModelKind::Fmp => {
                if let [(obs, _)] = groups {
                    return self.forward_fmp(obs, masks, frames);
                }
                // Several people: one pass per person, the people spread over
                // the threads (the coarse grain where forking pays: a pass is
                // tens of milliseconds). One pass over everyone's rows was
                // measured slower on one thread (4 people: 4.26 against 3.98
                // times one person's; its buffers outgrow the cache) and
                // leaves the second core idle (its products are below the
                // parallel threshold).
                use rayon::prelude::*;
                let mut starts = Vec::with_capacity(groups.len());
                let mut row = 0;
                for g in groups {
                    starts.push(row);
                    row += g.1;
                }
                let person = |(&(obs, n), &start): (&(&[f32], usize), &usize)| {
                    self.forward_fmp(obs, &masks.rows(start..start + n), frames)
                };
                // On one thread, in the calling thread: handing the passes to
                // rayon's single worker was measured 10-15% slower.
                let outputs: Vec<(Vec<f32>, Vec<f32>)> = if rayon::current_num_threads() < 2 {
                    groups.iter().zip(&starts).map(person).collect()
                } else {
                    groups.par_iter().zip(&starts).map(person).collect()
                };
                let (mut mean, mut sigma) = (Vec::new(), Vec::new());
                for (m, s) in outputs {
                    mean.extend(m);
                    sigma.extend(s);
                }
                (mean, sigma)
            }
            ModelKind::Seq2Seq => {
                let mut mean = Vec::with_capacity(masks.batch * frames * COORDS);
                for &(obs, rows) in groups {
                    let one = self.forward_s2s(obs, frames);
                    for _ in 0..rows {
                        mean.extend_from_slice(&one);
                    }
                }
                (mean, Vec::new())
            }
        }
    }

    /// The normalised dynamics (position, velocity, acceleration) of frames
    /// 2..T of one observation, `[T - 2, 153]`.
    fn dynamics(&self, obs: &[f32]) -> Vec<f32> {
        let t = obs.len() / COORDS;
        let mut feats = vec![0.0f32; (t - 2) * DYNAMICS];
        for s in 0..t - 2 {
            let f = s + 2;
            let row = &mut feats[s * DYNAMICS..(s + 1) * DYNAMICS];
            for k in 0..COORDS {
                let x = obs[f * COORDS + k];
                let v = x - obs[(f - 1) * COORDS + k];
                let vp = obs[(f - 1) * COORDS + k] - obs[(f - 2) * COORDS + k];
                row[k] = x;
                row[COORDS + k] = v;
                row[2 * COORDS + k] = v - vp;
            }
        }
        self.normalize(&mut feats);
        feats
    }

    /// The FMP for `masks.batch` rows of one observation `obs` (`[T, 51]`).
    fn forward_fmp(&self, obs: &[f32], masks: &McMasks, frames: usize) -> (Vec<f32>, Vec<f32>) {
        let t = obs.len() / COORDS;
        let m = masks.batch;
        let hs = self.hidden;
        let dec = self.decoder.as_ref().expect("the FMP has a decoder");
        // Dynamics of frames 2..T, shared by every row.
        let feats = self.dynamics(obs);
        let steps = t - 2;
        let enc_steps = steps - 1;
        // Encoder input projection of every row and step at once: rows are
        // step-major inside a sample ([sample][step][153]).
        let mut x_all = Vec::with_capacity(m * enc_steps * DYNAMICS);
        for r in 0..m {
            let mask = &masks.enc_in[r * DYNAMICS..(r + 1) * DYNAMICS];
            for s in 0..enc_steps {
                let f = &feats[s * DYNAMICS..(s + 1) * DYNAMICS];
                if self.use_in_masks {
                    x_all.extend(f.iter().zip(mask).map(|(a, b)| a * b));
                } else {
                    x_all.extend_from_slice(f);
                }
            }
        }
        let mut gi_all = vec![0.0f32; m * enc_steps * 3 * hs];
        self.encoder.ih.forward(&x_all, m * enc_steps, &mut gi_all);
        let mut h = vec![0.0f32; m * hs];
        let (mut hm, mut gh) = (Vec::new(), Vec::new());
        let mut gi = vec![0.0f32; m * 3 * hs];
        let enc_h = self.use_h_masks.then_some(&masks.enc_h[..]);
        for s in 0..enc_steps {
            for r in 0..m {
                let src = &gi_all[(r * enc_steps + s) * 3 * hs..(r * enc_steps + s + 1) * 3 * hs];
                gi[r * 3 * hs..(r + 1) * 3 * hs].copy_from_slice(src);
            }
            self.encoder.step(&gi, &mut h, enc_h, m, &mut hm, &mut gh);
        }
        // Decoder.
        let mut x_prev: Vec<f32> = Vec::with_capacity(m * COORDS);
        let mut v_prev: Vec<f32> = Vec::with_capacity(m * COORDS);
        let mut input: Vec<f32> = Vec::with_capacity(m * DYNAMICS);
        let first = &feats[(steps - 1) * DYNAMICS..steps * DYNAMICS];
        for r in 0..m {
            x_prev.extend_from_slice(&obs[(t - 1) * COORDS..t * COORDS]);
            v_prev
                .extend((0..COORDS).map(|k| obs[(t - 1) * COORDS + k] - obs[(t - 2) * COORDS + k]));
            if self.use_in_masks {
                input.extend(
                    first
                        .iter()
                        .zip(&masks.dec_in[r * DYNAMICS..(r + 1) * DYNAMICS])
                        .map(|(a, b)| a * b),
                );
            } else {
                input.extend_from_slice(first);
            }
        }
        let dec_h = self.use_h_masks.then_some(&masks.dec_h[..]);
        let mut mean = vec![0.0f32; m * frames * COORDS];
        let mut sigma = vec![0.0f32; m * frames * COORDS];
        let mut out = vec![0.0f32; m * 2 * COORDS];
        let mut hmo = vec![0.0f32; m * hs];
        for k in 0..frames {
            dec.ih.forward(&input, m, &mut gi);
            dec.step(&gi, &mut h, dec_h, m, &mut hm, &mut gh);
            if self.use_h_masks {
                for ((o, a), b) in hmo.iter_mut().zip(&h).zip(&masks.out) {
                    *o = a * b;
                }
            } else {
                hmo.copy_from_slice(&h);
            }
            self.head.forward(&hmo, m, &mut out);
            for r in 0..m {
                let o = &out[r * 2 * COORDS..(r + 1) * 2 * COORDS];
                let inp = &mut input[r * DYNAMICS..(r + 1) * DYNAMICS];
                let base = (r * frames + k) * COORDS;
                for c in 0..COORDS {
                    let v = o[c] * self.v_std[c] + self.v_mean[c];
                    let s = fast_math::softplus(o[COORDS + c]) * self.sigma_scale + self.sigma_min;
                    let x = x_prev[r * COORDS + c] + v;
                    let a = v - v_prev[r * COORDS + c];
                    mean[base + c] = x;
                    sigma[base + c] = s;
                    x_prev[r * COORDS + c] = x;
                    v_prev[r * COORDS + c] = v;
                    inp[c] = x;
                    inp[COORDS + c] = v;
                    inp[2 * COORDS + c] = a;
                }
                self.normalize(inp);
                if self.use_in_masks {
                    for (v, mk) in inp
                        .iter_mut()
                        .zip(&masks.dec_in[r * DYNAMICS..(r + 1) * DYNAMICS])
                    {
                        *v *= mk;
                    }
                }
            }
        }
        (mean, sigma)
    }

    /// Seq2Seq has no masks: every row of an observation is the same, so
    /// one row is computed (`[frames, 51]`).
    fn forward_s2s(&self, obs: &[f32], frames: usize) -> Vec<f32> {
        let t = obs.len() / COORDS;
        let hs = self.hidden;
        let mut x = obs.to_vec();
        self.normalize(&mut x);
        let mut gi_all = vec![0.0f32; (t - 1) * 3 * hs];
        self.encoder
            .ih
            .forward(&x[..(t - 1) * COORDS], t - 1, &mut gi_all);
        let mut h = vec![0.0f32; hs];
        let (mut hm, mut gh) = (Vec::new(), Vec::new());
        for s in 0..t - 1 {
            self.encoder.step(
                &gi_all[s * 3 * hs..(s + 1) * 3 * hs],
                &mut h,
                None,
                1,
                &mut hm,
                &mut gh,
            );
        }
        let mut x_prev = obs[(t - 1) * COORDS..].to_vec();
        let mut input = x[(t - 1) * COORDS..].to_vec();
        let mut gi = vec![0.0f32; 3 * hs];
        let mut out = vec![0.0f32; COORDS];
        let mut one = Vec::with_capacity(frames * COORDS);
        for _ in 0..frames {
            self.encoder.ih.forward(&input, 1, &mut gi);
            self.encoder.step(&gi, &mut h, None, 1, &mut hm, &mut gh);
            self.head.forward(&h, 1, &mut out);
            for c in 0..COORDS {
                x_prev[c] += out[c] * self.v_std[c] + self.v_mean[c];
            }
            one.extend_from_slice(&x_prev);
            input.copy_from_slice(&x_prev);
            self.normalize(&mut input);
        }
        one
    }
}
