//! The selector stage of the loop: the UMD gate and the OMS pick of one
//! Bayesian prediction, as one plain-data [`Selection`].

use super::Prediction;
use super::oms::{OmsConfig, OmsPick, select};
use super::umd::UmdReduction;

/// What the selector decided about one prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Selection {
    /// Whether the UMD accepted the observation (D(x_p) below the
    /// calibrated threshold).
    pub accepted: bool,
    /// The OMS pick: i* and its trustworthy length T*.
    pub pick: OmsPick,
}

/// The UMD threshold and the OMS parameters of one model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Selector {
    /// The calibrated UMD threshold on D(x_p).
    pub umd_threshold: f64,
    /// How D(x_p) is reduced (the calibration's).
    pub umd: UmdReduction,
    /// The OMS parameters (λ, e_max).
    pub oms: OmsConfig,
}

impl Selector {
    /// Gates and picks; `None` for a prediction without σ.
    pub fn select(&self, prediction: &Prediction) -> Option<Selection> {
        let accepted = self.umd.score(prediction) < self.umd_threshold;
        let pick = select(prediction, &self.oms)?;
        Some(Selection { accepted, pick })
    }
}
