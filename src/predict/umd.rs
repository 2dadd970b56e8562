//! The unseen motion detector (UMD): the epistemic uncertainty of an
//! observation, D(x_p), is the variance over MC-dropout samples of the
//! predicted means (the paper's Eq. 1), and an observation is accepted when
//! D(x_p) < D_thd, the 95th percentile of D over the training windows.
//!
//! Reduction to one number (the paper does not say): Eq. 1 gives a variance
//! per coordinate, joint and future frame; D(x_p) is the mean over the
//! predicted frames and joints of the summed variance of the three
//! coordinates (the trace of each joint's 3×3 sample covariance), in m². It
//! is the mean squared distance of a sample's joint from the samples' mean
//! joint, which weighs every joint and frame alike.
//!
//! That global reduction lets the root's travel dominate: a walker's
//! sampled futures spread along the walk, so walkers read as "unseen"
//! even on clean data. The [`UmdReduction::RootRelative`] reduction splits D
//! into the variance of the pose relative to each sample's own root and the
//! variance of the root relative to how far it is predicted to travel,
//! divides each by its median over the calibration windows, and adds them:
//! neither term can swamp the other, an unfamiliar pose counts as much as an
//! unfamiliar path, and travelling far is not in itself unfamiliar.

use serde::{Deserialize, Serialize};

use super::Prediction;
use super::conformal::{ConformalCalibration, frame_scores};
use super::input::SensorModel;
use super::sigma_cal::{SigmaCalibration, coordinate_terms, coverage, fit_scale};
use super::uq_eval::expected_coverage;
use crate::motion::Motion;

/// D(x_p) of a set of sampled means (see the module docs), m². Zero for a
/// single sample.
///
/// # Panics
/// If `samples` is empty or they differ in shape (a predictor bug).
pub fn epistemic_variance(samples: &[Motion]) -> f64 {
    let per_frame = epistemic_per_frame(samples);
    per_frame.iter().sum::<f64>() / per_frame.len().max(1) as f64
}

/// The per-frame form of D: for each predicted frame, the mean over joints of
/// the trace of the joint's sample covariance (m²).
pub fn epistemic_per_frame(samples: &[Motion]) -> Vec<f64> {
    let first = &samples[0];
    let (frames, joints) = (first.frames(), first.joints());
    let n = samples.len() as f64;
    let mut out = vec![0.0; frames];
    for (t, slot) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for j in 0..joints {
            let idx = t * joints + j;
            let mean = samples
                .iter()
                .map(|s| s.positions()[idx])
                .sum::<nalgebra::Vector3<f64>>()
                / n;
            let second = samples
                .iter()
                .map(|s| s.positions()[idx].norm_squared())
                .sum::<f64>()
                / n;
            // E[x²] - E[x]², per the paper's Eq. 1, summed over the coordinates.
            acc += (second - mean.norm_squared()).max(0.0);
        }
        *slot = acc / joints as f64;
    }
    out
}

/// D(x_p) of a prediction (its samples are the per-sample means).
pub fn prediction_variance(prediction: &Prediction) -> f64 {
    epistemic_variance(&prediction.samples)
}

/// The two parts of D: the variance of the pose relative to each sample's
/// root (joint 0), m², and the root's variance relative to its predicted
/// travel ([`ROOT_TRAVEL_FLOOR_M`]), dimensionless.
pub fn pose_and_root_variance(samples: &[Motion]) -> (f64, f64) {
    let joints = samples[0].joints();
    let relative: Vec<Motion> = samples
        .iter()
        .map(|s| {
            let positions = s
                .positions()
                .chunks(joints)
                .flat_map(|frame| frame[1..].iter().map(move |p| p - frame[0]))
                .collect();
            Motion::new(joints - 1, positions)
        })
        .collect();
    let roots: Vec<Motion> = samples
        .iter()
        .map(|s| Motion::new(1, s.positions().iter().step_by(joints).copied().collect()))
        .collect();
    let travel = mean_root_travel_sq(&roots);
    let floor = ROOT_TRAVEL_FLOOR_M * ROOT_TRAVEL_FLOOR_M;
    (
        epistemic_variance(&relative),
        epistemic_variance(&roots) / (travel + floor),
    )
}

/// The root term of the root-relative reduction is the root's variance
/// relative to its squared predicted travel plus this floor squared, m: a
/// walker's futures spread along a long path without being unseen, while a
/// person standing still is judged on the absolute spread. Chosen on S11
/// (`safehri eval --umd --noise-m 0.01 --protocol mao256`, 5 mm-calibrated
/// model): with 0.3 m the UMD rejects 4.9% of all windows and 0% of
/// walking's; 0.1 m rejected 5.6% (walkingdog 35%); the root variance
/// without the travel rejected 10.0% (walking 57%).
pub const ROOT_TRAVEL_FLOOR_M: f64 = 0.3;

