//! Conformal inflation: per predicted frame, a factor on the selected
//! sample's σ whose region holds the true future with a chosen probability,
//! whatever the error distribution (split conformal prediction; Lindemann
//! et al. 2023, "Safe planning in dynamic environments using conformal
//! prediction").
//!
//! The nonconformity score of a window at frame `h` is the largest over the
//! 17 joints of `‖x − x̂‖ / σ`: the true joint's distance from the OMS
//! sample's joint in units of that joint's σ (the norm of its three
//! coordinate σs, the planner's per-joint σ). On `n` calibration windows
//! the model never trained on, the `⌈(n + 1)(1 − α)⌉`-th smallest score
//! `q_h` makes the region "every joint within `q_h σ` of the sample" hold
//! the truth at frame `h` with probability at least `1 − α` for a new
//! window from the same distribution (exchangeability). The planner
//! inflates each capsule by `q_h σ` instead of `λσ`, and T* is the longest
//! run of frames with `q_h σ_h < e_max`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::input::SensorModel;
use crate::motion::{JointSet, Motion};

/// The miscoverage levels `safehri calibrate` fits (a scenario's
/// `predictor.alpha` is one of them).
pub const ALPHAS: [f64; 5] = [0.01, 0.02, 0.05, 0.10, 0.20];

/// The score, in words (stored with the calibration).
pub const SCORE: &str = "largest over the 17 joints of |x - x_hat| / sigma, x_hat the OMS sample's joint and sigma the norm of its three coordinate sigmas (after the sigma factor), per predicted frame";

/// The fitted factors of one model, stored in its metadata.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConformalCalibration {
    /// What is scored ([`SCORE`]).
    pub score: String,
    /// The miscoverage levels α.
    pub alphas: Vec<f64>,
    /// Per α, per predicted frame (from the observation), the factor on σ.
    pub factors: Vec<Vec<f64>>,
    /// Calibration windows (the ones the UMD accepted: the planner uses a
    /// forecast only then).
    pub windows: usize,
    /// Windows the UMD rejected (left out).
    pub rejected: usize,
    /// Subjects of the calibration windows.
    pub subjects: Vec<String>,
    /// The sensor the windows were observed through.
    pub sensor: SensorModel,
}

impl ConformalCalibration {
    /// Fits the factors of every α in [`ALPHAS`] that the windows allow
    /// (`⌈(n + 1)(1 − α)⌉ ≤ n`) on `scores` (one row of per-frame scores
    /// per window, all of one length). Errors when they allow none, or a
    /// score is not a number.
    pub fn fit(
        scores: &[Vec<f64>],
        rejected: usize,
        subjects: Vec<String>,
        sensor: SensorModel,
    ) -> Result<Self, String> {
        let frames = scores.first().map_or(0, Vec::len);
        if frames == 0 || scores.iter().any(|s| s.len() != frames) {
            return Err(format!(
                "conformal calibration needs scores of one length on every window ({} windows)",
                scores.len()
            ));
        }
        if scores.iter().flatten().any(|s| s.is_nan()) {
            return Err("a conformal score is not a number (a σ of 0?)".into());
        }
        let alphas: Vec<f64> = ALPHAS
            .iter()
            .copied()
            .filter(|&a| min_windows(a) <= scores.len())
            .collect();
        if alphas.is_empty() {
            let largest = ALPHAS[ALPHAS.len() - 1];
            return Err(format!(
                "{} calibration windows are too few for any level: α = {largest} needs {}",
                scores.len(),
                min_windows(largest)
            ));
        }
        let mut factors = vec![Vec::with_capacity(frames); alphas.len()];
        for h in 0..frames {
            let mut column: Vec<f64> = scores.iter().map(|s| s[h]).collect();
            column.sort_by(f64::total_cmp);
            for (a, &alpha) in alphas.iter().enumerate() {
                let q =
                    conformal_quantile(&column, alpha).expect("the level's windows were counted");
                factors[a].push(q);
            }
        }
        Ok(ConformalCalibration {
            score: SCORE.into(),
            alphas,
            factors,
            windows: scores.len(),
            rejected,
            subjects,
            sensor,
        })
    }

    /// The factors at `alpha` (one of the calibrated levels).
    pub fn factors_at(&self, alpha: f64) -> Option<&[f64]> {
        self.alphas
            .iter()
            .position(|&a| (a - alpha).abs() < 1e-12)
            .map(|i| self.factors[i].as_slice())
    }
}

/// The calibration [`pick`] chose for a sensor noise, and whether it was
/// calibrated at exactly that noise.
#[derive(Clone, Copy, Debug)]
pub struct Picked<'a> {
    /// The calibration.
    pub calibration: &'a ConformalCalibration,
    /// False when it was calibrated at a larger noise (no calibration at
    /// the asked one).
    pub exact: bool,
}

