//! The predictor contract as an ONNX file declares it: inputs, outputs,
//! shapes, metadata and recurrent nodes, checked before tract sees the graph.

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use tract_onnx::pb;

use super::{CONTRACT, DEFAULT_TRAIN_SUBJECTS, JOINTS, MASK_PREFIX, MEAN, OBSERVED, SIGMA};
use crate::motion::FrameConvention;
use crate::predict::model_file::{ModelFileError, invalid};

/// One dropout-mask input.
#[derive(Clone, Debug, PartialEq)]
pub struct MaskInput {
    /// Its name (`mask_...`).
    pub name: String,
    /// Values per row.
    pub width: usize,
    /// Dropout probability.
    pub p: f64,
}

/// What an ONNX file declares under the contract.
#[derive(Clone, Debug, PartialEq)]
pub struct Contract {
    /// Observed frames T.
    pub observed: usize,
    /// Predicted frames F (the most a request may ask).
    pub predicted: usize,
    /// Rows per run when the file fixes N; `None` when N is symbolic.
    pub rows: Option<usize>,
    /// The mask inputs, in declaration order.
    pub masks: Vec<MaskInput>,
    /// Whether there is a `sigma` output.
    pub sigma: bool,
    /// Whether the working frame is yaw-aligned.
    pub yaw_align: bool,
    /// The root convention the model was trained in.
    pub frame: FrameConvention,
    /// Training subjects (for `safehri calibrate`).
    pub train_subjects: Vec<String>,
    /// Training actions.
    pub train_actions: Vec<String>,
}

/// A dimension of a declared shape: a number, a symbol, or absent.
#[derive(Clone, Debug, PartialEq)]
enum Dim {
    Fixed(usize),
    Symbol,
}

fn tensor_shape(path: &Path, v: &pb::ValueInfoProto) -> Result<Vec<Dim>, ModelFileError> {
    use pb::tensor_shape_proto::dimension::Value;
    let what = |p: &str| invalid(path, format!("tensor '{}': {p}", v.name));
    let Some(pb::type_proto::Value::TensorType(t)) =
        v.r#type.as_ref().and_then(|t| t.value.as_ref())
    else {
        return Err(what("is not a tensor"));
    };
    if t.elem_type != pb::tensor_proto::DataType::Float as i32 {
        return Err(what(&format!(
            "element type {} where the contract has float32 (1)",
            t.elem_type
        )));
    }
    let Some(shape) = &t.shape else {
        return Err(what("has no declared shape"));
    };
    shape
        .dim
        .iter()
        .map(|d| match &d.value {
            Some(Value::DimValue(k)) if *k > 0 => Ok(Dim::Fixed(*k as usize)),
            Some(Value::DimParam(_)) | None => Ok(Dim::Symbol),
            Some(Value::DimValue(k)) => Err(what(&format!("dimension {k} is not positive"))),
        })
        .collect()
}

fn shape_text(dims: &[Dim]) -> String {
    let parts: Vec<String> = dims
        .iter()
        .map(|d| match d {
            Dim::Fixed(k) => k.to_string(),
            Dim::Symbol => "?".into(),
        })
        .collect();
    format!("[{}]", parts.join(", "))
}

/// Checks `[N, K, 17, 3]` with K fixed; returns (N, K).
fn window_shape(
    path: &Path,
    v: &pb::ValueInfoProto,
    k_name: &str,
) -> Result<(Dim, usize), ModelFileError> {
    let dims = tensor_shape(path, v)?;
    match dims.as_slice() {
        [n, Dim::Fixed(k), Dim::Fixed(j), Dim::Fixed(3)] if *j == JOINTS => Ok((n.clone(), *k)),
        _ => Err(invalid(
            path,
            format!(
                "tensor '{}' has shape {}; the contract has [N, {k_name}, {JOINTS}, 3] with {k_name} fixed",
                v.name,
                shape_text(&dims)
            ),
        )),
    }
}

/// Every GRU node, in the graph and its subgraphs, must compute PyTorch's
/// `linear_before_reset = 1` variant.
fn check_gru_nodes(path: &Path, graph: &pb::GraphProto) -> Result<(), ModelFileError> {
    for node in &graph.node {
        if node.op_type == "GRU" {
            let lbr = node
                .attribute
                .iter()
                .find(|a| a.name == "linear_before_reset")
                .map_or(0, |a| a.i);
            if lbr != 1 {
                return Err(invalid(
                    path,
                    format!(
                        "GRU node '{}' has linear_before_reset = {lbr}; the contract needs 1 (PyTorch's nn.GRU applies \
                         the reset gate after the recurrent product; an exporter that writes 0 gives wrong numbers: \
                         export with torch.onnx.export(..., dynamo=False))",
                        node.name
                    ),
                ));
            }
        }
        for a in &node.attribute {
            for g in a.g.iter().chain(&a.graphs) {
                check_gru_nodes(path, g)?;
            }
        }
    }
    Ok(())
}

fn list(value: Option<&String>, default: &[&str]) -> Vec<String> {
    match value {
        Some(v) => v
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
        None => default.iter().map(|s| s.to_string()).collect(),
    }
}

