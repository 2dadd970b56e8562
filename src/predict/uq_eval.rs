//! Uncertainty-aware evaluation: one record per scored window (errors of the
//! sample mean and of the OMS-selected sample at every predicted frame, the
//! UMD's D(x_p), T* predicted and real, calibration counts), and the
//! reductions the experiments report (MPJPE on acceptance, rejection rates,
//! trustworthy length, coverage, NLL, AUSE, AUROC).

use rayon::prelude::*;
use serde::Serialize;

use super::conformal::{self, ConformalCalibration};
use super::eval::{EvalError, JointScoring, window_seed};
use super::input::SensorModel;
use super::oms::{self, OmsConfig};
use super::umd::UmdReduction;
use super::{PredictRequest, Predictor, umd};
use crate::motion::protocol::Protocol;
use crate::motion::{FrameConvention, JointSet, Motion, MotionError, MotionSource};

/// The λ values whose σ-interval coverage is reported.
pub const COVERAGE_LAMBDAS: [f64; 4] = [1.0, 1.28, 2.0, 3.0];

/// What was measured on one window.
#[derive(Clone, Debug, Serialize)]
pub struct WindowRecord {
    /// Subject.
    pub subject: String,
    /// Action.
    pub action: String,
    /// Subaction.
    pub subaction: u32,
    /// First predicted frame.
    pub first_predicted: usize,
    /// MPJPE (m) of the sample mean at every predicted frame.
    pub err_mean: Vec<f64>,
    /// MPJPE (m) of the OMS-selected sample at every predicted frame (σ predictors).
    pub err_oms: Option<Vec<f64>>,
    /// MPJPE (m) of a sample picked blindly, at every predicted frame: the
    /// mean over samples of each one's error (more than one sample). The
    /// peer of `err_oms`: what selecting by σ gains over not looking at it.
    pub err_any: Option<Vec<f64>>,
    /// D(x_p), m² (more than one sample).
    pub d: Option<f64>,
    /// Predicted trustworthy length T* (frames) of the selected sample.
    pub t_star: Option<usize>,
    /// Real trustworthy length of the selected sample from ground truth.
    pub t_real: Option<usize>,
    /// Coordinates within λσ of the predictive distribution, per λ of [`COVERAGE_LAMBDAS`].
    pub covered: Option<[u32; 4]>,
    /// Coordinates counted.
    pub coords: u32,
    /// Summed Gaussian NLL per coordinate of the predictive distribution.
    pub nll_sum: Option<f64>,
    /// Mean predictive σ_t over frames (m), the window's uncertainty for sparsification.
    pub sigma_mean: Option<f64>,
    /// Per predicted frame, the conformal score of the OMS sample
    /// ([`super::conformal::frame_scores`]: its worst joint's error in σ).
    pub oms_scores: Option<Vec<f64>>,
    /// Per predicted frame, the OMS sample's mean joint σ (the planner's
    /// joints): the conformal region's mean radius per unit factor.
    pub oms_sigma: Option<Vec<f64>>,
}

/// Where and how to collect records.
#[derive(Clone, Debug)]
pub struct CollectConfig {
    /// Subjects.
    pub subjects: Vec<String>,
    /// Actions.
    pub actions: Vec<String>,
    /// Protocol.
    pub protocol: Protocol,
    /// Root convention.
    pub frame: FrameConvention,
    /// Joint set.
    pub joints: JointSet,
    /// Observed frames.
    pub observed: usize,
    /// Predicted frames.
    pub predicted: usize,
    /// Samples per prediction.
    pub samples: usize,
    /// Base seed.
    pub seed: u64,
    /// OMS parameters (T* of the selected sample).
    pub oms: OmsConfig,
    /// The sensor noise and filter applied to each observed window.
    pub sensor: SensorModel,
    /// How D(x_p) is reduced (the calibration's).
    pub umd: UmdReduction,
}

fn erf_cov(lambda: f64) -> f64 {
    statrs::function::erf::erf(lambda / std::f64::consts::SQRT_2)
}

/// The Gaussian expectation of the coverage of ±λσ.
pub fn expected_coverage(lambda: f64) -> f64 {
    erf_cov(lambda)
}

