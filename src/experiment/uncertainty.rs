//! The paper's uncertainty experiment: trustworthy length, calibration
//! (coverage, NLL, AUSE) and UMD rejection on the actions a model was trained
//! on, then the UMD's AUROC against held-out subjects and actions.

use serde::Serialize;
use serde_json::{Value, json};

use super::stats::{MeanInterval, mean_interval};

use crate::motion::protocol::Protocol;
use crate::motion::{ACTIONS, FrameConvention, JointSet, MotionSource};
use crate::predict::conformal;
use crate::predict::eval::EvalError;
use crate::predict::fmp::LearnedPredictor;
use crate::predict::input::SensorModel;
use crate::predict::uq_eval::{
    CollectConfig, RegionCoverage, Scored, UncertaintySummary, WindowRecord, auroc, collect,
    region_coverage, summarize, table,
};

/// The experiment's settings.
#[derive(Clone, Debug)]
pub struct UncertaintyOptions {
    /// The test subject.
    pub subject: String,
    /// The test protocol.
    pub protocol: Protocol,
    /// Samples per prediction.
    pub samples: usize,
    /// The sensor noise and filter of the observed windows.
    pub sensor: SensorModel,
}

/// The figures on the trained actions.
#[derive(Clone, Debug)]
pub struct TrainedActions {
    /// How the records were collected (the held-out stage reuses it).
    pub config: CollectConfig,
    /// One record per window.
    pub records: Vec<WindowRecord>,
    /// `subject/action` sequences missing from the data.
    pub skipped: Vec<String>,
    /// Trustworthy length and calibration.
    pub summary: UncertaintySummary,
    /// The share of windows the UMD rejects (with a calibrated model).
    pub rejection_rate: Option<f64>,
    /// What the OMS pick buys over the sample mean and over a blind pick,
    /// per horizon, with intervals over the sequences.
    pub oms: Vec<OmsComparison>,
    /// The windows the UMD accepted (all, uncalibrated) and, on them, the
    /// coverage per predicted frame of the conformal regions of every
    /// calibrated level and of λσ, with T* from each region's radii.
    pub regions: (usize, Vec<RegionCoverage>),
    /// Which conformal calibration the regions come from: the one at the
    /// experiment's sensor noise, else the least noisy above it (said
    /// here), else none (the reason; only λσ is then given).
    pub conformal_note: Option<String>,
}

/// The UMD against held-out sequences.
#[derive(Clone, Debug)]
pub struct HeldOut {
    /// Held-out windows with a D.
    pub heldout_windows: usize,
    /// Trained-action windows with a D.
    pub trained_windows: usize,
    /// AUROC of D separating held-out from trained windows.
    pub auroc: Option<f64>,
    /// Per held-out `subject/action` with windows: rejection rate and windows
    /// (with a calibrated model).
    pub rejection: Vec<(String, f64, usize)>,
}

/// The whole experiment's figures.
#[derive(Clone, Debug)]
pub struct Uncertainty {
    /// On the trained actions.
    pub trained: TrainedActions,
    /// Against held-out sequences (none given or found: `None`).
    pub heldout: Option<HeldOut>,
}

impl Uncertainty {
    /// The figures as JSON: `summary`, `rejection_rate_trained` (calibrated
    /// models), `auroc` and `heldout_rejection` (with held-out sequences).
    pub fn json(&self) -> Value {
        let mut v = json!({
            "summary": self.trained.summary,
            "regions": { "windows": self.trained.regions.0, "coverage": self.trained.regions.1 },
        "oms": self.trained.oms,
        });
        if let Some(n) = &self.trained.conformal_note {
            v["conformal_note"] = json!(n);
        }
        if let Some(r) = self.trained.rejection_rate {
            v["rejection_rate_trained"] = json!(r);
        }
        if let Some(h) = &self.heldout {
            v["auroc"] = json!(h.auroc);
            v["heldout_rejection"] = json!(h.rejection);
        }
        v
    }
}

