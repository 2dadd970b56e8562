//! Predictors brought as ONNX files (the contract of `examples/onnx/README.md`),
//! run by tract (pure Rust, no native runtime).
//!
//! The contract, checked on load (every failure names the file and the tensor,
//! node or metadata key):
//!
//! - metadata `safehri.contract` = `"1"`;
//! - input `observed`, float32 `[N, T, 17, 3]`: the observed window (T frames
//!   at 25 fps, the 17-joint set, metres) in the working frame, the same
//!   window on each of the N rows;
//! - optional inputs `mask_<name>`, float32 `[N, W]`, each with metadata
//!   `safehri.dropout.mask_<name>` = p: safehri fills them with inverted
//!   dropout masks (0, or 1/(1-p)), one draw per row from that sample's own
//!   seed stream, in the order the inputs are declared;
//! - output `mean`, float32 `[N, F, 17, 3]` (F frames, same frame), and
//!   optionally `sigma` of the same shape (σ per coordinate, metres); an
//!   output whose dimensions are symbolic or undeclared (PyTorch's
//!   TorchScript exporter writes computed outputs as `[?, ?, ?, ?]`) gets
//!   F from tract's shape inference with concrete N and T, and is refused,
//!   with tract's reason, only where that gives no `[N, F, 17, 3]`;
//! - every `GRU` node has `linear_before_reset = 1` (PyTorch's `nn.GRU`).
//!
//! Optional metadata: `safehri.yaw_align` (`true`, the default, or `false`),
//! `safehri.frame` (`global`, the default, or `local`), and
//! `safehri.train_subjects` / `safehri.train_actions` (comma lists, what
//! `safehri calibrate` draws its windows from). `safehri calibrate` writes
//! its results beside the file, `<file>.json`, bound to the file by its size
//! and checksum.

mod calibration;
mod contract;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tract_onnx::prelude::*;

use super::PredictError;
use super::fmp::config::{ModelKind, NetConfig};
use super::fmp::masks::{bernoulli, sample_seed};
use super::fmp::model::NormStats;
use super::model_file::{
    FORMAT, ModelFileError, ModelMeta, TrainingInfo, VERSION as META_VERSION, fnv1a64, invalid,
};
use super::oms::OmsConfig;

pub use calibration::{OnnxCalibration, calibration_path, read_calibration, write_calibration};
pub use contract::{Contract, MaskInput, read_contract};

/// The contract version this build reads.
pub const CONTRACT: &str = "1";
/// Joints a frame in the contract: the 17-joint set, the runner's people.
pub const JOINTS: usize = 17;
/// Coordinates a frame in the contract.
const COORDS: usize = 3 * JOINTS;
/// The observed-window input.
pub const OBSERVED: &str = "observed";
/// The prefix of dropout-mask inputs.
pub const MASK_PREFIX: &str = "mask_";
/// The mean output.
pub const MEAN: &str = "mean";
/// The optional σ output.
pub const SIGMA: &str = "sigma";
/// The `format` of a calibration file.
pub const CALIBRATION_FORMAT: &str = "safehri-onnx-calibration";
/// Training subjects assumed when the file does not name them.
pub const DEFAULT_TRAIN_SUBJECTS: [&str; 5] = ["S1", "S6", "S7", "S8", "S9"];

/// Whether `path` names an ONNX file (by its extension).
pub fn is_onnx(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("onnx"))
}

/// An ONNX predictor network: the checked contract and tract's plans, one
/// per row count (built on first use).
pub struct OnnxNet {
    path: PathBuf,
    contract: Contract,
    model: InferenceModel,
    plans: Mutex<HashMap<usize, Arc<TypedRunnableModel>>>,
}

impl std::fmt::Debug for OnnxNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxNet")
            .field("path", &self.path)
            .field("contract", &self.contract)
            .finish_non_exhaustive()
    }
}