/// One window's record; `scoring` says how the predictor's joints meet the
/// scored set (UMD, OMS and σ work on the model's own joints, errors on the
/// scored set).
fn record(
    predictor: &dyn Predictor,
    scoring: JointScoring,
    cfg: &CollectConfig,
    subject: &str,
    action: &str,
    w: &crate::motion::protocol::Window,
    motion: &Motion,
) -> Result<WindowRecord, EvalError> {
    let (subaction, first) = (w.subaction, w.first_predicted);
    let truth = motion.slice(first..first + cfg.predicted);
    let seed = window_seed(cfg.seed, action, w);
    let observed = scoring.observe(
        cfg.sensor
            .observe(&motion.slice(first - cfg.observed..first), seed),
    );
    let model_truth = scoring.model_truth(&truth);
    let request = PredictRequest {
        frames: cfg.predicted,
        samples: cfg.samples,
        seed,
    };
    let p = predictor.predict(&observed, &request)?;
    if p.is_empty()
        || p.samples
            .iter()
            .any(|s| s.frames() != cfg.predicted || s.joints() != model_truth.joints())
    {
        return Err(EvalError::Config(format!(
            "{} returned a prediction of the wrong shape for {subject} {action}_{subaction} at frame {first}",
            predictor.name()
        )));
    }
    let mean = p.sample_mean();
    let errors = |m: &Motion| -> Vec<f64> {
        let m = scoring.complete(m, &truth);
        (0..cfg.predicted)
            .map(|t| m.frame_error(t, &truth, t))
            .collect()
    };
    let err_mean = errors(&mean);
    let d = (p.len() > 1).then(|| cfg.umd.score(&p));
    let sel = oms::select(&p, &cfg.oms);
    let err_oms = sel.map(|s| errors(&p.samples[s.index]));
    let err_any = (p.len() > 1).then(|| {
        let per_sample: Vec<Vec<f64>> = p.samples.iter().map(&errors).collect();
        (0..cfg.predicted)
            .map(|t| per_sample.iter().map(|e| e[t]).sum::<f64>() / p.len() as f64)
            .collect()
    });
    // The trustworthy length and σ's coverage concern what the model
    // predicts, on its own joints.
    let truth = model_truth.as_ref();
    let t_real =
        sel.map(|s| oms::real_trustworthy_length(&p.samples[s.index], truth, cfg.oms.e_max));
    let oms_sigma = sel.and_then(|s| Some((s.index, &p.sigma.as_ref()?[s.index])));
    let oms_scores = oms_sigma.map(|(i, sig)| conformal::frame_scores(&p.samples[i], sig, truth));
    let oms_sigma = oms_sigma.map(|(i, sig)| conformal::mean_sigma(sig, p.samples[i].joints()));
    let mut covered = None;
    let mut nll_sum = None;
    let mut sigma_mean = None;
    let joints = truth.joints();
    let coords = (cfg.predicted * joints * 3) as u32;
    if p.sigma.is_some() {
        let mut cov = [0u32; 4];
        let mut nll = 0.0;
        let mut sig_acc = 0.0;
        for k in 0..cfg.predicted * joints {
            let mu = mean.positions()[k];
            let x = truth.positions()[k];
            let mut joint_var = 0.0;
            for c in 0..3 {
                // Predictive variance: mean aleatoric variance + epistemic variance of the means.
                let (alea, epi) = p.variance_parts(k, c, mu[c]).unwrap_or_default();
                let var = (alea + epi).max(1e-12);
                let e = (x[c] - mu[c]).abs();
                for (slot, l) in cov.iter_mut().zip(COVERAGE_LAMBDAS) {
                    if e < l * var.sqrt() {
                        *slot += 1;
                    }
                }
                nll += 0.5 * (var * std::f64::consts::TAU).ln() + e * e / (2.0 * var);
                joint_var += var;
            }
            sig_acc += joint_var.sqrt();
        }
        covered = Some(cov);
        nll_sum = Some(nll);
        sigma_mean = Some(sig_acc / (cfg.predicted * joints) as f64);
    }
    Ok(WindowRecord {
        subject: subject.into(),
        action: action.into(),
        subaction,
        first_predicted: first,
        err_mean,
        err_oms,
        err_any,
        d,
        t_star: sel.map(|s| s.trustworthy_frames),
        t_real,
        covered,
        coords,
        nll_sum,
        sigma_mean,
        oms_scores,
        oms_sigma,
    })
}

