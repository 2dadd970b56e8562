//! The arm's joint limits as the planner and the shield use them: positions
//! and velocities from the URDF, accelerations from the datasheets.

use super::RobotModel;
use super::arm::ArmError;

/// Joint limits the planner and the shield enforce, per independent coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limits, rad or m.
    pub lower: Vec<f64>,
    /// Upper position limits, rad or m.
    pub upper: Vec<f64>,
    /// Velocity limits (positive), rad/s or m/s.
    pub velocity: Vec<f64>,
    /// Acceleration limits (positive), rad/s² or m/s².
    pub acceleration: Vec<f64>,
}

/// Velocity limit used for a joint whose URDF gives none, rad/s.
pub const DEFAULT_VELOCITY_LIMIT: f64 = 2.0;
/// Acceleration limit used for every joint (URDF has no acceleration
/// limits); 10 rad/s² is at or below the Franka Panda's datasheet values
/// (7.5–20 rad/s²) and a UR5e's (~40 rad/s² peak, 10 recommended).
pub const DEFAULT_ACCELERATION_LIMIT: f64 = 10.0;
/// Half-range used for a continuous joint's position "limit", rad: the
/// planner needs finite boxes.
pub const CONTINUOUS_RANGE: f64 = 2.0 * std::f64::consts::PI;

impl JointLimits {
    /// The limits of `model`: positions and velocities from the URDF (a
    /// missing velocity limit becomes [`DEFAULT_VELOCITY_LIMIT`], a
    /// continuous joint ±[`CONTINUOUS_RANGE`]), accelerations
    /// [`DEFAULT_ACCELERATION_LIMIT`].
    pub fn from_model(model: &RobotModel) -> Self {
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        let mut velocity = Vec::new();
        for (&j, (lo, hi)) in model.dof_joints.iter().zip(model.dof_limits()) {
            let joint = &model.joints[j];
            lower.push(if lo.is_finite() {
                lo
            } else {
                -CONTINUOUS_RANGE
            });
            upper.push(if hi.is_finite() { hi } else { CONTINUOUS_RANGE });
            velocity.push(if joint.velocity.is_finite() && joint.velocity > 0.0 {
                joint.velocity
            } else {
                DEFAULT_VELOCITY_LIMIT
            });
        }
        let n = lower.len();
        JointLimits {
            lower,
            upper,
            velocity,
            acceleration: vec![DEFAULT_ACCELERATION_LIMIT; n],
        }
    }

    /// Number of coordinates.
    pub fn dof(&self) -> usize {
        self.lower.len()
    }

    /// The same limits with velocities and accelerations scaled by `factor`
    /// (the slow-down fallback).
    pub fn scaled(&self, factor: f64) -> Self {
        JointLimits {
            velocity: self.velocity.iter().map(|v| v * factor).collect(),
            acceleration: self.acceleration.iter().map(|a| a * factor).collect(),
            ..self.clone()
        }
    }

    /// `q` clamped into the position limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (j, v) in q.iter_mut().enumerate() {
            *v = v.clamp(self.lower[j], self.upper[j]);
        }
    }

    pub(crate) fn validate(&self) -> Result<(), ArmError> {
        let n = self.lower.len();
        if self.upper.len() != n || self.velocity.len() != n || self.acceleration.len() != n {
            return Err(ArmError::Limits(
                "lower, upper, velocity and acceleration must have one value per joint".into(),
            ));
        }
        for j in 0..n {
            let ok = self.lower[j].is_finite()
                && self.upper[j].is_finite()
                && self.lower[j] <= self.upper[j]
                && self.velocity[j].is_finite()
                && self.velocity[j] > 0.0
                && self.acceleration[j].is_finite()
                && self.acceleration[j] > 0.0;
            if !ok {
                return Err(ArmError::Limits(format!(
                    "joint {j}: need finite lower <= upper and positive velocity and acceleration, got [{}, {}], {}, {}",
                    self.lower[j], self.upper[j], self.velocity[j], self.acceleration[j]
                )));
            }
        }
        Ok(())
    }
}