impl OnnxNet {
    /// Reads `path`, checks the contract and builds the graph; returns the
    /// network with the file's size and checksum.
    pub fn load(path: &Path) -> Result<(Self, u64, String), ModelFileError> {
        use prost_decode::decode_model;
        let bytes = std::fs::read(path).map_err(|source| ModelFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        let proto =
            decode_model(&bytes).map_err(|e| invalid(path, format!("not an ONNX model: {e}")))?;
        let contract = read_contract(path, &proto)?;
        let mut model = tract_onnx::onnx()
            .model_for_proto_model(&proto)
            .map_err(|e| invalid(path, format!("tract cannot read the graph: {e:#}")))?;
        let outputs: Vec<&str> = if contract.sigma {
            vec![MEAN, SIGMA]
        } else {
            vec![MEAN]
        };
        model
            .select_outputs_by_name(&outputs)
            .map_err(|e| invalid(path, format!("outputs: {e:#}")))?;
        let net = OnnxNet {
            path: path.to_owned(),
            contract,
            model,
            plans: Mutex::new(HashMap::new()),
        };
        // Build the plan of the file's own row count (or one row) now, so
        // that a graph tract cannot run fails on load, not in an episode.
        net.plan(net.contract.rows.unwrap_or(1))?;
        Ok((net, bytes.len() as u64, fnv1a64(&bytes)))
    }

    /// The checked contract.
    pub fn contract(&self) -> &Contract {
        &self.contract
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn plan(&self, rows: usize) -> Result<Arc<TypedRunnableModel>, ModelFileError> {
        let mut plans = self
            .plans
            .lock()
            .map_err(|_| invalid(&self.path, "a previous run panicked"))?;
        if let Some(p) = plans.get(&rows) {
            return Ok(p.clone());
        }
        let mut model = self.model.clone();
        let c = &self.contract;
        let input_names: Vec<String> = model
            .input_outlets()
            .map_err(|e| invalid(&self.path, format!("{e:#}")))?
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        for (i, name) in input_names.iter().enumerate() {
            let shape: Vec<usize> = if name == OBSERVED {
                vec![rows, c.observed, JOINTS, 3]
            } else if let Some(m) = c.masks.iter().find(|m| &m.name == name) {
                vec![rows, m.width]
            } else {
                return Err(invalid(
                    &self.path,
                    format!("input '{name}' is not in the contract"),
                ));
            };
            model = model
                .with_input_fact(i, InferenceFact::dt_shape(f32::datum_type(), shape))
                .map_err(|e| invalid(&self.path, format!("input '{name}': {e:#}")))?;
        }
        let plan = model
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| {
                invalid(
                    &self.path,
                    format!("tract cannot run the graph with {rows} rows: {e:#}"),
                )
            })?;
        plans.insert(rows, plan.clone());
        Ok(plan)
    }

    /// Draws the mask inputs of rows `0..rows` of a prediction seeded `seed`:
    /// row `i` from its own stream [`sample_seed`]`(seed, i)`, the masks in
    /// declaration order (so a sample's masks do not depend on the row count).
    pub fn draw_masks(&self, seed: u64, rows: usize) -> Vec<Vec<f32>> {
        let seeds: Vec<u64> = (0..rows as u64).map(|i| sample_seed(seed, i)).collect();
        self.draw_masks_of_rows(&seeds)
    }

    /// Draws the mask inputs of one row per entry of `row_seeds`, row `r`
    /// from the stream seeded `row_seeds[r]` (several people's samples in one
    /// batch keep the masks they would have alone).
    pub fn draw_masks_of_rows(&self, row_seeds: &[u64]) -> Vec<Vec<f32>> {
        let mut out: Vec<Vec<f32>> = self
            .contract
            .masks
            .iter()
            .map(|m| Vec::with_capacity(row_seeds.len() * m.width))
            .collect();
        for &s in row_seeds {
            let mut rng = ChaCha8Rng::seed_from_u64(s);
            for (m, buf) in self.contract.masks.iter().zip(&mut out) {
                bernoulli(&mut rng, m.p, m.width, buf);
            }
        }
        out
    }

    /// Runs `rows` rows of one observation in the working frame (`[T, 51]`
    /// f32) with the given masks (one `[rows, W]` buffer per mask input):
    /// means and σ `[rows, frames, 51]` (σ empty without a `sigma` output).
    pub fn forward(
        &self,
        local: &[f32],
        masks: &[Vec<f32>],
        rows: usize,
        frames: usize,
    ) -> Result<(Vec<f32>, Vec<f32>), PredictError> {
        self.forward_groups(&[(local, rows)], masks, frames)
    }

    /// Runs several observations at once: group `(observation, rows)` fills
    /// that many consecutive rows of the `observed` input (masks as for
    /// [`OnnxNet::forward`], one row each).
    pub fn forward_groups(
        &self,
        groups: &[(&[f32], usize)],
        masks: &[Vec<f32>],
        frames: usize,
    ) -> Result<(Vec<f32>, Vec<f32>), PredictError> {
        let rows: usize = groups.iter().map(|g| g.1).sum();
        let row_obs: Vec<&[f32]> = groups
            .iter()
            .flat_map(|&(obs, n)| std::iter::repeat_n(obs, n))
            .collect();
        let c = &self.contract;
        let name = self.path.display().to_string();
        let bad = |problem: String| PredictError::BadInput {
            predictor: name.clone(),
            problem,
        };
        if frames > c.predicted {
            return Err(bad(format!(
                "predicts at most {} frames ('{MEAN}' [N, {}, 17, 3]); {frames} were asked (export it with more frames)",
                c.predicted, c.predicted
            )));
        }
        if let Some(local) = row_obs.iter().find(|l| l.len() != c.observed * COORDS) {
            return Err(bad(format!(
                "needs {} observed frames, got {}",
                c.observed,
                local.len() / COORDS
            )));
        }
        if masks.len() != c.masks.len()
            || masks
                .iter()
                .zip(&c.masks)
                .any(|(v, m)| v.len() != rows * m.width)
        {
            return Err(bad(format!(
                "the masks do not fit the contract's {} mask inputs for {rows} rows",
                c.masks.len()
            )));
        }
        let per_run = c.rows.unwrap_or(rows).max(1);
        let plan = self
            .plan(per_run)
            .map_err(|e| PredictError::Model(e.to_string()))?;
        let mut mean = Vec::with_capacity(rows * frames * COORDS);
        let mut sigma = Vec::with_capacity(if c.sigma { rows * frames * COORDS } else { 0 });
        let run_err = |e: TractError| PredictError::Model(format!("{name}: tract: {e:#}"));
        let input_names: Vec<String> = plan
            .model()
            .input_outlets()
            .map_err(run_err)?
            .iter()
            .map(|o| plan.model().node(o.node).name.clone())
            .collect();
        let mut start = 0;
        while start < rows {
            let take = per_run.min(rows - start);
            // Rows past the request (a fixed-N file) repeat the last one.
            let mut obs = Vec::with_capacity(per_run * c.observed * COORDS);
            for r in 0..per_run {
                obs.extend_from_slice(row_obs[start + r.min(take - 1)]);
            }
            let mut inputs: TVec<TValue> = TVec::new();
            for input in &input_names {
                let t = if input == OBSERVED {
                    Tensor::from_shape(&[per_run, c.observed, JOINTS, 3], &obs)
                } else {
                    let k = c
                        .masks
                        .iter()
                        .position(|m| &m.name == input)
                        .ok_or_else(|| {
                            PredictError::Model(format!("{name}: unknown input '{input}'"))
                        })?;
                    let w = c.masks[k].width;
                    // Rows past the request (a fixed-N file) repeat the last one.
                    let mut buf = Vec::with_capacity(per_run * w);
                    for r in 0..per_run {
                        let src = start + r.min(take - 1);
                        buf.extend_from_slice(&masks[k][src * w..(src + 1) * w]);
                    }
                    Tensor::from_shape(&[per_run, w], &buf)
                }
                .map_err(run_err)?;
                inputs.push(t.into());
            }
            let outputs = plan.run(inputs).map_err(run_err)?;
            for (k, (out, dest)) in outputs.iter().zip([&mut mean, &mut sigma]).enumerate() {
                let tensor_name = if k == 0 { MEAN } else { SIGMA };
                let view = out
                    .to_plain_array_view::<f32>()
                    .map_err(|e| PredictError::Model(format!("{name}: '{tensor_name}': {e:#}")))?;
                let shape = view.shape().to_vec();
                if shape != [per_run, c.predicted, JOINTS, 3] {
                    return Err(PredictError::Model(format!(
                        "{name}: output '{tensor_name}' has shape {shape:?}; the contract has [{per_run}, {}, {JOINTS}, 3]",
                        c.predicted
                    )));
                }
                let flat: Vec<f32> = view.iter().copied().collect();
                for r in 0..take {
                    let row = &flat[r * c.predicted * COORDS..][..frames * COORDS];
                    if let Some(bad_value) = row.iter().find(|v| !v.is_finite()) {
                        return Err(PredictError::Model(format!(
                            "{name}: output '{tensor_name}' holds {bad_value} (row {}): the model gave a non-finite value",
                            start + r
                        )));
                    }
                    if k == 1 && row.iter().any(|&v| v <= 0.0) {
                        return Err(PredictError::Model(format!(
                            "{name}: output '{SIGMA}' holds a value <= 0 (row {}): σ must be positive",
                            start + r
                        )));
                    }
                    dest.extend_from_slice(row);
                }
            }
            start += take;
        }
        Ok((mean, sigma))
    }

    /// The metadata safehri keeps for a learned model, for this file: the
    /// contract's window lengths, frame and training set, with the
    /// calibration file's UMD threshold, OMS and σ factor when there is one.
    pub fn meta(&self, bytes: u64, fnv: &str) -> Result<ModelMeta, ModelFileError> {
        let c = &self.contract;
        let calibration = read_calibration(&self.path, bytes, fnv)?;
        let net = NetConfig {
            // The role it plays: a σ output makes it a Bayesian predictor.
            kind: if c.sigma {
                ModelKind::Fmp
            } else {
                ModelKind::Seq2Seq
            },
            hidden: c.masks.iter().map(|m| m.width).max().unwrap_or(1),
            p_input: 0.0,
            p_hidden: 0.0,
            observed: c.observed,
            predicted: c.predicted,
            frame: c.frame,
            yaw_align: c.yaw_align,
            sigma_scale: 1.0,
            sigma_min: 1e-6,
            joints: crate::motion::JointSet::J17,
            velocity: Default::default(),
            mlp: None,
        };
        let norm = NormStats::identity(&net);
        Ok(ModelMeta {
            format: FORMAT.into(),
            version: META_VERSION,
            net,
            norm,
            weights_bytes: bytes,
            weights_fnv1a64: fnv.to_string(),
            umd: calibration.as_ref().and_then(|c| c.umd.clone()),
            oms: calibration
                .as_ref()
                .map_or_else(OmsConfig::default, |c| c.oms),
            conformal: calibration.as_ref().and_then(|c| c.conformal.clone()),
            conformal_by_noise: calibration
                .as_ref()
                .map_or_else(Vec::new, |c| c.conformal_by_noise.clone()),
            sigma_calibration: calibration.and_then(|c| c.sigma_calibration),
            training: TrainingInfo {
                subjects: c.train_subjects.clone(),
                actions: c.train_actions.clone(),
                backend: "onnx".into(),
                ..TrainingInfo::default()
            },
            validation: None,
        })
    }
}

/// Decoding without naming prost in this crate's dependencies: tract's
/// ONNX framework reads the protobuf.
mod prost_decode {
    use tract_onnx::pb;
    use tract_onnx::prelude::Framework;

    pub fn decode_model(bytes: &[u8]) -> tract_onnx::prelude::TractResult<pb::ModelProto> {
        tract_onnx::onnx().proto_model_for_read(&mut &*bytes)
    }
}