/// Runs `predictor` on every window of the protocol for every subject and
/// action; returns the records and the skipped `subject/action` names.
pub fn collect(
    source: &dyn MotionSource,
    predictor: &dyn Predictor,
    cfg: &CollectConfig,
) -> Result<(Vec<WindowRecord>, Vec<String>), EvalError> {
    let scoring = JointScoring::resolve(predictor, cfg.joints)?;
    super::eval::source_has_set(source, cfg.joints)?;
    let mut jobs = Vec::new();
    let mut skipped = Vec::new();
    let mut motions = Vec::new();
    for subject in &cfg.subjects {
        for action in &cfg.actions {
            let present: Vec<bool> = (1..=2).map(|s| source.has(subject, action, s)).collect();
            let missing = !present.iter().any(|&p| p)
                || (cfg.protocol.needs_both_subactions() && !present.iter().all(|&p| p));
            if missing {
                skipped.push(format!("{subject}/{action}"));
                continue;
            }
            let mut ms: [Option<Motion>; 2] = [None, None];
            for (k, slot) in ms.iter_mut().enumerate() {
                if present[k] {
                    *slot = Some(
                        source
                            .load(subject, action, k as u32 + 1, cfg.frame)?
                            .select(cfg.joints),
                    );
                }
            }
            let lengths = [
                ms[0].as_ref().map(Motion::frames),
                ms[1].as_ref().map(Motion::frames),
            ];
            let windows = cfg
                .protocol
                .windows(lengths, cfg.observed, cfg.predicted)
                .map_err(|e| match e {
                    MotionError::Request(m) => {
                        MotionError::Request(format!("{subject} {action}: {m}"))
                    }
                    other => other,
                })?;
            let idx = motions.len();
            motions.push(ms);
            for w in windows {
                jobs.push((subject.clone(), action.clone(), idx, w));
            }
        }
    }
    let records = jobs
        .par_iter()
        .map(|(subject, action, idx, w)| {
            let m = motions[*idx][w.subaction as usize - 1]
                .as_ref()
                .expect("windows come from present subactions");
            record(predictor, scoring, cfg, subject, action, w, m)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((records, skipped))
}

/// Which prediction of a window is scored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scored {
    /// The sample mean (FMP, FMP+UMD).
    Mean,
    /// The OMS-selected sample (FMP+UMD+OMS).
    Oms,
    /// A blindly picked sample (expected error over the samples).
    AnySample,
}

/// MPJPE table of a set of records.
#[derive(Clone, Debug, Serialize)]
pub struct ScoredTable {
    /// Horizons, ms.
    pub horizons_ms: Vec<u32>,
    /// Per action: MPJPE on acceptance at each horizon (NaN → null when every
    /// window was rejected).
    pub per_action: Vec<(String, Vec<f64>)>,
    /// Mean over actions with accepted windows.
    pub mean: Vec<f64>,
    /// Per action: windows and rejected windows.
    pub counts: Vec<(String, usize, usize)>,
    /// Rejected share of all windows.
    pub rejection_rate: f64,
}

/// Reduces records to a table: per action, the mean over accepted windows
/// (all windows without a threshold), then the mean over actions.
pub fn table(
    records: &[WindowRecord],
    horizons_ms: &[u32],
    scored: Scored,
    threshold: Option<f64>,
) -> ScoredTable {
    let mut actions: Vec<String> = Vec::new();
    for r in records {
        if !actions.contains(&r.action) {
            actions.push(r.action.clone());
        }
    }
    let mut per_action = Vec::new();
    let mut counts = Vec::new();
    let (mut total, mut rejected_total) = (0, 0);
    for a in &actions {
        let rs: Vec<&WindowRecord> = records.iter().filter(|r| &r.action == a).collect();
        let accepted: Vec<&&WindowRecord> = rs
            .iter()
            .filter(|r| threshold.is_none_or(|t| r.d.is_none_or(|d| umd::accepts(d, t))))
            .collect();
        total += rs.len();
        rejected_total += rs.len() - accepted.len();
        counts.push((a.clone(), rs.len(), rs.len() - accepted.len()));
        let errs: Vec<f64> = horizons_ms
            .iter()
            .map(|&h| {
                let k = (h / 40) as usize - 1;
                let v: Vec<f64> = accepted
                    .iter()
                    .map(|r| match (scored, &r.err_oms, &r.err_any) {
                        (Scored::Oms, Some(e), _) | (Scored::AnySample, _, Some(e)) => e[k],
                        _ => r.err_mean[k],
                    })
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            })
            .collect();
        per_action.push((a.clone(), errs));
    }
    let mean = (0..horizons_ms.len())
        .map(|h| {
            let v: Vec<f64> = per_action
                .iter()
                .map(|(_, e)| e[h])
                .filter(|x| x.is_finite())
                .collect();
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        })
        .collect();
    ScoredTable {
        horizons_ms: horizons_ms.to_vec(),
        per_action,
        mean,
        counts,
        rejection_rate: rejected_total as f64 / total.max(1) as f64,
    }
}

/// Trustworthy-length and calibration figures of a set of records.
#[derive(Clone, Debug, Serialize)]
pub struct UncertaintySummary {
    /// Windows.
    pub windows: usize,
    /// Mean |T* - T_real|, ms.
    pub t_star_mean_abs_diff_ms: f64,
    /// Mean predicted T*, ms.
    pub t_star_mean_ms: f64,
    /// Mean real trustworthy length, ms.
    pub t_real_mean_ms: f64,
    /// Share of windows with T* <= T_real (conservative).
    pub t_star_conservative: f64,
    /// (λ, measured coverage, Gaussian expectation).
    pub coverage: Vec<(f64, f64, f64)>,
    /// Mean Gaussian NLL per coordinate (nats; positions in metres).
    pub nll: f64,
    /// Area under the sparsification error curve (m): predicted-σ ordering minus oracle ordering.
    pub ause: f64,
}

/// Summarises T*, coverage, NLL and AUSE over records with σ.
pub fn summarize(records: &[WindowRecord], step_ms: f64) -> Option<UncertaintySummary> {
    let rs: Vec<&WindowRecord> = records.iter().filter(|r| r.covered.is_some()).collect();
    if rs.is_empty() {
        return None;
    }
    let n = rs.len() as f64;
    let diffs: Vec<f64> = rs
        .iter()
        .filter_map(|r| Some((r.t_star? as f64 - r.t_real? as f64).abs() * step_ms))
        .collect();
    let cons = rs
        .iter()
        .filter(|r| matches!((r.t_star, r.t_real), (Some(a), Some(b)) if a <= b))
        .count() as f64;
    let coords: f64 = rs.iter().map(|r| r.coords as f64).sum();
    let coverage = COVERAGE_LAMBDAS
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            let c: f64 = rs
                .iter()
                .map(|r| r.covered.map(|c| c[i] as f64).unwrap_or(0.0))
                .sum();
            (l, c / coords, expected_coverage(l))
        })
        .collect();
    let nll = rs.iter().map(|r| r.nll_sum.unwrap_or(0.0)).sum::<f64>() / coords;
    // Sparsification on the window MPJPE averaged over all predicted frames.
    let err: Vec<f64> = rs
        .iter()
        .map(|r| r.err_mean.iter().sum::<f64>() / r.err_mean.len() as f64)
        .collect();
    let unc: Vec<f64> = rs.iter().map(|r| r.sigma_mean.unwrap_or(0.0)).collect();
    let curve = |key: &[f64]| -> Vec<f64> {
        let mut idx: Vec<usize> = (0..err.len()).collect();
        idx.sort_by(|&a, &b| key[b].total_cmp(&key[a]));
        // Remove the most uncertain first; the curve is the mean error of the rest.
        (0..10)
            .map(|k| {
                let drop = k * idx.len() / 10;
                let rest = &idx[drop..];
                rest.iter().map(|&i| err[i]).sum::<f64>() / rest.len().max(1) as f64
            })
            .collect()
    };
    let by_sigma = curve(&unc);
    let oracle = curve(&err);
    let ause = by_sigma
        .iter()
        .zip(&oracle)
        .map(|(a, b)| a - b)
        .sum::<f64>()
        / by_sigma.len() as f64;
    Some(UncertaintySummary {
        windows: rs.len(),
        t_star_mean_abs_diff_ms: diffs.iter().sum::<f64>() / diffs.len().max(1) as f64,
        t_star_mean_ms: rs.iter().filter_map(|r| r.t_star).sum::<usize>() as f64 * step_ms / n,
        t_real_mean_ms: rs.iter().filter_map(|r| r.t_real).sum::<usize>() as f64 * step_ms / n,
        t_star_conservative: cons / n,
        coverage,
        nll,
        ause,
    })
}