/// The OMS-selected sample's error against the sample mean's and a blind
/// pick's at one horizon: mean differences (m; negative: the OMS pick is
/// better) with 95% Student-t intervals over the sequences. Windows of one
/// sequence overlap, so each sequence (subject, action, subaction) counts
/// once, as the mean over its windows.
#[derive(Clone, Debug, Serialize)]
pub struct OmsComparison {
    /// The horizon, ms.
    pub horizon_ms: u32,
    /// OMS − mean.
    pub vs_mean: MeanInterval,
    /// OMS − a blindly picked sample (the mean over samples of each one's error).
    pub vs_any: MeanInterval,
    /// Windows behind the sequence means.
    pub windows: usize,
}

/// A sequence: subject, action, subaction.
type SequenceKey<'a> = (&'a str, &'a str, u32);

/// [`OmsComparison`] at each of `horizons_ms` (multiples of 40 ms within
/// the records' frames) over the records with an OMS pick.
pub fn oms_comparison(records: &[WindowRecord], horizons_ms: &[u32]) -> Vec<OmsComparison> {
    use std::collections::BTreeMap;
    horizons_ms
        .iter()
        .filter_map(|&ms| {
            let h = (ms / 40).checked_sub(1)? as usize;
            let mut by_sequence: BTreeMap<SequenceKey, Vec<(f64, f64)>> = BTreeMap::new();
            let mut windows = 0;
            for r in records {
                let (Some(oms), Some(any)) = (&r.err_oms, &r.err_any) else {
                    continue;
                };
                let (Some(o), Some(a), Some(m)) = (oms.get(h), any.get(h), r.err_mean.get(h))
                else {
                    continue;
                };
                windows += 1;
                by_sequence
                    .entry((&r.subject, &r.action, r.subaction))
                    .or_default()
                    .push((o - m, o - a));
            }
            let means = |k: usize| -> Vec<f64> {
                by_sequence
                    .values()
                    .map(|v| {
                        v.iter()
                            .map(|d| if k == 0 { d.0 } else { d.1 })
                            .sum::<f64>()
                            / v.len() as f64
                    })
                    .collect()
            };
            (windows > 0).then(|| OmsComparison {
                horizon_ms: ms,
                vs_mean: mean_interval(&means(0), 0.95),
                vs_any: mean_interval(&means(1), 0.95),
                windows,
            })
        })
        .collect()
}

/// The model's calibrated UMD threshold, if any.
fn threshold(predictor: &LearnedPredictor) -> Option<f64> {
    predictor.meta().umd.as_ref().map(|u| u.threshold)
}

/// The default held-out sequences: every action of `subject` the model was
/// not trained on.
pub fn default_heldout(predictor: &LearnedPredictor, subject: &str) -> Vec<(String, String)> {
    let trained = &predictor.meta().training.actions;
    ACTIONS
        .iter()
        .filter(|a| !trained.iter().any(|t| t == *a))
        .map(|a| (subject.to_string(), a.to_string()))
        .collect()
}

/// Stage 1: the trained actions of `subject`, with the model's own window
/// lengths and OMS parameters, global frame, 17 joints, seed 0.
pub fn trained_actions(
    source: &dyn MotionSource,
    predictor: &LearnedPredictor,
    options: &UncertaintyOptions,
) -> Result<TrainedActions, EvalError> {
    let meta = predictor.meta();
    let config = CollectConfig {
        subjects: vec![options.subject.clone()],
        actions: meta.training.actions.clone(),
        protocol: options.protocol,
        frame: FrameConvention::Global,
        joints: JointSet::J17,
        observed: meta.net.observed,
        predicted: meta.net.predicted,
        samples: options.samples,
        seed: 0,
        oms: meta.oms,
        sensor: options.sensor,
        umd: meta.umd.as_ref().map(|u| u.score).unwrap_or_default(),
    };
    let (records, skipped) = collect(source, predictor, &config)?;
    let summary = summarize(&records, 40.0)
        .ok_or_else(|| EvalError::Config("the predictor gives no σ".into()))?;
    let rejection_rate = threshold(predictor)
        .map(|t| table(&records, &[400, 1000, 2000], Scored::Mean, Some(t)).rejection_rate);
    let oms = oms_comparison(&records, &[80, 160, 320, 400, 1000, 2000]);
    let (conformal, conformal_note) = match conformal::pick(
        &meta.conformal_calibrations(),
        options.sensor.noise_m,
    ) {
        Ok(p) if p.exact => (Some(p.calibration), None),
        Ok(p) => (
            Some(p.calibration),
            Some(format!(
                "no conformal calibration at {} m of noise; the regions are those calibrated at {} m",
                options.sensor.noise_m, p.calibration.sensor.noise_m
            )),
        ),
        Err(e) => (None, Some(e)),
    };
    let regions = region_coverage(
        &records,
        conformal,
        meta.oms.lambda,
        meta.oms.e_max,
        threshold(predictor),
        40.0,
    );
    Ok(TrainedActions {
        oms,
        regions,
        conformal_note,
        config,
        records,
        skipped,
        summary,
        rejection_rate,
    })
}

