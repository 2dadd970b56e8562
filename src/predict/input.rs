//! The observed window as a predictor sees it: the sensor's position noise
//! (simulated in `eval` and `calibrate` as the runner's sensor makes it) and
//! the causal filter that cleans it before any predictor forms velocities
//! and accelerations from it.
//!
//! The filter is a constant-acceleration Kalman filter per joint coordinate
//! (white-jerk process model, the measurement noise the sensor's σ), run
//! forward over the observed window and smoothed back over it
//! (Rauch–Tung–Striebel). Every frame it uses was observed before the
//! prediction is made, so a controller can run it at replanning time. Why
//! this filter: the predictors difference positions (velocity ×25, acceleration
//! ×625 per frame at 25 fps), so white position noise is what hurts them; a
//! constant-acceleration model keeps a moving joint's velocity and
//! acceleration unbiased, where a moving average would lag a walker.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::motion::{FPS, Motion};

/// The white-jerk spectral density of the filter's process model, m²/s⁵
/// (over 0.1 s a joint's acceleration drifts by √(q·0.1) = 1 m/s²). Tuned
/// on the validation subject S11 (`safehri eval --frame global --predictor
/// constant-velocity --noise-m 0.005`, 400/1000/2000 ms): q = 10 gives
/// 0.105/0.315/0.727 m, against 0.154/0.426/0.942 m unfiltered and
/// 0.077/0.266/0.644 m on clean windows; q = 1, 100, 1000 gave 0.112, 0.111,
/// 0.124 m at 400 ms (at 0.02 m noise q = 10 is within 6% of the best, q = 1).
pub const JERK_DENSITY: f64 = 10.0;

/// One standard normal draw (Box-Muller). Kept rather than a distribution
/// crate's sampler: the suites' baselines rest on this exact stream.
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `motion` with Gaussian noise of standard deviation `sigma_m` added to
/// every coordinate of every joint and frame, drawn from `seed` (the
/// scenario sensor's model, without dropout).
pub fn add_sensor_noise(motion: &Motion, sigma_m: f64, seed: u64) -> Motion {
    if sigma_m <= 0.0 {
        return motion.clone();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5e75_0a15_e000_0000);
    let positions = motion
        .positions()
        .iter()
        .map(|p| {
            p + Vector3::new(
                standard_normal(&mut rng),
                standard_normal(&mut rng),
                standard_normal(&mut rng),
            ) * sigma_m
        })
        .collect();
    Motion::new(motion.joints(), positions)
}

/// The filter run on every observed window before a predictor sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObservationFilter {
    /// The raw observation.
    #[default]
    None,
    /// The constant-acceleration Kalman filter and smoother (module docs),
    /// with the sensor's noise as its measurement noise.
    KalmanCa,
}

impl ObservationFilter {
    /// The name in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ObservationFilter::None => "none",
            ObservationFilter::KalmanCa => "kalman-ca",
        }
    }

    /// Applies the filter to `observed`, whose positions carry noise of
    /// standard deviation `sigma_m` (a filter has nothing to remove at 0).
    pub fn apply(self, observed: &Motion, sigma_m: f64) -> Motion {
        match self {
            ObservationFilter::None => observed.clone(),
            ObservationFilter::KalmanCa if sigma_m <= 0.0 => observed.clone(),
            ObservationFilter::KalmanCa => kalman_ca_smooth(observed, sigma_m, JERK_DENSITY),
        }
    }
}

impl std::str::FromStr for ObservationFilter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(ObservationFilter::None),
            "kalman-ca" => Ok(ObservationFilter::KalmanCa),
            other => Err(format!(
                "unknown observation filter '{other}': expected none or kalman-ca"
            )),
        }
    }
}

/// What the robot's sensor makes of a window in `eval` and `calibrate`:
/// noise of `noise_m` per coordinate (seeded per window from `noise_seed`),
/// then `filter`. The scenario runner's own sensor (which also drops
/// joints) runs the same filter on what it observes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorModel {
    /// Position noise, m (0: clean windows).
    pub noise_m: f64,
    /// Base seed of the noise; each window derives its own.
    pub noise_seed: u64,
    /// The filter run on the noisy window.
    pub filter: ObservationFilter,
}

impl SensorModel {
    /// The window `observed` as the predictor sees it; `window_seed`
    /// identifies the window (mixed with [`SensorModel::noise_seed`]).
    pub fn observe(&self, observed: &Motion, window_seed: u64) -> Motion {
        if self.noise_m <= 0.0 && self.filter == ObservationFilter::None {
            return observed.clone();
        }
        let seed = window_seed ^ self.noise_seed.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let noisy = add_sensor_noise(observed, self.noise_m, seed);
        self.filter.apply(&noisy, self.noise_m)
    }
}

/// The constant-acceleration model at 25 fps: transition `F` and the
/// white-jerk process covariance `Q` for density `q`.
fn model(q: f64) -> (Matrix3<f64>, Matrix3<f64>) {
    let dt = 1.0 / FPS;
    let f = Matrix3::new(1.0, dt, 0.5 * dt * dt, 0.0, 1.0, dt, 0.0, 0.0, 1.0);
    let (d2, d3, d4, d5) = (dt * dt, dt.powi(3), dt.powi(4), dt.powi(5));
    let qm = Matrix3::new(
        d5 / 20.0,
        d4 / 8.0,
        d3 / 6.0,
        d4 / 8.0,
        d3 / 3.0,
        d2 / 2.0,
        d3 / 6.0,
        d2 / 2.0,
        dt,
    ) * q;
    (f, qm)
}

