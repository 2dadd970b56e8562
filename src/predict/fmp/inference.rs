//! Inference: a trained model folder as a [`Predictor`]. N samples are drawn
//! in one batched forward pass (the observation repeated N times, one set of
//! MC-dropout masks per row, the same mask code as training); outputs go
//! back from the working frame to the world frame. An ONNX file in the
//! predictor contract takes the same path with tract as its forward pass.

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
use crate::predict::onnx::{self, OnnxNet};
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
    /// tract, for an ONNX file (not selectable for a model folder).
    Onnx,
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

/// A trained FMP or Seq2Seq model, or an ONNX file in the predictor
/// contract ([`crate::predict::onnx`]), ready to predict.
#[derive(Debug)]
pub struct LearnedPredictor {
    name: String,
    meta: ModelMeta,
    backend: Backend,
    network: Network,
}

/// What runs the forward pass.
#[allow(clippy::large_enum_variant)] // one value per model; boxing buys nothing
#[derive(Debug)]
enum Network {
    /// A model folder's burn network, with the native CPU path when in use.
    Burn {
        net: Net,
        device: Device,
        norm: NormTensors,
        native: Option<NativeNet>,
    },
    /// An ONNX file, run by tract.
    Onnx(OnnxNet),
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
    /// Loads a model folder onto `backend`, or an `.onnx` file (run by
    /// tract on the CPU whatever the backend).
    pub fn load(path: &Path, backend: Backend) -> Result<Self, ModelFileError> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        if onnx::is_onnx(path) {
            let (net, bytes, fnv) = OnnxNet::load(path)?;
            let meta = net.meta(bytes, &fnv)?;
            return Ok(LearnedPredictor {
                name,
                meta,
                backend,
                network: Network::Onnx(net),
            });
        }
        let device = backend
            .device()
            .map_err(|problem| ModelFileError::Invalid {
                path: path.to_owned(),
                problem,
            })?;
        let (net, meta) = model_file::load(path, &device)?;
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
        LearnedPredictor {
            name,
            meta,
            backend,
            network: Network::Burn {
                net,
                device,
                norm,
                native: None,
            },
        }
        .with_engine(engine)
    }

    /// The same predictor with another inference engine (`Native` only on
    /// CPU backends; an ONNX file keeps tract).
    pub fn with_engine(mut self, engine: Engine) -> Self {
        let cpu = matches!(self.backend, Backend::Flex | Backend::Ndarray);
        if let Network::Burn { net, native, .. } = &mut self.network {
            *native = (cpu && engine == Engine::Native)
                .then(|| NativeNet::from_net(net, &self.meta.norm, &self.meta.net));
        }
        self
    }

    /// The engine in use.
    pub fn engine(&self) -> Engine {
        match &self.network {
            Network::Burn {
                native: Some(_), ..
            } => Engine::Native,
            Network::Burn { .. } => Engine::Burn,
            Network::Onnx(_) => Engine::Onnx,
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

    /// The burn network (for exporting weights); `None` for an ONNX file.
    pub fn net(&self) -> Option<&Net> {
        match &self.network {
            Network::Burn { net, .. } => Some(net),
            Network::Onnx(_) => None,
        }
    }

    /// The ONNX network; `None` for a model folder.
    pub fn onnx(&self) -> Option<&OnnxNet> {
        match &self.network {
            Network::Onnx(n) => Some(n),
            Network::Burn { .. } => None,
        }
    }

    /// The backend it runs on.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// Whether it draws several samples (MC dropout): a model folder's FMP,
    /// or an ONNX file with dropout-mask inputs.
    pub fn is_stochastic(&self) -> bool {
        match &self.network {
            Network::Burn { .. } => self.meta.net.kind == ModelKind::Fmp,
            Network::Onnx(n) => !n.contract().masks.is_empty(),
        }
    }

    /// The raw forward pass for `samples` rows of one observation in the
    /// working frame (`[observed, 51]` f32): means and σ `[samples, frames, 51]`
    /// as flat vectors (σ empty without one).
    pub fn forward_local(
        &self,
        local: &[f32],
        frames: usize,
        samples: usize,
        seed: u64,
    ) -> Result<(Vec<f32>, Vec<f32>), PredictError> {
        match &self.network {
            Network::Onnx(n) => n.forward(local, &n.draw_masks(seed, samples), samples, frames),
            Network::Burn { native, .. } => {
                let masks = McMasks::for_prediction(&self.meta.net, seed, samples);
                Ok(match native {
                    Some(native) => native.forward(local, &masks, frames),
                    None => self.forward_burn(local, frames, &masks),
                })
            }
        }
    }

    /// burn's forward pass for the rows of `masks` (the reference the native
    /// path is tested against).
    ///
    /// # Panics
    /// On an ONNX predictor (it has no burn network).
    pub fn forward_burn(
        &self,
        local: &[f32],
        frames: usize,
        masks: &McMasks,
    ) -> (Vec<f32>, Vec<f32>) {
        let Network::Burn {
            net, device, norm, ..
        } = &self.network
        else {
            panic!("forward_burn on an ONNX predictor");
        };
        let samples = masks.batch;
        let o = local.len() / COORDS;
        let mut rows = Vec::with_capacity(local.len() * samples);
        for _ in 0..samples {
            rows.extend_from_slice(local);
        }
        let obs = Tensor::<3>::from_data(TensorData::new(rows, [samples, o, COORDS]), device);
        let masks = masks.to_tensors(&self.meta.net, device);
        let out = net.forward(obs, &masks, norm, frames);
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
        let samples = if self.is_stochastic() {
            request.samples
        } else {
            1
        };
        let t1 = Instant::now();
        let (mean, sigma) = self.forward_local(&local, request.frames, samples, request.seed)?;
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

    fn frame(&self) -> Option<crate::motion::FrameConvention> {
        Some(self.meta.net.frame)
    }

    fn predict(
        &self,
        observed: &Motion,
        request: &PredictRequest,
    ) -> Result<Prediction, PredictError> {
        self.predict_timed(observed, request).map(|(p, _)| p)
    }
}
