//! A scripted joint path for the arm (what `safehri replay` and the
//! benchmark follow).

use super::SimError;

/// A scripted joint path: positions at increasing times, linearly
/// interpolated, held after the last point.
#[derive(Clone, Debug, PartialEq)]
pub struct JointPath {
    times: Vec<f64>,
    points: Vec<Vec<f64>>,
}

impl JointPath {
    /// A path through `points` at `times` (strictly increasing, same count,
    /// every point of length `dof`).
    pub fn new(times: Vec<f64>, points: Vec<Vec<f64>>, dof: usize) -> Result<Self, SimError> {
        if times.is_empty() || times.len() != points.len() {
            return Err(SimError::Command(format!(
                "a path needs as many times as points ({} vs {}) and at least one",
                times.len(),
                points.len()
            )));
        }
        if times.windows(2).any(|w| w[1] <= w[0]) || times.iter().any(|t| !t.is_finite()) {
            return Err(SimError::Command(
                "path times must be finite and strictly increasing".into(),
            ));
        }
        if let Some((k, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| p.len() != dof || p.iter().any(|v| !v.is_finite()))
        {
            return Err(SimError::Command(format!(
                "path point {k} needs {dof} finite values, has {}",
                p.len()
            )));
        }
        Ok(JointPath { times, points })
    }

    /// A path that holds `q` forever.
    pub fn hold(q: Vec<f64>) -> Self {
        JointPath {
            times: vec![0.0],
            points: vec![q],
        }
    }

    /// Position and velocity at time `t`.
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.times.len();
        if t <= self.times[0] || n == 1 {
            return (self.points[0].clone(), vec![0.0; self.points[0].len()]);
        }
        if t >= self.times[n - 1] {
            return (self.points[n - 1].clone(), vec![0.0; self.points[0].len()]);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let w = (t - t0) / (t1 - t0);
        let (a, b) = (&self.points[k], &self.points[k + 1]);
        let q = a.iter().zip(b).map(|(x, y)| x + (y - x) * w).collect();
        let qd = a.iter().zip(b).map(|(x, y)| (y - x) / (t1 - t0)).collect();
        (q, qd)
    }

    /// Time of the last point.
    pub fn end_time(&self) -> f64 {
        *self.times.last().expect("non-empty")
    }
}
