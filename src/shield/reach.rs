//! The person's reachable set: the 15 capsules of the latest observed pose,
//! each grown by how far any point of the body can travel since the
//! observation at the speed bound, plus the observation's error.
//!
//! This is SaRA's position-based model (every point at up to `v_max`). Its
//! acceleration-based model (observed velocity plus `a_max`) is tighter only
//! when a joint's velocity is known to a few cm/s; from a 25 fps skeleton
//! with millimetres of noise it is not, so it is left out.

use nalgebra::Point3;

use crate::motion::body::{Capsule, capsules};

/// The first leg segment in [`crate::motion::body::SEGMENTS`] order: the
/// segments from here on (thighs, shins, feet) take the legs' bound.
pub const FIRST_LEG_SEGMENT: usize = 9;

/// The speed bounds of a person, m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedBounds {
    /// Head, torso, pelvis, arms and hands.
    pub upper_body: f64,
    /// Thighs, shins and feet.
    pub legs: f64,
}

impl SpeedBounds {
    /// The bound of segment `s`.
    pub fn of_segment(&self, s: usize) -> f64 {
        if s >= FIRST_LEG_SEGMENT {
            self.legs
        } else {
            self.upper_body
        }
    }
}

/// The reachable set of one person from one observation.
#[derive(Clone, Debug)]
pub struct HumanReach {
    /// The observed capsules, [`crate::motion::body::SEGMENTS`] order.
    pub capsules: [Capsule; 15],
    /// When the observed pose was true, s.
    pub observed_at: f64,
    /// Speed bounds.
    pub speed: SpeedBounds,
    /// Observation error, m.
    pub margin: f64,
}

impl HumanReach {
    /// The reach of a person seen in `pose` at `observed_at`.
    pub fn new(
        pose: &[Point3<f64>; 17],
        observed_at: f64,
        speed: SpeedBounds,
        margin: f64,
    ) -> Self {
        HumanReach {
            capsules: capsules(pose),
            observed_at,
            speed,
            margin,
        }
    }

    /// How far capsule `s` has grown by time `t`, m.
    pub fn growth(&self, s: usize, t: f64) -> f64 {
        self.margin + self.speed.of_segment(s) * (t - self.observed_at).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reach_grows_at_the_speed_bound_from_the_observation() {
        let pose = [Point3::new(1.0, 0.0, 1.0); 17];
        let speed = SpeedBounds {
            upper_body: 2.0,
            legs: 4.0,
        };
        let r = HumanReach::new(&pose, 2.0, speed, 0.02);
        assert!((r.growth(0, 2.0) - 0.02).abs() < 1e-12);
        assert!((r.growth(0, 2.5) - 1.02).abs() < 1e-12);
        assert!(
            (r.growth(14, 2.5) - 2.02).abs() < 1e-12,
            "a foot at the legs' bound"
        );
        assert!(
            (r.growth(0, 1.0) - 0.02).abs() < 1e-12,
            "never shrinks below the margin"
        );
    }
}