/// The coverage of one region per predicted frame, over the windows the
/// UMD accepted (all, for an uncalibrated model).
#[derive(Clone, Debug, Serialize)]
pub struct RegionCoverage {
    /// The region: `conformal α = a` or `gaussian λ = l`.
    pub region: String,
    /// Its promise: 1 − α (conformal), or the share the Gaussian reading of
    /// every joint within λσ would give (not a guarantee).
    pub target: Option<f64>,
    /// Per predicted frame, the share of windows with every joint inside.
    pub per_frame: Vec<f64>,
    /// The smallest and largest of `per_frame`.
    pub min: f64,
    /// See `min`.
    pub max: f64,
    /// The share of windows whose T* from this region's radii is at most
    /// the real trustworthy length (conservative).
    pub t_star_conservative: f64,
    /// Mean T* from these radii, ms.
    pub t_star_mean_ms: f64,
    /// The sensor noise (m) the conformal factors were calibrated at;
    /// `None` for λσ.
    pub calibrated_noise_m: Option<f64>,
}

/// The conformal regions' coverage (every level of `cal`) beside λσ's, per
/// predicted frame, on the records whose D is below `umd_threshold`, with
/// T* from each region's radii against `e_max`; also the windows used.
pub fn region_coverage(
    records: &[WindowRecord],
    cal: Option<&ConformalCalibration>,
    lambda: f64,
    e_max: f64,
    umd_threshold: Option<f64>,
    step_ms: f64,
) -> (usize, Vec<RegionCoverage>) {
    let rs: Vec<(&[f64], &[f64], usize)> = records
        .iter()
        .filter(|r| match (umd_threshold, r.d) {
            (Some(t), Some(d)) => d < t,
            _ => true,
        })
        .filter_map(|r| Some((r.oms_scores.as_deref()?, r.oms_sigma.as_deref()?, r.t_real?)))
        .collect();
    let frames = rs.first().map_or(0, |r| r.0.len());
    let region = |name: String,
                  target: Option<f64>,
                  calibrated_noise_m: Option<f64>,
                  factor: &dyn Fn(usize) -> f64| {
        let per_frame: Vec<f64> = (0..frames)
            .map(|h| {
                rs.iter().filter(|r| r.0[h] <= factor(h)).count() as f64 / rs.len().max(1) as f64
            })
            .collect();
        let t_stars: Vec<usize> = rs
            .iter()
            .map(|r| {
                let radii: Vec<f64> = r.1.iter().enumerate().map(|(h, s)| factor(h) * s).collect();
                conformal::trustworthy_length(&radii, e_max)
            })
            .collect();
        let conservative = t_stars.iter().zip(&rs).filter(|(t, r)| **t <= r.2).count();
        RegionCoverage {
            region: name,
            target,
            min: per_frame.iter().copied().fold(f64::INFINITY, f64::min),
            max: per_frame.iter().copied().fold(0.0, f64::max),
            per_frame,
            t_star_conservative: conservative as f64 / rs.len().max(1) as f64,
            t_star_mean_ms: t_stars.iter().sum::<usize>() as f64 * step_ms / rs.len().max(1) as f64,
            calibrated_noise_m,
        }
    };
    let mut out = Vec::new();
    if let Some(cal) = cal {
        for (a, f) in cal.alphas.iter().zip(&cal.factors) {
            out.push(region(
                format!("conformal alpha = {a}"),
                Some(1.0 - a),
                Some(cal.sensor.noise_m),
                &|h| f.get(h).copied().unwrap_or(f64::INFINITY),
            ));
        }
    }
    out.push(region(
        format!("gaussian lambda = {lambda}"),
        None,
        None,
        &|_| lambda,
    ));
    (rs.len(), out)
}

