//! Fitting a person's reach bounds on recorded motion: the fastest capsule
//! point per body group and the farthest travel per frame count, over
//! every clip of the given subjects, with the clip that set each one.

use serde::Serialize;

use super::reach::{SpeedBounds, TravelEnvelope};
use crate::motion::{FrameConvention, JointSet, Motion, MotionError, MotionSource};

/// What the clips of some subjects need of a person's bounds.
#[derive(Clone, Debug, Serialize)]
pub struct FittedReach {
    /// Clips read.
    pub clips: usize,
    /// The fastest capsule point of the trunk, the arms and the legs, m/s.
    pub speed: [f64; 3],
    /// The clip that set each speed (`subject action-subaction`).
    pub speed_clips: [String; 3],
    /// The farthest travel in 1, 2, ... frames of the trunk, the arms and
    /// the legs, m (non-decreasing).
    pub travel: [Vec<f64>; 3],
    /// The frame period of `travel`, s.
    pub step_s: f64,
}

impl FittedReach {
    /// The speeds as bounds.
    pub fn speed_bounds(&self) -> SpeedBounds {
        SpeedBounds {
            trunk: self.speed[0],
            upper_body: self.speed[1],
            legs: self.speed[2],
        }
    }
}

/// Fits over every clip of `subjects` in `source` (global frame, the 17
/// joints), travel up to `frames` frames.
pub fn fit_reach(
    source: &dyn MotionSource,
    subjects: &[&str],
    frames: usize,
) -> Result<FittedReach, MotionError> {
    let mut clips = Vec::new();
    for subject in subjects {
        for action in source.actions() {
            for sub in [1, 2] {
                if source.has(subject, &action, sub) {
                    let m = source.load(subject, &action, sub, FrameConvention::Global)?;
                    let m = if m.joints() == 17 {
                        m
                    } else {
                        m.select(JointSet::J17)
                    };
                    clips.push((format!("{subject} {action}-{sub}"), m));
                }
            }
        }
    }
    Ok(fit_clips(&clips, frames))
}

/// Fits over named clips (17 joints, 25 fps).
pub fn fit_clips(clips: &[(String, Motion)], frames: usize) -> FittedReach {
    let mut speed = [0.0f64; 3];
    let mut speed_clips: [String; 3] = Default::default();
    let mut envelope: Option<TravelEnvelope> = None;
    for (name, m) in clips {
        let f = SpeedBounds::fastest_in(m);
        for (k, v) in [f.trunk, f.upper_body, f.legs].into_iter().enumerate() {
            if v > speed[k] {
                (speed[k], speed_clips[k]) = (v, name.clone());
            }
        }
        let e = TravelEnvelope::farthest_in(m, frames);
        envelope = Some(envelope.map_or(e, |acc| acc.max(&e)));
    }
    let e =
        envelope.unwrap_or_else(|| TravelEnvelope::farthest_in(&Motion::new(17, vec![]), frames));
    FittedReach {
        clips: clips.len(),
        speed,
        speed_clips,
        travel: [
            e.trunk[..e.len].to_vec(),
            e.upper_body[..e.len].to_vec(),
            e.legs[..e.len].to_vec(),
        ],
        step_s: e.step_s,
    }
}

/// `x` times `spare`, rounded up to a multiple of `unit`: a bound fitted
/// with room to spare, written in round figures.
pub fn with_spare(x: f64, spare: f64, unit: f64) -> f64 {
    let v = (x * spare / unit).ceil() * unit;
    // Keep the decimal digits of the unit in the printed figure.
    (v * 1e6).round() / 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_with_spare_are_above_the_fit_and_round() {
        assert_eq!(with_spare(4.51, 1.1, 0.1), 5.0);
        assert_eq!(with_spare(0.123, 1.1, 0.01), 0.14);
        assert!(with_spare(0.2, 1.0, 0.01) >= 0.2);
    }

    #[test]
    fn the_fit_takes_the_fastest_clip_of_each_group() {
        let still = Motion::new(17, vec![nalgebra::Vector3::new(0.0, 0.0, 1.0); 17 * 10]);
        let walker = Motion::new(
            17,
            (0..10)
                .flat_map(|t| {
                    (0..17)
                        .map(move |j| nalgebra::Vector3::new(0.04 * t as f64, 0.05 * j as f64, 1.0))
                })
                .collect(),
        );
        let f = fit_clips(&[("a".into(), still), ("b".into(), walker)], 5);
        assert_eq!(f.clips, 2);
        assert!((f.speed[0] - 1.0).abs() < 1e-9);
        assert_eq!(f.speed_clips[0], "b");
        assert!((f.travel[0][4] - 0.2).abs() < 1e-9);
        assert_eq!(f.travel[0].len(), 5);
    }
}
