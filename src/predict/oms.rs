//! The optimal motion selector (OMS): picks the sample with the least summed
//! σ (the paper's Eq. 2) and its trustworthy length T*, the largest T with
//! λ σ_t < e_max for every t ≤ T (λ = 1.28, e_max = 0.20 m by default).
//!
//! σ_t is one number per frame: each joint's σ is the norm of its three
//! coordinate σs (the RMS of its Euclidean error under the predicted
//! Gaussian), and σ_t is their mean over joints (default) or their maximum.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::Prediction;
use crate::motion::Motion;

/// How the joints' σ of a frame become σ_t.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SigmaReduction {
    /// Mean over joints (the default).
    Mean,
    /// Maximum over joints (stricter).
    Max,
}

impl std::str::FromStr for SigmaReduction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "mean" => Ok(SigmaReduction::Mean),
            "max" => Ok(SigmaReduction::Max),
            other => Err(format!(
                "unknown σ reduction '{other}': expected mean or max"
            )),
        }
    }
}

/// OMS parameters; stored in a model's metadata.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OmsConfig {
    /// λ (1.28 in the paper).
    pub lambda: f64,
    /// e_max, metres (0.20 in the paper).
    pub e_max: f64,
    /// σ_t reduction over joints.
    pub reduction: SigmaReduction,
}

impl Default for OmsConfig {
    fn default() -> Self {
        OmsConfig {
            lambda: 1.28,
            e_max: 0.20,
            reduction: SigmaReduction::Mean,
        }
    }
}

/// What the OMS chose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct OmsPick {
    /// i*, the selected sample.
    pub index: usize,
    /// T*, its trustworthy length in frames (0..=predicted).
    pub trustworthy_frames: usize,
}

/// σ_t of every frame of one sample's σ (`frames × joints`, frame-major).
pub fn frame_sigmas(sigma: &[Vector3<f64>], joints: usize, reduction: SigmaReduction) -> Vec<f64> {
    sigma
        .chunks(joints)
        .map(|frame| {
            let it = frame.iter().map(|s| s.norm());
            match reduction {
                SigmaReduction::Mean => it.sum::<f64>() / joints as f64,
                SigmaReduction::Max => it.fold(0.0, f64::max),
            }
        })
        .collect()
}

/// T*: the largest T with λ σ_t < e_max for every t ≤ T.
pub fn trustworthy_length(frame_sigmas: &[f64], config: &OmsConfig) -> usize {
    frame_sigmas
        .iter()
        .take_while(|&&s| config.lambda * s < config.e_max)
        .count()
}

/// i* = argmin over samples of the summed σ (ties: the lowest index), with
/// its T*. `None` for a prediction without σ.
pub fn select(prediction: &Prediction, config: &OmsConfig) -> Option<OmsPick> {
    let sigma = prediction.sigma.as_ref()?;
    let joints = prediction.samples.first()?.joints();
    let sums: Vec<f64> = sigma
        .iter()
        .map(|s| s.iter().map(|v| v.x + v.y + v.z).sum())
        .collect();
    let index = sums
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| i)?;
    let t = trustworthy_length(
        &frame_sigmas(&sigma[index], joints, config.reduction),
        config,
    );
    Some(OmsPick {
        index,
        trustworthy_frames: t,
    })
}

/// The real trustworthy length: the largest T with the frame's MPJPE
/// (mean over joints) below `e_max` for every t ≤ T.
pub fn real_trustworthy_length(predicted: &Motion, truth: &Motion, e_max: f64) -> usize {
    (0..predicted.frames().min(truth.frames()))
        .take_while(|&t| predicted.frame_error(t, truth, t) < e_max)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pred(sigmas: &[f64]) -> Prediction {
        // One joint, two frames per sample; sample i has σ = sigmas[i] on x at frame 0
        // and 2σ at frame 1.
        let samples = sigmas
            .iter()
            .map(|_| Motion::new(1, vec![Vector3::zeros(); 2]))
            .collect();
        let sigma = sigmas
            .iter()
            .map(|&s| vec![Vector3::new(s, 0.0, 0.0), Vector3::new(2.0 * s, 0.0, 0.0)])
            .collect();
        Prediction {
            samples,
            sigma: Some(sigma),
        }
    }

    #[test]
    fn selects_the_least_sigma_and_its_length() {
        let cfg = OmsConfig::default();
        let s = select(&pred(&[0.3, 0.1, 0.2]), &cfg).unwrap();
        assert_eq!(s.index, 1);
        // 1.28 * 0.1 = 0.128 < 0.2, 1.28 * 0.2 = 0.256 >= 0.2: one frame.
        assert_eq!(s.trustworthy_frames, 1);
        assert_eq!(
            trustworthy_length(&[0.01, 0.5, 0.01], &cfg),
            1,
            "stops at the first failing frame"
        );
        assert!(
            select(
                &Prediction::deterministic(Motion::new(1, vec![Vector3::zeros()])),
                &cfg
            )
            .is_none()
        );
    }

    #[test]
    fn max_reduction_is_stricter() {
        let sig = vec![Vector3::new(0.01, 0.0, 0.0), Vector3::new(0.3, 0.0, 0.0)];
        let mean = frame_sigmas(&sig, 2, SigmaReduction::Mean);
        let max = frame_sigmas(&sig, 2, SigmaReduction::Max);
        assert!((mean[0] - 0.155).abs() < 1e-12 && (max[0] - 0.3).abs() < 1e-12);
    }
}
