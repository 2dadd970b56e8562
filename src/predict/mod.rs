//! Predictors behind one trait: observed motion in, N sampled futures with an
//! optional σ out. Baselines live here; learned predictors (FMP, seq2seq,
//! the MLP) implement the same trait.

pub mod baselines;
pub mod conformal;
pub mod eval;
pub mod fmp;
pub mod input;
pub mod memo;
pub mod mlp;
pub mod model_file;
pub mod oms;
pub mod onnx;
pub mod registry;
pub mod selector;
pub mod seq2seq;
pub mod sigma_cal;
pub mod umd;
pub mod uq_eval;

use nalgebra::Vector3;

use crate::motion::{JointSet, Motion};

pub use baselines::{ConstantVelocity, ZeroVelocity};
pub use registry::predictor_from_spec;
pub use selector::{Selection, Selector};

/// What a caller asks of a predictor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PredictRequest {
    /// Future frames to predict (25 fps).
    pub frames: usize,
    /// Sampled futures wanted; deterministic predictors may return one.
    pub samples: usize,
    /// Seed for every random draw of this prediction (MC-dropout masks).
    pub seed: u64,
}

/// N sampled futures of the observed joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// The sampled futures (their means for a probabilistic predictor), each
    /// `frames × joints`, in the observed motion's frame.
    pub samples: Vec<Motion>,
    /// Per sample, the standard deviation of every coordinate of every joint
    /// and frame (metres, frame-major like [`Motion::positions`]); `None` for
    /// predictors without aleatoric uncertainty.
    pub sigma: Option<Vec<Vec<Vector3<f64>>>>,
}

impl Prediction {
    /// A deterministic prediction: one future, no σ.
    pub fn deterministic(future: Motion) -> Self {
        Prediction {
            samples: vec![future],
            sigma: None,
        }
    }

    /// Number of sampled futures.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The prediction from its frame `lag` on (the first `lag` frames of
    /// every sample and σ dropped): a forecast made from an observation
    /// `lag` frames old, re-indexed from now.
    pub fn advance(&self, lag: usize) -> Prediction {
        if lag == 0 {
            return self.clone();
        }
        let cut = |m: &Motion| {
            let skip = (lag * m.joints()).min(m.positions().len());
            Motion::new(m.joints(), m.positions()[skip..].to_vec())
        };
        Prediction {
            samples: self.samples.iter().map(cut).collect(),
            sigma: self.sigma.as_ref().map(|all| {
                all.iter()
                    .zip(&self.samples)
                    .map(|(s, m)| s[(lag * m.joints()).min(s.len())..].to_vec())
                    .collect()
            }),
        }
    }

    /// The two parts of the predictive variance of coordinate `c` of entry
    /// `k` (frame-major, as [`Motion::positions`]) about the mean `mu`:
    /// the mean aleatoric variance (σ² over the samples) and the epistemic
    /// variance of the samples; `None` without σ.
    pub fn variance_parts(&self, k: usize, c: usize, mu: f64) -> Option<(f64, f64)> {
        let sig = self.sigma.as_ref()?;
        let n = self.samples.len().max(1) as f64;
        let aleatoric = sig.iter().map(|s| s[k][c] * s[k][c]).sum::<f64>() / n;
        let epistemic = self
            .samples
            .iter()
            .map(|s| (s.positions()[k][c] - mu).powi(2))
            .sum::<f64>()
            / n;
        Some((aleatoric, epistemic))
    }

    /// The mean of the samples, joint by joint and frame by frame.
    ///
    /// # Panics
    /// If there are no samples or they differ in shape (a predictor bug).
    pub fn sample_mean(&self) -> Motion {
        let first = &self.samples[0];
        let n = self.samples.len() as f64;
        let mut acc = vec![Vector3::zeros(); first.positions().len()];
        for s in &self.samples {
            assert_eq!(s.positions().len(), acc.len(), "samples differ in shape");
            for (a, p) in acc.iter_mut().zip(s.positions()) {
                *a += p;
            }
        }
        Motion::new(first.joints(), acc.into_iter().map(|a| a / n).collect())
    }
}

/// Errors a predictor can raise.
#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    /// The observation does not suit the predictor.
    #[error("{predictor}: {problem}")]
    BadInput {
        /// The predictor's name.
        predictor: String,
        /// What is wrong.
        problem: String,
    },
    /// A model could not be loaded or run.
    #[error("{0}")]
    Model(String),
}

/// A human-motion predictor.
pub trait Predictor: Send + Sync {
    /// Name used in reports (`zero-velocity`, a model's folder name, ...).
    fn name(&self) -> String;

    /// The joint set the predictor works on, or `None` if it takes any.
    fn joint_set(&self) -> Option<JointSet> {
        None
    }

    /// The root convention it was trained in (a learned model), or `None`
    /// for a model-free predictor that works in either.
    fn frame(&self) -> Option<crate::motion::FrameConvention> {
        None
    }

    /// Predicts `request.frames` future frames of the joints in `observed`
    /// (25 fps, the most recent frame last).
    fn predict(
        &self,
        observed: &Motion,
        request: &PredictRequest,
    ) -> Result<Prediction, PredictError>;

    /// Predicts several observations (people), `observed[i]` with
    /// `requests[i]`, batched where the predictor can (a learned model runs
    /// them in one forward pass); one after another by default. Each
    /// prediction is the one [`Predictor::predict`] gives alone, to float
    /// rounding. A request per observation, or an error.
    fn predict_many(
        &self,
        observed: &[Motion],
        requests: &[PredictRequest],
    ) -> Result<Vec<Prediction>, PredictError> {
        if observed.len() != requests.len() {
            return Err(PredictError::BadInput {
                predictor: self.name(),
                problem: format!(
                    "{} observations with {} requests",
                    observed.len(),
                    requests.len()
                ),
            });
        }
        observed
            .iter()
            .zip(requests)
            .map(|(obs, req)| self.predict(obs, req))
            .collect()
    }
}
