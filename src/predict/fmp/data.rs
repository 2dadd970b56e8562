//! Training data: Human3.6M sequences of the 17 joints, cut into windows of
//! observed + predicted frames, moved into the working frame (anchored at
//! the last observed root position, optionally yaw-aligned) and batched.

use nalgebra::Vector3;

use super::config::{COORDS, DYNAMICS, JOINTS, NetConfig};
use super::model::NormStats;
use crate::motion::{FrameConvention, JointSet, Motion, MotionError, MotionSource};
use crate::predict::input::SensorModel;

/// The working frame of one window: world = Rz(yaw) · local + origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// The last observed root (hip) position, world frame, metres.
    pub origin: Vector3<f64>,
    /// Rotation about Z from the working frame to the world, radians.
    pub yaw: f64,
    /// `(sin yaw, cos yaw)`, computed once: a prediction maps ~10⁵ points.
    sin_cos: (f64, f64),
}

/// Index of the right and left hip in the 17-joint set.
const RIGHT_HIP: usize = 1;
const LEFT_HIP: usize = 4;

impl Anchor {
    /// The anchor of an observation whose last frame is `last` (17 joints):
    /// origin at its root; with `yaw_align`, +X along the hips' right-to-left
    /// axis projected on the floor.
    pub fn from_last_frame(last: &[Vector3<f64>], yaw_align: bool) -> Self {
        let origin = last[0];
        let d = last[LEFT_HIP] - last[RIGHT_HIP];
        let yaw = if yaw_align && d.x.hypot(d.y) > 1e-6 {
            d.y.atan2(d.x)
        } else {
            0.0
        };
        Anchor {
            origin,
            yaw,
            sin_cos: yaw.sin_cos(),
        }
    }

    /// World point → working frame.
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let q = p - self.origin;
        let (s, c) = self.sin_cos;
        Vector3::new(c * q.x + s * q.y, -s * q.x + c * q.y, q.z)
    }

    /// Working frame point → world.
    pub fn to_world(&self, q: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = self.sin_cos;
        Vector3::new(c * q.x - s * q.y, s * q.x + c * q.y, q.z) + self.origin
    }

    /// Per-coordinate σ of the working frame → world: the marginal standard
    /// deviations of the rotated diagonal Gaussian.
    pub fn sigma_to_world(&self, s: &Vector3<f64>) -> Vector3<f64> {
        let (sn, c) = self.sin_cos;
        Vector3::new(
            ((c * s.x).powi(2) + (sn * s.y).powi(2)).sqrt(),
            ((sn * s.x).powi(2) + (c * s.y).powi(2)).sqrt(),
            s.z,
        )
    }
}

/// One loaded sequence: 17 joints, 25 fps, world frame, f32, frame-major.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Subject folder, e.g. `S1`.
    pub subject: String,
    /// Action.
    pub action: String,
    /// Subaction (1 or 2).
    pub subaction: u32,
    /// `frames × 51` positions, metres.
    pub data: Vec<f32>,
}

impl Sequence {
    /// Frames in the sequence.
    pub fn frames(&self) -> usize {
        self.data.len() / COORDS
    }

    /// A sequence from a 17-joint motion.
    pub fn from_motion(subject: &str, action: &str, subaction: u32, motion: &Motion) -> Self {
        assert_eq!(motion.joints(), JOINTS, "sequences hold 17 joints");
        let data = motion
            .positions()
            .iter()
            .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        Sequence {
            subject: subject.into(),
            action: action.into(),
            subaction,
            data,
        }
    }
}

/// A window: a sequence and the first frame of its observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowRef {
    /// Index into the sequence list.
    pub sequence: usize,
    /// First observed frame.
    pub start: usize,
}

/// Loads the sequences of `subjects` × `actions` (both subactions where
/// present; missing files are skipped and listed in the second value).
pub fn load_sequences(
    source: &dyn MotionSource,
    subjects: &[String],
    actions: &[String],
    frame: FrameConvention,
) -> Result<(Vec<Sequence>, Vec<String>), MotionError> {
    let mut out = Vec::new();
    let mut missing = Vec::new();
    for subject in subjects {
        for action in actions {
            for sub in 1..=2 {
                if !source.has(subject, action, sub) {
                    missing.push(format!("{subject}/{action}_{sub}"));
                    continue;
                }
                let m = source
                    .load(subject, action, sub, frame)?
                    .select(JointSet::J17);
                out.push(Sequence::from_motion(subject, action, sub, &m));
            }
        }
    }
    Ok((out, missing))
}

/// Every window of `length` frames starting at multiples of `stride`.
pub fn windows(sequences: &[Sequence], length: usize, stride: usize) -> Vec<WindowRef> {
    let stride = stride.max(1);
    let mut out = Vec::new();
    for (i, s) in sequences.iter().enumerate() {
        if s.frames() < length {
            continue;
        }
        let mut start = 0;
        while start + length <= s.frames() {
            out.push(WindowRef { sequence: i, start });
            start += stride;
        }
    }
    out
}

/// Moves frames `range` of `data` (frame-major 51 values) into `anchor`'s
/// frame, appending f32 values to `out`.
fn push_local(data: &[f32], frames: std::ops::Range<usize>, anchor: &Anchor, out: &mut Vec<f32>) {
    for t in frames {
        for j in 0..JOINTS {
            let k = t * COORDS + 3 * j;
            let p = Vector3::new(data[k] as f64, data[k + 1] as f64, data[k + 2] as f64);
            let q = anchor.to_local(&p);
            out.extend([q.x as f32, q.y as f32, q.z as f32]);
        }
    }
}