/// The calibration of `calibrations` for people read with `noise_m` of
/// sensor noise: the one calibrated at that noise (within 1e-9 m), else the
/// least noisy one above it (its reads are worse than the asked ones, so
/// its first frames' regions are wider). Errors, naming the calibrated
/// noises, when every one is below `noise_m`: a region calibrated on
/// cleaner reads than the planner gets undercovers (measured: 78% at 20 mm
/// on factors of 5 mm reads, docs/prediction.md).
pub fn pick<'a>(
    calibrations: &[&'a ConformalCalibration],
    noise_m: f64,
) -> Result<Picked<'a>, String> {
    if let Some(c) = calibrations
        .iter()
        .find(|c| (c.sensor.noise_m - noise_m).abs() <= 1e-9)
    {
        return Ok(Picked {
            calibration: c,
            exact: true,
        });
    }
    calibrations
        .iter()
        .filter(|c| c.sensor.noise_m > noise_m)
        .min_by(|a, b| a.sensor.noise_m.total_cmp(&b.sensor.noise_m))
        .map(|c| Picked {
            calibration: c,
            exact: false,
        })
        .ok_or_else(|| {
            let noises: Vec<String> = calibrations
                .iter()
                .map(|c| format!("{} m", c.sensor.noise_m))
                .collect();
            format!(
                "no conformal calibration at a sensor noise of {noise_m} m or more (calibrated at: {}); run `safehri calibrate --conformal-noise-m {noise_m}` on the model",
                if noises.is_empty() { "none".to_string() } else { noises.join(", ") }
            )
        })
}

/// The fewest windows for which level `alpha` has a finite quantile.
pub fn min_windows(alpha: f64) -> usize {
    ((1.0 - alpha) / alpha).ceil() as usize
}

/// The split-conformal quantile of `sorted` (ascending) at miscoverage
/// `alpha`: its `⌈(n + 1)(1 − α)⌉`-th smallest value, `None` when that rank
/// exceeds `n` (the region would have to be unbounded).
pub fn conformal_quantile(sorted: &[f64], alpha: f64) -> Option<f64> {
    let n = sorted.len();
    // A hair below an integer rank is that rank.
    let rank = (((n + 1) as f64) * (1.0 - alpha) - 1e-9).ceil().max(1.0) as usize;
    (rank <= n).then(|| sorted[rank - 1])
}

/// The joints of a prediction with `joints` joints that the score reads:
/// [`JointSet::J17`] of a 32-joint one (what the planner reads), every
/// joint of any other (the runner's 17; a 22-joint literature model's own).
fn planner_joints(joints: usize) -> Vec<usize> {
    if joints == crate::motion::skeleton::JOINT_COUNT {
        JointSet::J17.indices().to_vec()
    } else {
        (0..joints).collect()
    }
}

