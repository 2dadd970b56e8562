//! `safehri export-weights`: a model folder's weights, normalisation and
//! calibration as JSON, for a twin in another framework (the PyTorch FMP of
//! `benches/fmp_torch.py`, which exports it to ONNX in the predictor contract).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use serde::Serialize;

use safehri::predict::fmp::config::NetConfig;
use safehri::predict::fmp::model::NormStats;
use safehri::predict::oms::OmsConfig;
use safehri::predict::sigma_cal::SigmaCalibration;
use safehri::predict::umd::UmdCalibration;

use super::save_json;

/// `safehri export-weights`.
#[derive(Args)]
pub struct ExportWeightsArgs {
    /// The model folder.
    pub model: PathBuf,
    /// Where to write the JSON.
    #[arg(long)]
    pub json: PathBuf,
}

/// One weight tensor.
#[derive(Serialize)]
struct WeightTensor {
    /// `encoder.ih.weight`, ...
    name: String,
    /// burn's layout: a linear layer's weight is `[in, out]`.
    shape: Vec<usize>,
    /// Row-major values.
    values: Vec<f32>,
}

/// The file `export-weights` writes.
#[derive(Serialize)]
struct WeightsFile {
    format: &'static str,
    version: u32,
    model: String,
    weights_fnv1a64: String,
    net: NetConfig,
    norm: NormStats,
    umd: Option<UmdCalibration>,
    oms: OmsConfig,
    sigma_calibration: Option<SigmaCalibration>,
    train_subjects: Vec<String>,
    train_actions: Vec<String>,
    tensors: Vec<WeightTensor>,
}

/// `safehri export-weights`.
pub fn export_weights(args: ExportWeightsArgs) -> Result<()> {
    let p = safehri::predict::registry::load_learned(&args.model)?;
    let Some(net) = p.net() else {
        bail!(
            "{}: an ONNX file has no safehri weights to export",
            args.model.display()
        );
    };
    let meta = p.meta();
    let tensors: Vec<WeightTensor> = net
        .export()
        .into_iter()
        .map(|(name, shape, values)| WeightTensor {
            name,
            shape,
            values,
        })
        .collect();
    let file = WeightsFile {
        format: "safehri-weights",
        version: 1,
        model: args.model.display().to_string(),
        weights_fnv1a64: meta.weights_fnv1a64.clone(),
        net: meta.net.clone(),
        norm: meta.norm.clone(),
        umd: meta.umd.clone(),
        oms: meta.oms,
        sigma_calibration: meta.sigma_calibration.clone(),
        train_subjects: meta.training.subjects.clone(),
        train_actions: meta.training.actions.clone(),
        tensors,
    };
    save_json(Some(&args.json), &file)?;
    println!(
        "{} tensors of {} ({} kind, hidden {}) written to {}",
        file.tensors.len(),
        args.model.display(),
        meta.net.kind,
        meta.net.hidden,
        args.json.display()
    );
    Ok(())
}