/// Mean over predicted frames of the squared distance of the samples' mean
/// root from its first predicted position, m².
fn mean_root_travel_sq(roots: &[Motion]) -> f64 {
    let n = roots.len() as f64;
    let frames = roots[0].frames();
    let mean = |t: usize| {
        roots
            .iter()
            .map(|r| r.positions()[t])
            .sum::<nalgebra::Vector3<f64>>()
            / n
    };
    let first = mean(0);
    (0..frames)
        .map(|t| (mean(t) - first).norm_squared())
        .sum::<f64>()
        / frames.max(1) as f64
}

/// How D(x_p) is reduced to the one number the threshold is compared with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum UmdReduction {
    /// [`epistemic_variance`] of the global-frame positions (the first
    /// releases' reduction).
    #[default]
    Global,
    /// [`pose_and_root_variance`]'s parts, each divided by its median over
    /// the calibration windows, summed (dimensionless).
    RootRelative {
        /// Median pose variance over the calibration windows, m².
        pose_scale_m2: f64,
        /// Median travel-relative root variance over the calibration
        /// windows (dimensionless; the name keeps the file format).
        root_scale_m2: f64,
    },
}

impl UmdReduction {
    /// D(x_p) of `prediction` under this reduction (0 for one sample).
    pub fn score(&self, prediction: &Prediction) -> f64 {
        match *self {
            UmdReduction::Global => prediction_variance(prediction),
            UmdReduction::RootRelative { .. } => {
                self.combine(pose_and_root_variance(&prediction.samples))
            }
        }
    }

    /// D from its parts: the global variance alone (`(D, 0)`), or the
    /// pose and root parts of [`pose_and_root_variance`] over their scales.
    fn combine(&self, (a, b): (f64, f64)) -> f64 {
        match *self {
            UmdReduction::Global => a,
            UmdReduction::RootRelative {
                pose_scale_m2,
                root_scale_m2,
            } => a / pose_scale_m2 + b / root_scale_m2,
        }
    }
}

/// The paper's threshold: with the M values sorted ascending, D_([0.95 M])
/// (1-based index, rounded, clamped to 1..=M). `None` for no values.
pub fn percentile_threshold(values: &[f64], quantile: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let m = v.len();
    let k = ((quantile * m as f64).round() as usize).clamp(1, m);
    Some(v[k - 1])
}

/// Whether an observation with epistemic uncertainty `d` is accepted.
pub fn accepts(d: f64, threshold: f64) -> bool {
    d < threshold
}

/// A model's calibrated UMD threshold, stored in its metadata by
/// `safehri calibrate`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UmdCalibration {
    /// D_thd, m².
    pub threshold: f64,
    /// The quantile used (0.95 in the paper).
    pub quantile: f64,
    /// Training windows D was computed on.
    pub windows: usize,
    /// Window stride, frames.
    pub stride: usize,
    /// MC samples per window.
    pub samples: usize,
    /// Seed of the masks.
    pub seed: u64,
    /// Subjects of the windows.
    pub subjects: Vec<String>,
    /// Actions of the windows.
    pub actions: Vec<String>,
    /// How D is reduced to one number, in words.
    pub reduction: String,
    /// Median D over the windows, for reference.
    pub median: f64,
    /// The reduction with its scales (absent in older files: the global one).
    #[serde(default)]
    pub score: UmdReduction,
    /// Predicted frames D was computed over (absent in older files: the
    /// model's own horizon). The runner refuses another horizon.
    #[serde(default)]
    pub frames: Option<usize>,
    /// The sensor noise and filter of the calibration windows (absent in
    /// older files: clean windows, no filter).
    #[serde(default)]
    pub sensor: SensorModel,
}

/// The global reduction, in words.
pub const REDUCTION: &str = "mean over predicted frames and joints of the trace of each joint's sample covariance of the predicted means (m^2)";

/// The root-relative reduction, in words.
pub const ROOT_RELATIVE_REDUCTION: &str = "root-relative pose variance / its calibration median + root variance / (mean squared root travel + 0.3^2 m^2) / its calibration median (variances: mean over predicted frames and joints of the trace of the sample covariance of the predicted means)";

