//! A second Bayesian predictor beside the FMP, built on what makes siMLPe
//! strong (Guo et al., "Back to MLP: A Simple Baseline for Human Motion
//! Prediction", WACV 2023): the observed window goes through a DCT over
//! time, an MLP of blocks that mix the time (DCT) axis with one linear map
//! each and normalise over the spatial axis (LayerNorm, residual), spatial
//! linear layers in and out, and an inverse DCT; the output is a residual on
//! the last observed frame, and the output layer starts at zero, so the
//! untrained model is zero velocity. It predicts all its frames at once.
//!
//! Bayesian as the FMP is: MC dropout with per-sample Bernoulli masks drawn
//! by the FMP's code and seeding rules ([`crate::predict::fmp::masks`]: a
//! whole-joint mask on the input, one hidden mask per block), and a σ head
//! (per joint and frame, `sigma_min + sigma_scale · softplus(raw)`), trained
//! with the FMP's Gaussian NLL (β-weighted) plus siMLPe's position and
//! velocity terms ([`loss`]).
//!
//! It shares the FMP's observation window, working frame (anchored at the
//! last observed root, yaw-aligned), normalisation statistics (the position
//! part), training data, loop, model files and inference; only the network
//! ([`model`]), its loss, the DCT ([`dct`]) and its native forward pass
//! ([`native`]) and its gradients ([`gradients`]) are its own.

pub mod dct;
pub mod gradients;
pub mod loss;
pub mod model;
pub mod native;

use serde::{Deserialize, Serialize};

pub use loss::training_loss;
pub use model::MlpNet;
pub use native::NativeMlp;

/// The MLP's default dropout probability, of the input joints and of each
/// block's features alike: low, because the masks act on every one of many
/// residual blocks (the FMP's 0.5 acts on two GRUs).
pub const DEFAULT_DROPOUT: f64 = 0.1;

/// Default number of blocks (siMLPe uses 48 at 66 features; 16 train on a
/// CPU within the project's budget).
pub const DEFAULT_BLOCKS: usize = 16;

/// The MLP's own settings, stored in `model.json` under `net.mlp`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Blocks (temporal linear map + spatial LayerNorm, residual).
    pub blocks: usize,
    /// A linear map from the observed window's time axis straight to the
    /// predicted frames' residual, per coordinate, zero at initialisation
    /// (not in siMLPe): a path on which constant velocity, or any linear
    /// extrapolation, is one matrix, which the blocks' LayerNorm (scale-free
    /// over the features) does not offer. Files without the field read as
    /// off.
    #[serde(default)]
    pub linear_skip: bool,
    /// Where the linear skip starts: `None`, at zero (the untrained model is
    /// zero velocity); `Some(τ)`, at damped constant velocity with a time
    /// constant of τ frames (frame `k` ahead moves by `τ (1 − e^(−k/τ))`
    /// times the last observed frame difference), so the untrained model is
    /// that extrapolation and training corrects it. Only the initial weights
    /// depend on it; recorded for provenance. Needs `linear_skip`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip_cv_tau_frames: Option<f64>,
}

impl Default for MlpConfig {
    fn default() -> Self {
        MlpConfig {
            blocks: DEFAULT_BLOCKS,
            linear_skip: false,
            skip_cv_tau_frames: None,
        }
    }
}

impl MlpConfig {
    /// Checks the values (used on metadata read from disk and on CLI input).
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=256).contains(&self.blocks) {
            return Err(format!("mlp.blocks = {} is outside 1..=256", self.blocks));
        }
        if let Some(tau) = self.skip_cv_tau_frames {
            if !(tau.is_finite() && tau > 0.0) {
                return Err(format!(
                    "mlp.skip_cv_tau_frames = {tau} must be finite and > 0"
                ));
            }
            if !self.linear_skip {
                return Err("mlp.skip_cv_tau_frames needs mlp.linear_skip".into());
            }
        }
        Ok(())
    }
}

/// Damped constant velocity's gain for each of `predicted` frames ahead:
/// frame `k` (1-based) moves by `τ (1 − e^(−k/τ))` last-frame differences
/// (`τ` in frames; `τ → ∞` is constant velocity).
pub fn damped_cv_gains(predicted: usize, tau_frames: f64) -> Vec<f64> {
    (1..=predicted)
        .map(|k| tau_frames * (1.0 - (-(k as f64) / tau_frames).exp()))
        .collect()
}

/// The temporal length the MLP works on: the observed window, padded at its
/// start (the first observed frame repeated) to the predicted length when
/// that is longer, so that the inverse DCT has a coefficient for every
/// predicted frame.
pub fn temporal_length(observed: usize, predicted: usize) -> usize {
    observed.max(predicted)
}