/// Reads and checks the contract of a decoded ONNX file.
pub fn read_contract(path: &Path, proto: &pb::ModelProto) -> Result<Contract, ModelFileError> {
    let meta: BTreeMap<&str, &String> = proto
        .metadata_props
        .iter()
        .map(|e| (e.key.as_str(), &e.value))
        .collect();
    match meta.get("safehri.contract") {
        Some(v) if v.as_str() == CONTRACT => {}
        Some(v) => {
            return Err(invalid(
                path,
                format!(
                    "metadata safehri.contract = {v:?}; this build reads contract \"{CONTRACT}\""
                ),
            ));
        }
        None => {
            return Err(invalid(
                path,
                "metadata has no safehri.contract: not a safehri predictor (see examples/onnx/README.md; \
                 benches/fmp_torch.py --export-onnx writes one)",
            ));
        }
    }
    let graph = proto
        .graph
        .as_ref()
        .ok_or_else(|| invalid(path, "the file has no graph"))?;
    check_gru_nodes(path, graph)?;
    let initializers: HashSet<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let inputs: Vec<&pb::ValueInfoProto> = graph
        .input
        .iter()
        .filter(|v| !initializers.contains(v.name.as_str()))
        .collect();
    let names = |vs: &[&pb::ValueInfoProto]| {
        vs.iter()
            .map(|v| format!("'{}'", v.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let observed = inputs
        .iter()
        .find(|v| v.name == OBSERVED)
        .ok_or_else(|| {
            invalid(
                path,
                format!(
                    "no input named '{OBSERVED}' (the inputs are {}); the contract has '{OBSERVED}' [N, T, {JOINTS}, 3]",
                    names(&inputs)
                ),
            )
        })?;
    let (n_obs, t) = window_shape(path, observed, "T")?;
    if t < 3 {
        return Err(invalid(
            path,
            format!("tensor '{OBSERVED}': T = {t} observed frames; at least 3 are needed"),
        ));
    }
    let mut rows = match n_obs {
        Dim::Fixed(k) => Some(k),
        Dim::Symbol => None,
    };
    let mut agree_rows = |name: &str, n: &Dim| -> Result<(), ModelFileError> {
        if let Dim::Fixed(k) = n {
            match rows {
                Some(r) if r != *k => {
                    return Err(invalid(
                        path,
                        format!("tensor '{name}' has {k} rows where '{OBSERVED}' has {r}"),
                    ));
                }
                _ => rows = Some(*k),
            }
        }
        Ok(())
    };
    let mut masks = Vec::new();
    for v in &inputs {
        if v.name == OBSERVED {
            continue;
        }
        if !v.name.starts_with(MASK_PREFIX) {
            return Err(invalid(
                path,
                format!(
                    "input '{}' is not in the contract (inputs: '{OBSERVED}' and '{MASK_PREFIX}*' dropout masks)",
                    v.name
                ),
            ));
        }
        let dims = tensor_shape(path, v)?;
        let [n, Dim::Fixed(w)] = dims.as_slice() else {
            return Err(invalid(
                path,
                format!(
                    "tensor '{}' has shape {}; a mask is [N, W] with W fixed",
                    v.name,
                    shape_text(&dims)
                ),
            ));
        };
        agree_rows(&v.name, n)?;
        let key = format!("safehri.dropout.{}", v.name);
        let p = meta
            .get(key.as_str())
            .ok_or_else(|| {
                invalid(
                    path,
                    format!("mask input '{}' has no metadata {key}", v.name),
                )
            })?
            .parse::<f64>()
            .ok()
            .filter(|p| (0.0..1.0).contains(p))
            .ok_or_else(|| {
                invalid(
                    path,
                    format!("metadata {key} is not a probability in [0, 1)"),
                )
            })?;
        masks.push(MaskInput {
            name: v.name.clone(),
            width: *w,
            p,
        });
    }
    let mean = graph
        .output
        .iter()
        .find(|v| v.name == MEAN)
        .ok_or_else(|| {
            invalid(
                path,
                format!("no output named '{MEAN}'; the contract has '{MEAN}' [N, F, {JOINTS}, 3]"),
            )
        })?;
    let (n_mean, f) = window_shape(path, mean, "F")?;
    agree_rows(MEAN, &n_mean)?;
    let sigma = match graph.output.iter().find(|v| v.name == SIGMA) {
        Some(s) => {
            let (n_s, fs) = window_shape(path, s, "F")?;
            agree_rows(SIGMA, &n_s)?;
            if fs != f {
                return Err(invalid(
                    path,
                    format!("tensor '{SIGMA}' has {fs} frames where '{MEAN}' has {f}"),
                ));
            }
            true
        }
        None => false,
    };
    if let Some(other) = graph
        .output
        .iter()
        .find(|v| v.name != MEAN && v.name != SIGMA)
    {
        return Err(invalid(
            path,
            format!(
                "output '{}' is not in the contract (outputs: '{MEAN}' and optionally '{SIGMA}')",
                other.name
            ),
        ));
    }
    let yaw_align = match meta.get("safehri.yaw_align").map(|s| s.as_str()) {
        None | Some("true") | Some("1") => true,
        Some("false") | Some("0") => false,
        Some(v) => {
            return Err(invalid(
                path,
                format!("metadata safehri.yaw_align = {v:?}; expected true or false"),
            ));
        }
    };
    let frame = match meta.get("safehri.frame") {
        None => FrameConvention::Global,
        Some(v) => v
            .parse()
            .map_err(|e: String| invalid(path, format!("metadata safehri.frame: {e}")))?,
    };
    Ok(Contract {
        observed: t,
        predicted: f,
        rows,
        masks,
        sigma,
        yaw_align,
        frame,
        train_subjects: list(
            meta.get("safehri.train_subjects").copied(),
            &DEFAULT_TRAIN_SUBJECTS,
        ),
        train_actions: list(
            meta.get("safehri.train_actions").copied(),
            &crate::motion::ACTIONS,
        ),
    })
}