/// AUROC of separating `positives` (held-out) from `negatives` (trained)
/// by larger D: the probability that a random positive scores above a random
/// negative (ties count half).
pub fn auroc(positives: &[f64], negatives: &[f64]) -> Option<f64> {
    if positives.is_empty() || negatives.is_empty() {
        return None;
    }
    let mut all: Vec<(f64, bool)> = positives
        .iter()
        .map(|&d| (d, true))
        .chain(negatives.iter().map(|&d| (d, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Rank-sum (Mann-Whitney U) with average ranks for ties.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < all.len() {
        let mut j = i;
        while j + 1 < all.len() && all[j + 1].0 == all[i].0 {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        rank_sum += all[i..=j].iter().filter(|x| x.1).count() as f64 * avg;
        i = j + 1;
    }
    let (np, nn) = (positives.len() as f64, negatives.len() as f64);
    Some((rank_sum - np * (np + 1.0) / 2.0) / (np * nn))
}

/// A two-frame record for tests: the three errors per frame, D and the
/// conformal score both `d`, σ 1 cm.
#[cfg(test)]
pub(crate) fn test_record(
    action: &str,
    subaction: u32,
    mean: f64,
    oms: f64,
    any: f64,
    d: f64,
) -> WindowRecord {
    WindowRecord {
        subject: "S11".into(),
        action: action.into(),
        subaction,
        first_predicted: 50,
        err_mean: vec![mean; 2],
        err_oms: Some(vec![oms; 2]),
        err_any: Some(vec![any; 2]),
        d: Some(d),
        t_star: None,
        t_real: None,
        covered: None,
        coords: 0,
        nll_sum: None,
        sigma_mean: None,
        oms_scores: Some(vec![d; 2]),
        oms_sigma: Some(vec![0.01; 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auroc_of_separated_and_equal_sets() {
        assert_eq!(auroc(&[3.0, 4.0], &[1.0, 2.0]), Some(1.0));
        assert_eq!(auroc(&[1.0, 2.0], &[3.0, 4.0]), Some(0.0));
        assert_eq!(auroc(&[1.0], &[1.0]), Some(0.5));
        assert_eq!(auroc(&[], &[1.0]), None);
    }

    fn rec(action: &str, mean: f64, oms: f64, any: f64, d: f64) -> WindowRecord {
        test_record(action, 1, mean, oms, any, d)
    }

    #[test]
    fn a_region_covers_the_windows_whose_score_is_within_its_factor() {
        // Scores 1..=4 on two frames; t_real 2 frames.
        let mut rs: Vec<WindowRecord> = (1..=4)
            .map(|k| rec("walking", 0.0, 0.0, 0.0, k as f64))
            .collect();
        for r in &mut rs {
            r.t_real = Some(2);
        }
        let (n, regions) = region_coverage(&rs, None, 2.5, 0.2, None, 40.0);
        assert_eq!(n, 4);
        assert_eq!(regions.len(), 1);
        assert_eq!(regions[0].per_frame, vec![0.5, 0.5]);
        // λ|σ| = 0.025 < 0.2: T* = 2 frames, never past the real 2.
        assert_eq!(
            (regions[0].t_star_conservative, regions[0].t_star_mean_ms),
            (1.0, 80.0)
        );
        // The UMD keeps D < 3.5 (here d is the score too): 3 windows.
        let (n, regions) = region_coverage(&rs, None, 2.5, 0.2, Some(3.5), 40.0);
        assert_eq!(n, 3);
        assert!((regions[0].per_frame[0] - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn tables_score_the_chosen_prediction_on_accepted_windows() {
        let records = [
            rec("walking", 0.1, 0.2, 0.3, 0.01),
            rec("walking", 0.3, 0.4, 0.5, 0.5),
            rec("eating", 0.2, 0.1, 0.4, 0.01),
        ];
        let h = [40, 80];
        let mean = table(&records, &h, Scored::Mean, None);
        // Per action first (walking 0.2, eating 0.2), then over actions.
        assert!((mean.mean[0] - 0.2).abs() < 1e-12);
        let umd = table(&records, &h, Scored::Mean, Some(0.1));
        assert_eq!(umd.counts[0], ("walking".into(), 2, 1));
        assert!((umd.mean[1] - 0.15).abs() < 1e-12);
        let oms = table(&records, &h, Scored::Oms, Some(0.1));
        assert!((oms.mean[0] - 0.15).abs() < 1e-12);
        let any = table(&records, &h, Scored::AnySample, Some(0.1));
        assert!((any.mean[0] - 0.35).abs() < 1e-12);
    }

    #[test]
    fn gaussian_coverage_expectations() {
        assert!((expected_coverage(1.0) - 0.6827).abs() < 1e-3);
        assert!((expected_coverage(1.28) - 0.7995).abs() < 1e-3);
        assert!((expected_coverage(3.0) - 0.9973).abs() < 1e-3);
    }
}
