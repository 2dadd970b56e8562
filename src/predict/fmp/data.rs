//! Training data: Human3.6M sequences of a model's joint set, cut into windows of
//! observed + predicted frames, moved into the working frame (anchored at
//! the last observed root position, optionally yaw-aligned) and batched.

use nalgebra::Vector3;

use super::config::NetConfig;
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
    /// The anchor of an observation whose last frame is `last` (the joints
    /// of `joints`): for the 17-joint set, origin at its root and, with
    /// `yaw_align`, +X along the hips' right-to-left axis projected on the
    /// floor. The 22-joint set has no root or hips: its models are
    /// root-relative only ([`NetConfig::validate`]), where the root stays at
    /// the origin and the hips on X, so its anchor is the identity (what the
    /// 17-joint rule gives there).
    pub fn from_last_frame(last: &[Vector3<f64>], joints: JointSet, yaw_align: bool) -> Self {
        if joints != JointSet::J17 {
            return Anchor::identity();
        }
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

    /// The working frame is the world.
    pub fn identity() -> Self {
        Anchor {
            origin: Vector3::zeros(),
            yaw: 0.0,
            sin_cos: (0.0, 1.0),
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

/// One loaded sequence: a joint set's joints, 25 fps, world frame, f32,
/// frame-major.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Subject folder, e.g. `S1`.
    pub subject: String,
    /// Action.
    pub action: String,
    /// Subaction (1 or 2).
    pub subaction: u32,
    /// Joints per frame.
    pub joints: usize,
    /// `frames × 3·joints` positions, metres.
    pub data: Vec<f32>,
}

impl Sequence {
    /// Frames in the sequence.
    pub fn frames(&self) -> usize {
        self.data.len() / (3 * self.joints)
    }

    /// A sequence from a motion (any joint count).
    pub fn from_motion(subject: &str, action: &str, subaction: u32, motion: &Motion) -> Self {
        let data = motion
            .positions()
            .iter()
            .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        Sequence {
            subject: subject.into(),
            action: action.into(),
            subaction,
            joints: motion.joints(),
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

/// Loads the `joints` of the sequences of `subjects` × `actions` (both
/// subactions where present; missing files are skipped and listed in the
/// second value).
pub fn load_sequences(
    source: &dyn MotionSource,
    subjects: &[String],
    actions: &[String],
    frame: FrameConvention,
    joints: JointSet,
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
                let m = source.load(subject, action, sub, frame)?.select(joints);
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

/// Moves frames `range` of `data` (frame-major, `joints` a frame) into
/// `anchor`'s frame, appending f32 values to `out`.
fn push_local(
    data: &[f32],
    joints: usize,
    frames: std::ops::Range<usize>,
    anchor: &Anchor,
    out: &mut Vec<f32>,
) {
    for t in frames {
        for j in 0..joints {
            let k = (t * joints + j) * 3;
            let p = Vector3::new(data[k] as f64, data[k + 1] as f64, data[k + 2] as f64);
            let q = anchor.to_local(&p);
            out.extend([q.x as f32, q.y as f32, q.z as f32]);
        }
    }
}

/// The `joints` joints of frame `t` of frame-major `data`.
fn frame_at(data: &[f32], joints: usize, t: usize) -> Vec<Vector3<f64>> {
    (0..joints)
        .map(|j| {
            let k = (t * joints + j) * 3;
            Vector3::new(data[k] as f64, data[k + 1] as f64, data[k + 2] as f64)
        })
        .collect()
}

/// A batch in the working frame: observations `[B, observed, C]` and
/// futures `[B, predicted, C]` (C coordinates a frame), row-major f32.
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
///
/// # Panics
/// If a sequence holds another joint count than `config`'s (a caller bug:
/// load the sequences with `config.joints`).
pub fn batch(sequences: &[Sequence], refs: &[WindowRef], config: &NetConfig) -> Batch {
    let (o, p, j) = (config.observed, config.predicted, config.joint_count());
    let mut observed = Vec::with_capacity(refs.len() * o * 3 * j);
    let mut future = Vec::with_capacity(refs.len() * p * 3 * j);
    for r in refs {
        let seq = &sequences[r.sequence];
        assert_eq!(seq.joints, j, "sequence and model joint sets differ");
        let data = &seq.data;
        let last = frame_at(data, j, r.start + o - 1);
        let anchor = Anchor::from_last_frame(&last, config.joints, config.yaw_align);
        push_local(data, j, r.start..r.start + o, &anchor, &mut observed);
        push_local(data, j, r.start + o..r.start + o + p, &anchor, &mut future);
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
    let (o, p, j) = (config.observed, config.predicted, config.joint_count());
    let mut observed = Vec::with_capacity(refs.len() * o * 3 * j);
    let mut future = Vec::with_capacity(refs.len() * p * 3 * j);
    for (i, r) in refs.iter().enumerate() {
        let seq = &sequences[r.sequence];
        assert_eq!(seq.joints, j, "sequence and model joint sets differ");
        let data = &seq.data;
        let positions = (r.start..r.start + o)
            .flat_map(|t| frame_at(data, j, t))
            .collect();
        let sensed = sensors[i].observe(&Motion::new(j, positions), window_seeds[i]);
        let (local, anchor) = observation_to_local(&sensed, config);
        observed.extend(local);
        push_local(data, j, r.start + o..r.start + o + p, &anchor, &mut future);
    }
    Batch {
        size: refs.len(),
        observed,
        future,
    }
}

/// An observed motion (`config`'s joints, world frame) in its working frame,
/// as f32 `[observed, C]`, with the anchor to go back.
pub fn observation_to_local(observed: &Motion, config: &NetConfig) -> (Vec<f32>, Anchor) {
    let last = observed.frame(observed.frames() - 1);
    let anchor = Anchor::from_last_frame(last, config.joints, config.yaw_align);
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
    let c = config.coords();
    let mut sum = vec![0.0f64; 3 * c];
    let mut sq = vec![0.0f64; 3 * c];
    let mut n = 0usize;
    for chunk in refs.chunks(256) {
        let b = batch(sequences, chunk, config);
        let o = config.observed;
        for w in 0..b.size {
            let obs = &b.observed[w * o * c..(w + 1) * o * c];
            for t in 2..o {
                for k in 0..c {
                    let x = obs[t * c + k] as f64;
                    let v = x - obs[(t - 1) * c + k] as f64;
                    let vp = obs[(t - 1) * c + k] as f64 - obs[(t - 2) * c + k] as f64;
                    for (slot, val) in [(k, x), (c + k, v), (2 * c + k, v - vp)] {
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
        let a = Anchor::from_last_frame(&frame, JointSet::J17, true);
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