/// Stage 2: the UMD's D on the held-out `(subject, action)` sequences against
/// the trained actions' windows.
pub fn heldout(
    source: &dyn MotionSource,
    predictor: &LearnedPredictor,
    trained: &TrainedActions,
    held: &[(String, String)],
) -> Result<HeldOut, EvalError> {
    let threshold = threshold(predictor);
    let mut d_out = Vec::new();
    let mut rejection = Vec::new();
    for (s, a) in held {
        let c = CollectConfig {
            subjects: vec![s.clone()],
            actions: vec![a.clone()],
            ..trained.config.clone()
        };
        let (r, _) = collect(source, predictor, &c)?;
        if let Some(t) = threshold {
            let rt = table(&r, &[400], Scored::Mean, Some(t));
            if !r.is_empty() {
                rejection.push((format!("{s}/{a}"), rt.rejection_rate, r.len()));
            }
        }
        d_out.extend(r.iter().filter_map(|x| x.d));
    }
    let d_in: Vec<f64> = trained.records.iter().filter_map(|x| x.d).collect();
    Ok(HeldOut {
        heldout_windows: d_out.len(),
        trained_windows: d_in.len(),
        auroc: auroc(&d_out, &d_in),
        rejection,
    })
}

/// The whole experiment: [`trained_actions`] (which `on_trained` sees as
/// soon as it is done), then [`heldout`] when `held` is not empty.
pub fn uncertainty(
    source: &dyn MotionSource,
    predictor: &LearnedPredictor,
    options: &UncertaintyOptions,
    held: &[(String, String)],
    on_trained: impl FnOnce(&TrainedActions),
) -> Result<Uncertainty, EvalError> {
    let trained = trained_actions(source, predictor, options)?;
    on_trained(&trained);
    let heldout = if held.is_empty() {
        None
    } else {
        Some(heldout(source, predictor, &trained, held)?)
    };
    Ok(Uncertainty { trained, heldout })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(action: &str, sub: u32, mean: f64, oms: f64, any: f64) -> WindowRecord {
        crate::predict::uq_eval::test_record(action, sub, mean, oms, any, 0.0)
    }

    #[test]
    fn the_oms_comparison_counts_each_sequence_once() {
        // Walking-1 has three windows, eating-1 one: two sequences.
        let rs = [
            window("walking", 1, 0.10, 0.12, 0.11),
            window("walking", 1, 0.10, 0.12, 0.11),
            window("walking", 1, 0.10, 0.12, 0.11),
            window("eating", 1, 0.10, 0.10, 0.12),
        ];
        let c = oms_comparison(&rs, &[80, 400]);
        assert_eq!(c.len(), 1, "400 ms is past the records' 2 frames");
        assert_eq!((c[0].windows, c[0].vs_mean.n), (4, 2));
        assert!((c[0].vs_mean.mean - 0.01).abs() < 1e-12);
        assert!((c[0].vs_any.mean + 0.005).abs() < 1e-12);
        assert!(c[0].vs_mean.lower < 0.0 && c[0].vs_mean.upper > 0.02);
    }
}