/// Kalman filter and RTS smoother of one coordinate's series `z` with
/// measurement variance `r`.
fn smooth_series(z: &[f64], r: f64, f: &Matrix3<f64>, q: &Matrix3<f64>) -> Vec<f64> {
    let n = z.len();
    if n == 0 {
        return Vec::new();
    }
    // Start at the first measurement, velocity and acceleration unknown.
    let mut x = Vector3::new(z[0], 0.0, 0.0);
    let mut p = Matrix3::from_diagonal(&Vector3::new(r, 4.0, 100.0));
    let mut filtered = Vec::with_capacity(n);
    let mut predicted = Vec::with_capacity(n);
    for (k, &zk) in z.iter().enumerate() {
        let (xp, pp) = if k == 0 {
            (x, p)
        } else {
            (f * x, f * p * f.transpose() + q)
        };
        // H = [1 0 0]: the innovation's variance is P₀₀ + r.
        let s = pp[(0, 0)] + r;
        let gain = pp.column(0) / s;
        x = xp + gain * (zk - xp[0]);
        p = pp - gain * pp.row(0);
        predicted.push((xp, pp));
        filtered.push((x, p));
    }
    let mut out = vec![0.0; n];
    // The smoothed means only: the smoothed covariances are not needed.
    let mut xs = filtered[n - 1].0;
    out[n - 1] = xs[0];
    for k in (0..n - 1).rev() {
        let (xf, pf) = filtered[k];
        let (xp, pp) = predicted[k + 1];
        let Some(inv) = pp.try_inverse() else {
            out[k] = xf[0];
            continue;
        };
        let c = pf * f.transpose() * inv;
        xs = xf + c * (xs - xp);
        out[k] = xs[0];
    }
    out
}

/// Every joint coordinate of `observed` through [`smooth_series`].
fn kalman_ca_smooth(observed: &Motion, sigma_m: f64, q: f64) -> Motion {
    let (frames, joints) = (observed.frames(), observed.joints());
    let (f, qm) = model(q);
    let r = sigma_m * sigma_m;
    let mut positions = observed.positions().to_vec();
    let coordinates = (0..joints).flat_map(|j| (0..3).map(move |c| (j, c)));
    for (j, c) in coordinates {
        let z: Vec<f64> = (0..frames)
            .map(|t| observed.positions()[t * joints + j][c])
            .collect();
        for (t, v) in smooth_series(&z, r, &f, &qm).into_iter().enumerate() {
            positions[t * joints + j][c] = v;
        }
    }
    Motion::new(joints, positions)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A joint on a parabola, 48 frames.
    fn parabola() -> Motion {
        let positions = (0..48)
            .map(|t| {
                let s = t as f64 / FPS;
                Vector3::new(0.3 + 1.2 * s + 0.5 * 2.0 * s * s, -0.4 * s, 1.0)
            })
            .collect();
        Motion::new(1, positions)
    }

    fn rms(a: &Motion, b: &Motion) -> f64 {
        let n = a.positions().len() as f64;
        (a.positions()
            .iter()
            .zip(b.positions())
            .map(|(x, y)| (x - y).norm_squared())
            .sum::<f64>()
            / n)
            .sqrt()
    }

    #[test]
    fn the_filter_keeps_a_constant_acceleration_and_removes_noise() {
        let clean = parabola();
        // Noise-free constant acceleration comes back within 0.1 mm (the
        // prior on the first frame's velocity is all that moves it).
        let same = kalman_ca_smooth(&clean, 0.005, JERK_DENSITY);
        assert!(rms(&same, &clean) < 1e-4, "{}", rms(&same, &clean));
        let noisy = add_sensor_noise(&clean, 0.01, 7);
        let raw = rms(&noisy, &clean);
        assert!((raw - 0.01 * 3f64.sqrt()).abs() < 0.006, "{raw}");
        let filtered = ObservationFilter::KalmanCa.apply(&noisy, 0.01);
        let left = rms(&filtered, &clean);
        assert!(left < 0.6 * raw, "{left} against {raw}");
        // The last frame's velocity (what a predictor extrapolates) is far
        // closer to the truth than the raw difference.
        let v = |m: &Motion| (m.positions()[47] - m.positions()[46]) * FPS;
        let truth = v(&clean);
        assert!((v(&filtered) - truth).norm() < 0.5 * (v(&noisy) - truth).norm());
    }

    #[test]
    fn no_filter_and_no_noise_are_identities() {
        let clean = parabola();
        assert_eq!(ObservationFilter::None.apply(&clean, 0.01), clean);
        assert_eq!(ObservationFilter::KalmanCa.apply(&clean, 0.0), clean);
        assert_eq!(add_sensor_noise(&clean, 0.0, 3), clean);
        assert_eq!("kalman-ca".parse(), Ok(ObservationFilter::KalmanCa));
        assert!("median".parse::<ObservationFilter>().is_err());
    }
}