/// What `safehri calibrate` computes D over.
#[derive(Clone, Debug)]
pub struct CalibrateConfig {
    /// Subjects (the model's training subjects).
    pub subjects: Vec<String>,
    /// Actions (the model's training actions).
    pub actions: Vec<String>,
    /// Root convention of the data.
    pub frame: crate::motion::FrameConvention,
    /// Observed frames.
    pub observed: usize,
    /// Predicted frames.
    pub predicted: usize,
    /// Stride between windows, frames.
    pub stride: usize,
    /// At most this many windows (evenly spaced over all of them).
    pub max_windows: usize,
    /// MC samples per window.
    pub samples: usize,
    /// Seed of the masks.
    pub seed: u64,
    /// Quantile (0.95).
    pub quantile: f64,
    /// The sensor noise and filter the windows are observed through (as
    /// the runner observes people).
    pub sensor: SensorModel,
    /// Reduce D root-relatively ([`UmdReduction::RootRelative`]) rather
    /// than globally.
    pub root_relative: bool,
    /// Further sensor noises, m: the conformal factors are also fitted on
    /// the same windows read with each (same filter), under the threshold
    /// and σ factor fitted through `sensor` (the runner's).
    pub conformal_noises_m: Vec<f64>,
}

/// Computes D(x_p) over training windows and its quantile: the UMD
/// threshold, with the D values.
pub fn calibrate(
    source: &dyn crate::motion::MotionSource,
    predictor: &dyn super::Predictor,
    cfg: &CalibrateConfig,
) -> Result<Calibration, super::eval::EvalError> {
    use rayon::prelude::*;
    if cfg.samples < 2 {
        return Err(super::eval::EvalError::Config(format!(
            "calibrate: D(x_p) is the variance over MC-dropout samples: {} sample(s) give D = 0 and a threshold of 0, which would reject every observation; use --samples 2 or more (64 by default)",
            cfg.samples
        )));
    }
    // The runner's people are the 17-joint set; a learned model says its own.
    let joint_set = predictor
        .joint_set()
        .unwrap_or(crate::motion::JointSet::J17);
    if cfg.root_relative && joint_set != crate::motion::JointSet::J17 {
        return Err(super::eval::EvalError::Config(format!(
            "calibrate: the root-relative reduction measures the pose from the root, joint 0 of the 17-joint set; {} predicts the {joint_set}-joint set, which has no root: use --reduction global",
            predictor.name()
        )));
    }
    let (seqs, _missing) = super::fmp::data::load_sequences(
        source,
        &cfg.subjects,
        &cfg.actions,
        cfg.frame,
        joint_set,
    )?;
    let all = super::fmp::data::windows(&seqs, cfg.observed + cfg.predicted, cfg.stride);
    if all.is_empty() {
        return Err(super::eval::EvalError::Config(format!(
            "calibrate: no windows of {} frames for subjects {} and actions {} in {}",
            cfg.observed + cfg.predicted,
            cfg.subjects.join(","),
            cfg.actions.join(","),
            source.describe()
        )));
    }
    let refs: Vec<_> = if all.len() > cfg.max_windows && cfg.max_windows > 0 {
        (0..cfg.max_windows)
            .map(|i| all[i * all.len() / cfg.max_windows])
            .collect()
    } else {
        all
    };
    // Per window: (pose, root) variance, the σ-fit terms (only where the σ
    // factor is fitted: `sigma_terms`) and the conformal scores of the OMS
    // sample (on the network's own σ).
    type WindowParts = ((f64, f64), Vec<[f32; 3]>, Option<Vec<f64>>);
    let pass = |sensor: &SensorModel, sigma_terms: bool| -> Result<Vec<WindowParts>, _> {
        refs.par_iter()
            .enumerate()
            .map(|(i, r)| {
                let data = &seqs[r.sequence].data;
                let joints = joint_set.len();
                let c = 3 * joints;
                let frames = |range: std::ops::Range<usize>| -> Motion {
                    let positions = data[range.start * c..range.end * c]
                        .chunks(3)
                        .map(|v| nalgebra::Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64))
                        .collect();
                    Motion::new(joints, positions)
                };
                let seed = super::fmp::masks::sample_seed(cfg.seed, i as u64);
                let observed = sensor.observe(&frames(r.start..r.start + cfg.observed), seed);
                let truth = frames(r.start + cfg.observed..r.start + cfg.observed + cfg.predicted);
                let req = super::PredictRequest {
                    frames: cfg.predicted,
                    samples: cfg.samples,
                    seed,
                };
                predictor.predict(&observed, &req).map(|p| {
                    let parts = if cfg.root_relative {
                        pose_and_root_variance(&p.samples)
                    } else {
                        (prediction_variance(&p), 0.0)
                    };
                    let scores = super::oms::select(&p, &super::oms::OmsConfig::default())
                        .and_then(|pick| {
                            let sigma = &p.sigma.as_ref()?[pick.index];
                            Some(frame_scores(&p.samples[pick.index], sigma, &truth))
                        });
                    let terms = if sigma_terms {
                        coordinate_terms(&p, &truth)
                    } else {
                        Vec::new()
                    };
                    (parts, terms, scores)
                })
            })
            .collect::<Result<_, _>>()
    };
    let per_window = pass(&cfg.sensor, true)?;
    let mut parts: Vec<(f64, f64)> = Vec::with_capacity(per_window.len());
    let mut scores: Vec<Option<Vec<f64>>> = Vec::with_capacity(per_window.len());
    let mut terms: Vec<[f32; 3]> = Vec::new();
    for (p, t, s) in per_window {
        parts.push(p);
        terms.extend(t);
        scores.push(s);
    }
    let median_of = |v: Vec<f64>| percentile_threshold(&v, 0.5).unwrap_or(0.0);
    let score = if cfg.root_relative {
        let pose_scale_m2 = median_of(parts.iter().map(|p| p.0).collect());
        let root_scale_m2 = median_of(parts.iter().map(|p| p.1).collect());
        if !(pose_scale_m2 > 0.0 && root_scale_m2 > 0.0) {
            return Err(super::eval::EvalError::Config(format!(
                "calibrate: the median pose or root variance over {} windows is 0 (pose {pose_scale_m2:e}, root {root_scale_m2:e} m^2): is the model deterministic?",
                parts.len()
            )));
        }
        UmdReduction::RootRelative {
            pose_scale_m2,
            root_scale_m2,
        }
    } else {
        UmdReduction::Global
    };
    let d: Vec<f64> = parts.iter().map(|&p| score.combine(p)).collect();
    let threshold = percentile_threshold(&d, cfg.quantile).unwrap_or(0.0);
    let median = percentile_threshold(&d, 0.5).unwrap_or(0.0);
    let sigma = (!terms.is_empty()).then(|| {
        let target = expected_coverage(SIGMA_LAMBDA);
        let scale = fit_scale(&terms, SIGMA_LAMBDA, target);
        SigmaCalibration {
            scale,
            lambda: SIGMA_LAMBDA,
            target,
            coverage_unscaled: coverage(&terms, SIGMA_LAMBDA, 1.0),
            coverage_scaled: coverage(&terms, SIGMA_LAMBDA, scale),
            windows: parts.len(),
            sensor: cfg.sensor,
        }
    });
    // The planner uses a forecast only where the UMD accepts it, and its σ
    // after the factor: the scores of the accepted windows, in those units.
    let fit_accepted = |scores: &[Option<Vec<f64>>], d: &[f64], sensor: SensorModel| match &sigma {
        Some(sc) if scores.iter().all(Option::is_some) => {
            let accepted: Vec<Vec<f64>> = scores
                .iter()
                .zip(d)
                .filter(|(_, d)| **d < threshold)
                .map(|(s, _)| s.iter().flatten().map(|x| x / sc.scale).collect())
                .collect();
            let rejected = d.len() - accepted.len();
            ConformalCalibration::fit(&accepted, rejected, cfg.subjects.clone(), sensor)
        }
        _ => Err("the model gives no σ".to_string()),
    };
    let conformal = fit_accepted(&scores, &d, cfg.sensor);
    let mut conformal_by_noise = Vec::with_capacity(cfg.conformal_noises_m.len());
    for &noise_m in &cfg.conformal_noises_m {
        let sensor = SensorModel {
            noise_m,
            ..cfg.sensor
        };
        let (d, scores): (Vec<f64>, Vec<_>) = pass(&sensor, false)?
            .into_iter()
            .map(|(p, _, s)| (score.combine(p), s))
            .unzip();
        conformal_by_noise.push(fit_accepted(&scores, &d, sensor));
    }
    Ok(Calibration {
        conformal,
        conformal_by_noise,
        umd: UmdCalibration {
            threshold,
            quantile: cfg.quantile,
            windows: d.len(),
            stride: cfg.stride,
            samples: cfg.samples,
            seed: cfg.seed,
            subjects: cfg.subjects.clone(),
            actions: cfg.actions.clone(),
            reduction: if cfg.root_relative {
                ROOT_RELATIVE_REDUCTION.into()
            } else {
                REDUCTION.into()
            },
            median,
            score,
            frames: Some(cfg.predicted),
            sensor: cfg.sensor,
        },
        d,
        sigma,
    })
}