/// The 17 joints of frame `t` of frame-major `data`.
fn last_frame(data: &[f32], t: usize) -> Vec<Vector3<f64>> {
    (0..JOINTS)
        .map(|j| {
            let k = t * COORDS + 3 * j;
            Vector3::new(data[k] as f64, data[k + 1] as f64, data[k + 2] as f64)
        })
        .collect()
}

/// A batch in the working frame: observations `[B, observed, 51]` and
/// futures `[B, predicted, 51]`, row-major f32.
#[derive(Clone, Debug, PartialEq)]
pub struct Batch {
    /// Rows.
    pub size: usize,
    /// Observed positions.
    pub observed: Vec<f32>,
    /// Future positions (targets).
    pub future: Vec<f32>,
}

/// Builds the batch of `refs` for `config`'s observed / predicted lengths.
pub fn batch(sequences: &[Sequence], refs: &[WindowRef], config: &NetConfig) -> Batch {
    let (o, p) = (config.observed, config.predicted);
    let mut observed = Vec::with_capacity(refs.len() * o * COORDS);
    let mut future = Vec::with_capacity(refs.len() * p * COORDS);
    for r in refs {
        let data = &sequences[r.sequence].data;
        let anchor = Anchor::from_last_frame(&last_frame(data, r.start + o - 1), config.yaw_align);
        push_local(data, r.start..r.start + o, &anchor, &mut observed);
        push_local(data, r.start + o..r.start + o + p, &anchor, &mut future);
    }
    Batch {
        size: refs.len(),
        observed,
        future,
    }
}

/// The batch of `refs` as the robot's sensor sees it: each window's
/// observation goes through `sensors[i]` (noise, then the filter, in the
/// world frame, as the runner observes a person), the working frame is
/// anchored on the sensed last frame, and the future stays clean (the
/// target is where the person really goes). `window_seeds[i]` seeds window
/// `i`'s noise.
pub fn sensed_batch(
    sequences: &[Sequence],
    refs: &[WindowRef],
    config: &NetConfig,
    sensors: &[SensorModel],
    window_seeds: &[u64],
) -> Batch {
    let (o, p) = (config.observed, config.predicted);
    let mut observed = Vec::with_capacity(refs.len() * o * COORDS);
    let mut future = Vec::with_capacity(refs.len() * p * COORDS);
    for (i, r) in refs.iter().enumerate() {
        let data = &sequences[r.sequence].data;
        let positions = (r.start..r.start + o)
            .flat_map(|t| last_frame(data, t))
            .collect();
        let sensed = sensors[i].observe(&Motion::new(JOINTS, positions), window_seeds[i]);
        let (local, anchor) = observation_to_local(&sensed, config.yaw_align);
        observed.extend(local);
        push_local(data, r.start + o..r.start + o + p, &anchor, &mut future);
    }
    Batch {
        size: refs.len(),
        observed,
        future,
    }
}

/// An observed motion (17 joints, world frame) in its working frame, as f32
/// `[observed, 51]`, with the anchor to go back.
pub fn observation_to_local(observed: &Motion, yaw_align: bool) -> (Vec<f32>, Anchor) {
    let last = observed.frame(observed.frames() - 1);
    let anchor = Anchor::from_last_frame(last, yaw_align);
    let mut out = Vec::with_capacity(observed.positions().len() * 3);
    for p in observed.positions() {
        let q = anchor.to_local(p);
        out.extend([q.x as f32, q.y as f32, q.z as f32]);
    }
    (out, anchor)
}

/// Mean and std of the dynamics features `[x, v, a]` over the observed
/// frames of `refs` (frames 2.. of each observation), in the working frame.
pub fn norm_stats(sequences: &[Sequence], refs: &[WindowRef], config: &NetConfig) -> NormStats {
    let mut sum = vec![0.0f64; DYNAMICS];
    let mut sq = vec![0.0f64; DYNAMICS];
    let mut n = 0usize;
    for chunk in refs.chunks(256) {
        let b = batch(sequences, chunk, config);
        let o = config.observed;
        for w in 0..b.size {
            let obs = &b.observed[w * o * COORDS..(w + 1) * o * COORDS];
            for t in 2..o {
                for k in 0..COORDS {
                    let x = obs[t * COORDS + k] as f64;
                    let v = x - obs[(t - 1) * COORDS + k] as f64;
                    let vp = obs[(t - 1) * COORDS + k] as f64 - obs[(t - 2) * COORDS + k] as f64;
                    for (slot, val) in [(k, x), (COORDS + k, v), (2 * COORDS + k, v - vp)] {
                        sum[slot] += val;
                        sq[slot] += val * val;
                    }
                }
                n += 1;
            }
        }
    }
    let n = n.max(1) as f64;
    let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
    let std = sum
        .iter()
        .zip(&sq)
        .map(|(s, q)| {
            let m = s / n;
            ((q / n - m * m).max(0.0).sqrt().max(1e-3)) as f32
        })
        .collect();
    NormStats { mean, std }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchor_round_trips() {
        let frame: Vec<Vector3<f64>> = (0..17)
            .map(|j| Vector3::new(1.0 + j as f64 * 0.1, 2.0 - j as f64 * 0.05, 0.9))
            .collect();
        let a = Anchor::from_last_frame(&frame, true);
        let p = Vector3::new(0.3, -1.2, 1.7);
        let back = a.to_world(&a.to_local(&p));
        assert!((back - p).norm() < 1e-12);
        assert!(
            a.to_local(&frame[0]).norm() < 1e-12,
            "the root is the origin"
        );
        let d = a.to_local(&frame[LEFT_HIP]) - a.to_local(&frame[RIGHT_HIP]);
        assert!(d.y.abs() < 1e-12 && d.x > 0.0, "hips along +X: {d:?}");
    }
}
