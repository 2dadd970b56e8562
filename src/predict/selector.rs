//! The selector stage of the loop: the UMD gate and the OMS pick of one
//! Bayesian prediction, as one plain-data [`Selection`].

use super::oms::{OmsConfig, OmsPick, select};
use super::umd::UmdReduction;
use super::{Prediction, conformal};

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
#[derive(Clone, Debug, PartialEq)]
pub struct Selector {
    /// The calibrated UMD threshold on D(x_p).
    pub umd_threshold: f64,
    /// How D(x_p) is reduced (the calibration's).
    pub umd: UmdReduction,
    /// The OMS parameters (λ, e_max).
    pub oms: OmsConfig,
    /// Conformal factors on σ per predicted frame (from the frame the
    /// prediction is judged from): T* is then the longest run of frames
    /// whose mean conformal radius is below e_max, not λσ_t's.
    pub conformal: Option<std::sync::Arc<[f64]>>,
}

impl Selector {
    /// Gates and picks; `None` for a prediction without σ.
    pub fn select(&self, prediction: &Prediction) -> Option<Selection> {
        let accepted = self.umd.score(prediction) < self.umd_threshold;
        let mut pick = select(prediction, &self.oms)?;
        if let Some(factors) = &self.conformal {
            let sigma = &prediction.sigma.as_ref()?[pick.index];
            let joints = prediction.samples[pick.index].joints();
            let radii = conformal::mean_radii(sigma, joints, factors);
            pick.trustworthy_frames = conformal::trustworthy_length(&radii, self.oms.e_max);
        }
        Some(Selection { accepted, pick })
    }
}
