//! Inference: a trained model folder as a [`Predictor`]. N samples are drawn
//! in one batched forward pass (the observation repeated N times, one set of
//! MC-dropout masks per row, the same mask code as training); outputs go
//! back from the working frame to the world frame.

use std::path::Path;
use std::time::Instant;

use burn::prelude::*;
use nalgebra::Vector3;

use super::Net;
use super::config::{COORDS, JOINTS, ModelKind};
use super::data::observation_to_local;
use super::masks::McMasks;
use super::model::NormTensors;
use super::native::NativeNet;
use super::training::Backend;
use crate::motion::{JointSet, Motion};
use crate::predict::model_file::{self, ModelFileError, ModelMeta};
use crate::predict::{PredictError, PredictRequest, Prediction, Predictor};

/// Which implementation runs the forward pass at inference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// The hand-written CPU path over the exported weights (default on CPU
    /// backends; equal to burn's forward to float rounding).
    Native,
    /// burn's forward on the model's device (the reference; GPUs).
    Burn,
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "native" => Ok(Engine::Native),
            "burn" => Ok(Engine::Burn),
            other => Err(format!("unknown engine '{other}': expected native or burn")),
        }
    }
}

/// A trained FMP or Seq2Seq model, ready to predict.
#[derive(Debug)]
pub struct LearnedPredictor {
    name: String,
    net: Net,
    meta: ModelMeta,
    device: Device,
    norm: NormTensors,
    backend: Backend,
    native: Option<NativeNet>,
}

/// Timings of one prediction, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PredictTiming {
    /// Frame change, tensor upload and mask draw.
    pub prepare_ms: f64,
    /// The batched forward pass, including reading the result back.
    pub forward_ms: f64,
    /// Back to the world frame and into [`Prediction`].
    pub finish_ms: f64,
}

impl PredictTiming {
    /// The whole prediction.
    pub fn total_ms(&self) -> f64 {
        self.prepare_ms + self.forward_ms + self.finish_ms
    }
}