/// The score of every predicted frame of `sample` (with its per-coordinate
/// `sigma`, frame-major) against `truth` (same joints): see the module docs.
/// A joint whose σ is 0 scores infinity unless it is exact.
pub fn frame_scores(sample: &Motion, sigma: &[Vector3<f64>], truth: &Motion) -> Vec<f64> {
    let joints = sample.joints();
    let idx = planner_joints(joints);
    (0..sample.frames().min(truth.frames()))
        .map(|t| {
            idx.iter()
                .map(|&j| {
                    let k = t * joints + j;
                    let e = (truth.positions()[k] - sample.positions()[k]).norm();
                    let s = sigma[k].norm();
                    if e == 0.0 { 0.0 } else { e / s }
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Per frame, the mean over the scored joints of a sample's joint σ (the
/// norm of each joint's per-coordinate `sigma`, `joints` per frame).
pub fn mean_sigma(sigma: &[Vector3<f64>], joints: usize) -> Vec<f64> {
    let idx = planner_joints(joints);
    sigma
        .chunks(joints)
        .map(|frame| idx.iter().map(|&j| frame[j].norm()).sum::<f64>() / idx.len() as f64)
        .collect()
}

/// Per frame, `factor[h]` times [`mean_sigma`]: the region's mean radius,
/// which T* holds against e_max.
pub fn mean_radii(sigma: &[Vector3<f64>], joints: usize, factors: &[f64]) -> Vec<f64> {
    mean_sigma(sigma, joints)
        .into_iter()
        .zip(factors)
        .map(|(s, f)| f * s)
        .collect()
}

/// T* of conformal radii: the number of leading frames whose mean radius is
/// below `e_max`.
pub fn trustworthy_length(mean_radii: &[f64], e_max: f64) -> usize {
    mean_radii.iter().take_while(|&&r| r < e_max).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quantile_is_the_rank_that_guarantees_the_level() {
        let sorted: Vec<f64> = (1..=19).map(f64::from).collect();
        // n = 19, α = 0.05: rank ⌈20 · 0.95⌉ = 19.
        assert_eq!(conformal_quantile(&sorted, 0.05), Some(19.0));
        // α = 0.1: rank 18.
        assert_eq!(conformal_quantile(&sorted, 0.1), Some(18.0));
        // n = 18 is too few for α = 0.05.
        assert_eq!(conformal_quantile(&sorted[..18], 0.05), None);
        assert_eq!(min_windows(0.05), 19);
        assert_eq!(min_windows(0.01), 99);
    }

    #[test]
    fn exchangeable_scores_are_covered_at_the_level_on_average() {
        // Heavy-tailed scores (Pareto, shape 2). Over calibration sets of
        // n = 499, split conformal covers ⌈500 · 0.95⌉ / 500 = 95% in
        // expectation; the mean over 60 sets and 2000 test scores each is
        // within 0.6 points of it (about 4 standard errors).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut draw = || -> f64 { rng.random::<f64>().max(1e-12).powf(-0.5) };
        let mut coverages = Vec::new();
        for _ in 0..60 {
            let cal: Vec<Vec<f64>> = (0..499).map(|_| vec![draw()]).collect();
            let c = ConformalCalibration::fit(&cal, 0, vec![], SensorModel::default()).unwrap();
            let q = c.factors_at(0.05).unwrap()[0];
            let inside = (0..2000).filter(|_| draw() <= q).count();
            coverages.push(inside as f64 / 2000.0);
        }
        let mean = coverages.iter().sum::<f64>() / coverages.len() as f64;
        assert!((mean - 0.95).abs() < 0.006, "{mean}");
        assert!(
            ConformalCalibration::fit(&vec![vec![1.0]; 499], 0, vec![], SensorModel::default())
                .unwrap()
                .factors_at(0.5)
                .is_none()
        );
    }

    #[test]
    fn a_score_is_the_worst_joint_in_sigmas() {
        let sample = Motion::new(17, vec![Vector3::zeros(); 17]);
        let mut truth_pos = vec![Vector3::zeros(); 17];
        truth_pos[3] = Vector3::new(0.3, 0.0, 0.0);
        truth_pos[5] = Vector3::new(0.0, 0.1, 0.0);
        let truth = Motion::new(17, truth_pos);
        let mut sigma = vec![Vector3::new(0.1, 0.0, 0.0); 17];
        sigma[3] = Vector3::new(0.0, 0.2, 0.0);
        let s = frame_scores(&sample, &sigma, &truth);
        assert_eq!(s.len(), 1);
        assert!((s[0] - 1.5).abs() < 1e-12, "{s:?}");
        let r = mean_radii(&sigma, 17, &[2.0]);
        assert!((r[0] - 2.0 * (16.0 * 0.1 + 0.2) / 17.0).abs() < 1e-12);
        assert_eq!(trustworthy_length(&[0.1, 0.15, 0.3, 0.1], 0.2), 2);
    }

    #[test]
    fn the_pick_is_the_asked_noise_else_the_least_noisy_above_it() {
        let at = |noise_m: f64| {
            let scores: Vec<Vec<f64>> = (0..40).map(|i| vec![i as f64 + noise_m]).collect();
            let sensor = SensorModel {
                noise_m,
                ..SensorModel::default()
            };
            ConformalCalibration::fit(&scores, 0, vec![], sensor).unwrap()
        };
        let (c5, c10, c20) = (at(0.005), at(0.01), at(0.02));
        let all = [&c5, &c20, &c10];
        let p = pick(&all, 0.01).unwrap();
        assert!(p.exact && p.calibration.sensor.noise_m == 0.01);
        let p = pick(&all, 0.0).unwrap();
        assert!(!p.exact && p.calibration.sensor.noise_m == 0.005);
        let p = pick(&all, 0.012).unwrap();
        assert!(!p.exact && p.calibration.sensor.noise_m == 0.02);
        let e = pick(&all, 0.03).unwrap_err();
        assert!(
            e.contains("0.03 m or more") && e.contains("0.005 m, 0.02 m, 0.01 m"),
            "{e}"
        );
        assert!(pick(&[], 0.0).unwrap_err().contains("calibrated at: none"));
    }

    #[test]
    fn too_few_windows_fit_only_the_levels_they_allow_and_ragged_rows_are_refused() {
        let few: Vec<Vec<f64>> = (0..50).map(|i| vec![i as f64]).collect();
        let c = ConformalCalibration::fit(&few, 0, vec![], SensorModel::default()).unwrap();
        assert_eq!(c.alphas, vec![0.02, 0.05, 0.10, 0.20], "α = 0.01 needs 99");
        assert!(c.factors_at(0.01).is_none());
        let three: Vec<Vec<f64>> = (0..3).map(|i| vec![i as f64]).collect();
        let e = ConformalCalibration::fit(&three, 0, vec![], SensorModel::default()).unwrap_err();
        assert!(e.contains("too few for any level"), "{e}");
        let ragged = vec![vec![1.0], vec![1.0, 2.0]];
        assert!(ConformalCalibration::fit(&ragged, 0, vec![], SensorModel::default()).is_err());
    }
}