/// λ of the interval the σ factor is fitted at: the OMS's and the
/// planner's default λ.
pub const SIGMA_LAMBDA: f64 = 1.28;

/// What `safehri calibrate` measures on the training windows.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The UMD threshold and reduction.
    pub umd: UmdCalibration,
    /// D of every window.
    pub d: Vec<f64>,
    /// The σ factor (None for a model without σ).
    pub sigma: Option<SigmaCalibration>,
    /// The conformal factors on the OMS sample's σ, or why there are none
    /// (no σ, too few windows).
    pub conformal: Result<ConformalCalibration, String>,
    /// The conformal factors of each of [`CalibrateConfig::conformal_noises_m`],
    /// in order, or why there are none.
    pub conformal_by_noise: Vec<Result<ConformalCalibration, String>>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn variance_of_hand_made_samples() {
        // Two samples, one joint, one frame, at x = 0 and x = 2: variance 1.
        let a = Motion::new(1, vec![Vector3::new(0.0, 0.0, 0.0)]);
        let b = Motion::new(1, vec![Vector3::new(2.0, 0.0, 0.0)]);
        assert!((epistemic_variance(&[a.clone(), b]) - 1.0).abs() < 1e-12);
        assert_eq!(epistemic_variance(&[a.clone(), a]), 0.0);
    }

    /// `frames` frames of two joints: the root at `root(t)`, the other
    /// joint 0.5 m above it plus `lift`.
    fn person(frames: usize, root: impl Fn(usize) -> Vector3<f64>, lift: f64) -> Motion {
        let positions = (0..frames)
            .flat_map(|t| [root(t), root(t) + Vector3::new(0.0, 0.0, 0.5 + lift)])
            .collect();
        Motion::new(2, positions)
    }

    #[test]
    fn the_root_relative_parts_separate_pose_from_path() {
        // Two futures of one pose shifted sideways by 0.2 m: no pose
        // variance, all of it in the root.
        let a = person(10, |_| Vector3::zeros(), 0.0);
        let b = person(10, |_| Vector3::new(0.0, 0.2, 0.0), 0.0);
        let (pose, root) = pose_and_root_variance(&[a, b]);
        assert!(pose.abs() < 1e-15, "{pose}");
        // Variance 0.01 m² over a path that does not travel: 0.01 / 0.3².
        let floor = ROOT_TRAVEL_FLOOR_M * ROOT_TRAVEL_FLOOR_M;
        assert!((root - 0.01 / floor).abs() < 1e-12, "{root}");
        // The same spread on a 2 s walk at 1.2 m/s counts for less.
        let walk = |dy: f64| move |t: usize| Vector3::new(1.2 * t as f64 / 25.0, dy, 0.0);
        let (_, walking) =
            pose_and_root_variance(&[person(50, walk(0.0), 0.0), person(50, walk(0.2), 0.0)]);
        assert!(walking < 0.5 * root, "{walking} against {root}");
        // Two poses on one path: all pose variance.
        let (pose, root) = pose_and_root_variance(&[
            person(10, |_| Vector3::zeros(), 0.0),
            person(10, |_| Vector3::zeros(), 0.2),
        ]);
        assert!(
            (pose - 0.01 / 1.0).abs() < 1e-12 && root == 0.0,
            "{pose} {root}"
        );
        // The reduction adds the parts over their scales.
        let p = Prediction {
            samples: vec![
                person(10, |_| Vector3::zeros(), 0.0),
                person(10, |_| Vector3::new(0.0, 0.2, 0.0), 0.2),
            ],
            sigma: None,
        };
        let (pose, root) = pose_and_root_variance(&p.samples);
        let r = UmdReduction::RootRelative {
            pose_scale_m2: 0.5,
            root_scale_m2: 4.0,
        };
        assert!((r.score(&p) - (pose / 0.5 + root / 4.0)).abs() < 1e-12);
        assert_eq!(UmdReduction::Global.score(&p), prediction_variance(&p));
    }

    #[test]
    fn threshold_is_the_rounded_rank() {
        let v: Vec<f64> = (1..=20).map(|x| x as f64).collect();
        assert_eq!(percentile_threshold(&v, 0.95), Some(19.0));
        assert_eq!(percentile_threshold(&[], 0.95), None);
        assert!(accepts(18.9, 19.0) && !accepts(19.0, 19.0));
    }
}