impl LearnedPredictor {
    /// Loads a model folder onto `backend`.
    pub fn load(folder: &Path, backend: Backend) -> Result<Self, ModelFileError> {
        let device = backend
            .device()
            .map_err(|problem| ModelFileError::Invalid {
                path: folder.to_owned(),
                problem,
            })?;
        let (net, meta) = model_file::load(folder, &device)?;
        let name = folder
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| folder.display().to_string());
        Ok(Self::from_parts(name, net, meta, device, backend))
    }

    /// A predictor from a network and its metadata (e.g. right after training).
    pub fn from_parts(
        name: String,
        net: Net,
        meta: ModelMeta,
        device: Device,
        backend: Backend,
    ) -> Self {
        let net = net.valid().to_device(&device);
        let norm = meta.norm.to_tensors(meta.net.input_features(), &device);
        let engine = std::env::var("SAFEHRI_ENGINE")
            .ok()
            .and_then(|e| e.parse().ok())
            .unwrap_or(Engine::Native);
        let cpu = matches!(backend, Backend::Flex | Backend::Ndarray);
        let native = (cpu && engine == Engine::Native)
            .then(|| NativeNet::from_net(&net, &meta.norm, &meta.net));
        LearnedPredictor {
            name,
            net,
            meta,
            device,
            norm,
            backend,
            native,
        }
    }

    /// The same predictor with another inference engine (`Native` only on CPU backends).
    pub fn with_engine(mut self, engine: Engine) -> Self {
        let cpu = matches!(self.backend, Backend::Flex | Backend::Ndarray);
        self.native = (cpu && engine == Engine::Native)
            .then(|| NativeNet::from_net(&self.net, &self.meta.norm, &self.meta.net));
        self
    }

    /// The engine in use.
    pub fn engine(&self) -> Engine {
        if self.native.is_some() {
            Engine::Native
        } else {
            Engine::Burn
        }
    }

    /// The model's metadata.
    pub fn meta(&self) -> &ModelMeta {
        &self.meta
    }

    /// The same model with its σ as the network gives it (no post-hoc
    /// factor): what `safehri calibrate` fits the factor on.
    pub fn without_sigma_calibration(mut self) -> Self {
        self.meta.sigma_calibration = None;
        self
    }

    /// The network (for exporting weights).
    pub fn net(&self) -> &Net {
        &self.net
    }

    /// The backend it runs on.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// The raw forward pass for `samples` rows of one observation in the
    /// working frame (`[observed, 51]` f32): means and σ `[samples, frames, 51]`
    /// as flat vectors (σ empty for Seq2Seq).
    pub fn forward_local(
        &self,
        local: &[f32],
        frames: usize,
        samples: usize,
        seed: u64,
    ) -> (Vec<f32>, Vec<f32>) {
        let masks = McMasks::for_prediction(&self.meta.net, seed, samples);
        if let Some(native) = &self.native {
            return native.forward(local, &masks, frames);
        }
        self.forward_burn(local, frames, &masks)
    }

    /// burn's forward pass for the rows of `masks` (the reference the native
    /// path is tested against).
    pub fn forward_burn(
        &self,
        local: &[f32],
        frames: usize,
        masks: &McMasks,
    ) -> (Vec<f32>, Vec<f32>) {
        let samples = masks.batch;
        let o = local.len() / COORDS;
        let mut rows = Vec::with_capacity(local.len() * samples);
        for _ in 0..samples {
            rows.extend_from_slice(local);
        }
        let obs = Tensor::<3>::from_data(TensorData::new(rows, [samples, o, COORDS]), &self.device);
        let masks = masks.to_tensors(&self.meta.net, &self.device);
        let out = self.net.forward(obs, &masks, &self.norm, frames);
        let mean = out.mean.into_data().try_to_vec::<f32>().unwrap_or_default();
        let sigma = out
            .sigma
            .map(|s| s.into_data().try_to_vec::<f32>().unwrap_or_default())
            .unwrap_or_default();
        (mean, sigma)
    }

    /// Predicts with timings.
    pub fn predict_timed(
        &self,
        observed: &Motion,
        request: &PredictRequest,
    ) -> Result<(Prediction, PredictTiming), PredictError> {
        let bad = |problem: String| PredictError::BadInput {
            predictor: self.name.clone(),
            problem,
        };
        if observed.joints() != JOINTS {
            return Err(bad(format!(
                "predicts the 17-joint set; got {} joints",
                observed.joints()
            )));
        }
        let o = self.meta.net.observed;
        if observed.frames() < o {
            return Err(bad(format!(
                "needs {o} observed frames, got {}",
                observed.frames()
            )));
        }
        if request.frames == 0 || request.samples == 0 {
            return Err(bad("asked for zero frames or zero samples".into()));
        }
        let t0 = Instant::now();
        let observed = observed.slice(observed.frames() - o..observed.frames());
        let (local, anchor) = observation_to_local(&observed, self.meta.net.yaw_align);
        let samples = if self.meta.net.kind == ModelKind::Seq2Seq {
            1
        } else {
            request.samples
        };
        let t1 = Instant::now();
        let (mean, sigma) = self.forward_local(&local, request.frames, samples, request.seed);
        let t2 = Instant::now();
        let f = request.frames;
        let to_motion = |s: usize| {
            let v = &mean[s * f * COORDS..(s + 1) * f * COORDS];
            Motion::new(
                JOINTS,
                v.chunks(3)
                    .map(|c| anchor.to_world(&Vector3::new(c[0] as f64, c[1] as f64, c[2] as f64)))
                    .collect(),
            )
        };
        let samples_out: Vec<Motion> = (0..samples).map(to_motion).collect();
        let sigma_factor = self
            .meta
            .sigma_calibration
            .as_ref()
            .map_or(1.0, |c| c.scale);
        let sigma_out = (!sigma.is_empty()).then(|| {
            (0..samples)
                .map(|s| {
                    sigma[s * f * COORDS..(s + 1) * f * COORDS]
                        .chunks(3)
                        .map(|c| {
                            anchor.sigma_to_world(&Vector3::new(
                                c[0] as f64,
                                c[1] as f64,
                                c[2] as f64,
                            )) * sigma_factor
                        })
                        .collect()
                })
                .collect()
        });
        let timing = PredictTiming {
            prepare_ms: (t1 - t0).as_secs_f64() * 1e3,
            forward_ms: (t2 - t1).as_secs_f64() * 1e3,
            finish_ms: t2.elapsed().as_secs_f64() * 1e3,
        };
        Ok((
            Prediction {
                samples: samples_out,
                sigma: sigma_out,
            },
            timing,
        ))
    }
}

impl Predictor for LearnedPredictor {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn joint_set(&self) -> Option<JointSet> {
        Some(JointSet::J17)
    }

    fn predict(
        &self,
        observed: &Motion,
        request: &PredictRequest,
    ) -> Result<Prediction, PredictError> {
        self.predict_timed(observed, request).map(|(p, _)| p)
    }
}
