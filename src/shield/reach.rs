//! The person's reachable set: the 15 capsules of the latest observed pose,
//! each grown by how far any point of the body can travel since the
//! observation at the speed bound, plus the observation's margin for that
//! segment ([`super::margin`]: the joints' margin, more for the hand and
//! foot tips that continue a direction).
//!
//! Two models bound the growth, each sound on its own, and the set takes
//! the smaller (their intersection, as SaRA intersects its models):
//!
//! - SaRA's position-based (velocity) model: every point at up to `v_max`
//!   ([`SpeedBounds`]);
//! - a travel envelope ([`TravelEnvelope`]): the farthest any point of a
//!   body group travels in `k` frames, for each `k` up to a second. Peak
//!   speeds last a frame or two, so over the shield's horizons of 0.2-0.5 s
//!   this is a half to a third of the velocity model's `v_max · t`.
//!
//! Both are fitted on the training subjects for the suites (docs/shield.md).
//! SaRA's acceleration-based model (the measured velocity plus an
//! acceleration bound) needs a velocity known to a few cm/s, which a
//! 25 fps skeleton read with millimetres of noise does not give at one
//! control tick, and its articulated model pays only where the shoulders
//! are bounded far below the hands; neither is implemented.

use nalgebra::Point3;

use super::margin::tip_margin;
use crate::motion::body::{Capsule, SEGMENTS, SegmentEnds, capsules, j17};

/// The first leg segment in [`crate::motion::body::SEGMENTS`] order: the
/// segments from here on (thighs, shins, feet) take the legs' bound.
pub const FIRST_LEG_SEGMENT: usize = 9;

/// The segments before this one in [`crate::motion::body::SEGMENTS`] order
/// (head, torso, pelvis) take the trunk's bound.
pub const FIRST_ARM_SEGMENT: usize = 3;

/// The body group of segment `s`: 0 trunk, 1 arms, 2 legs.
fn group_of(s: usize) -> usize {
    if s >= FIRST_LEG_SEGMENT {
        2
    } else if s >= FIRST_ARM_SEGMENT {
        1
    } else {
        0
    }
}

/// The speed bounds of a person, m/s: each sound on its own (a bound on
/// every point of its segments), fitted on the training subjects for the
/// suites.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedBounds {
    /// Head, torso and pelvis.
    pub trunk: f64,
    /// Arms and hands.
    pub upper_body: f64,
    /// Thighs, shins and feet.
    pub legs: f64,
}

impl SpeedBounds {
    /// The fastest any capsule end point of a 17-joint motion moves, by the
    /// 25 fps finite differences of its frames: what bounds fitted on
    /// `motion` would have to be (tips included).
    pub fn fastest_in(motion: &crate::motion::Motion) -> SpeedBounds {
        let frame = |t: usize| -> [Point3<f64>; 17] {
            std::array::from_fn(|j| Point3::from(motion.frame(t)[j]))
        };
        let mut fastest = SpeedBounds {
            trunk: 0.0,
            upper_body: 0.0,
            legs: 0.0,
        };
        for t in 1..motion.frames() {
            let (a, b) = (capsules(&frame(t - 1)), capsules(&frame(t)));
            for (s, (x, y)) in a.iter().zip(&b).enumerate() {
                let v = (y.a - x.a).norm().max((y.b - x.b).norm()) * crate::motion::FPS;
                let slot = match group_of(s) {
                    0 => &mut fastest.trunk,
                    1 => &mut fastest.upper_body,
                    _ => &mut fastest.legs,
                };
                *slot = slot.max(v);
            }
        }
        fastest
    }

    /// The bound of segment `s`.
    pub fn of_segment(&self, s: usize) -> f64 {
        [self.trunk, self.upper_body, self.legs][group_of(s)]
    }
}

/// The longest travel envelope, frames (2 s at 25 fps).
pub const MAX_TRAVEL_FRAMES: usize = 50;

/// How far any point of a body group travels in `k` frames, for `k` = 1 to
/// `len`: the trunk's, the arms' and the legs' farthest capsule end point
/// (a capsule's inner points travel no farther than its ends).
///
/// Between frames the replayed motion is linear, so over any `dt` a point
/// travels at most the envelope's value at `ceil(dt / step_s)` frames once
/// the envelope is non-decreasing; past its end the velocity model takes
/// over (travel is subadditive).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelEnvelope {
    /// The frame period the envelope was fitted at, s.
    pub step_s: f64,
    /// Frames covered (at most [`MAX_TRAVEL_FRAMES`]).
    pub len: usize,
    /// Trunk (head, torso, pelvis), m, `[k - 1]` for `k` frames.
    pub trunk: [f64; MAX_TRAVEL_FRAMES],
    /// Arms and hands, m.
    pub upper_body: [f64; MAX_TRAVEL_FRAMES],
    /// Thighs, shins and feet, m.
    pub legs: [f64; MAX_TRAVEL_FRAMES],
}

impl TravelEnvelope {
    /// The farthest any capsule end point of a 17-joint `motion` (25 fps)
    /// travels in 1 to `len` frames (clamped to [`MAX_TRAVEL_FRAMES`]), per
    /// group, made non-decreasing: what an envelope fitted on `motion` would
    /// have to be (tips included).
    pub fn farthest_in(motion: &crate::motion::Motion, len: usize) -> TravelEnvelope {
        let len = len.clamp(1, MAX_TRAVEL_FRAMES);
        let caps: Vec<[Capsule; 15]> = (0..motion.frames())
            .map(|t| capsules(&std::array::from_fn(|j| Point3::from(motion.frame(t)[j]))))
            .collect();
        let mut e = TravelEnvelope {
            step_s: 1.0 / crate::motion::FPS,
            len,
            trunk: [0.0; MAX_TRAVEL_FRAMES],
            upper_body: [0.0; MAX_TRAVEL_FRAMES],
            legs: [0.0; MAX_TRAVEL_FRAMES],
        };
        for k in 1..=len.min(caps.len().saturating_sub(1)) {
            for t in k..caps.len() {
                for (s, (x, y)) in caps[t - k].iter().zip(&caps[t]).enumerate() {
                    let d = (y.a - x.a).norm().max((y.b - x.b).norm());
                    let slot = &mut e.group_mut(s)[k - 1];
                    *slot = slot.max(d);
                }
            }
        }
        e.make_monotone();
        e
    }

    /// The larger of two envelopes of the same step and length, entry by
    /// entry (an envelope over both motions).
    pub fn max(&self, other: &TravelEnvelope) -> TravelEnvelope {
        let mut e = *self;
        for k in 0..e.len.min(other.len) {
            e.trunk[k] = e.trunk[k].max(other.trunk[k]);
            e.upper_body[k] = e.upper_body[k].max(other.upper_body[k]);
            e.legs[k] = e.legs[k].max(other.legs[k]);
        }
        e
    }

    /// Each entry raised to the largest before it (travel in more frames is
    /// at least the travel in fewer, by the envelope's reading).
    fn make_monotone(&mut self) {
        for g in [&mut self.trunk, &mut self.upper_body, &mut self.legs] {
            for k in 1..g.len() {
                g[k] = g[k].max(g[k - 1]);
            }
        }
    }

    fn group_mut(&mut self, s: usize) -> &mut [f64; MAX_TRAVEL_FRAMES] {
        match group_of(s) {
            0 => &mut self.trunk,
            1 => &mut self.upper_body,
            _ => &mut self.legs,
        }
    }

    /// The group of segment `s`, its first `len` entries.
    pub fn of_segment(&self, s: usize) -> &[f64] {
        let g = [&self.trunk, &self.upper_body, &self.legs][group_of(s)];
        &g[..self.len]
    }

    /// How far a point of segment `s` may travel in `dt` s, or `None` past
    /// the envelope's end.
    pub fn travel(&self, s: usize, dt: f64) -> Option<f64> {
        if dt <= 0.0 {
            return Some(0.0);
        }
        // A hair below an integer frame count is that frame count.
        let k = (dt / self.step_s - 1e-9).ceil().max(1.0) as usize;
        (k <= self.len).then(|| self.of_segment(s)[k - 1])
    }

    /// The envelope's span, s.
    pub fn span_s(&self) -> f64 {
        self.len as f64 * self.step_s
    }
}

/// Everything that bounds a person's travel: the speed bounds and, where
/// given, the travel envelope; a set grows by the smaller of the two.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachBounds {
    /// Speed bounds (the velocity model).
    pub speed: SpeedBounds,
    /// Travel per number of frames (None: the velocity model alone).
    pub travel: Option<TravelEnvelope>,
}

impl ReachBounds {
    /// The velocity model alone.
    pub fn speed_only(speed: SpeedBounds) -> Self {
        ReachBounds {
            speed,
            travel: None,
        }
    }

    /// How far a point of segment `s` may travel in `dt` s, m.
    pub fn travel(&self, s: usize, dt: f64) -> f64 {
        let dt = dt.max(0.0);
        let v = self.speed.of_segment(s);
        let by_speed = v * dt;
        match &self.travel {
            None => by_speed,
            Some(e) => match e.travel(s, dt) {
                Some(d) => d.min(by_speed),
                None => {
                    let whole = e.span_s();
                    (e.of_segment(s)[e.len - 1] + v * (dt - whole)).min(by_speed)
                }
            },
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
    /// What bounds the person's travel.
    pub bounds: ReachBounds,
    /// Observation margin of each segment, m.
    pub margins: [f64; 15],
}

impl HumanReach {
    /// The reach of a person read in `pose` at `observed_at`, each joint
    /// within `joint_margin` of the truth.
    pub fn new(
        pose: &[Point3<f64>; 17],
        observed_at: f64,
        bounds: ReachBounds,
        joint_margin: f64,
    ) -> Self {
        HumanReach {
            capsules: capsules(pose),
            observed_at,
            bounds,
            margins: segment_margins(pose, joint_margin),
        }
    }

    /// How far capsule `s` has grown by time `t`, m.
    pub fn growth(&self, s: usize, t: f64) -> f64 {
        self.margins[s] + self.bounds.travel(s, t - self.observed_at)
    }
}

/// Each segment's margin for a read `pose` whose joints are each within
/// `joint` m: the joints' margin for a bone, the tip's for a hand (the
/// forearm's direction) or a foot (the hips' heading).
pub fn segment_margins(pose: &[Point3<f64>; 17], joint: f64) -> [f64; 15] {
    let hips = {
        let (l, r) = (pose[j17::L_HIP], pose[j17::R_HIP]);
        ((l.x - r.x).powi(2) + (l.y - r.y).powi(2)).sqrt()
    };
    std::array::from_fn(|k| match SEGMENTS[k].ends {
        SegmentEnds::Bone(..) => joint,
        SegmentEnds::Hand {
            elbow,
            wrist,
            length,
        } => tip_margin(joint, (pose[wrist] - pose[elbow]).norm(), length),
        SegmentEnds::Foot { length, .. } => tip_margin(joint, hips, length),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reach_grows_at_the_speed_bound_from_the_observation() {
        let pose = [Point3::new(1.0, 0.0, 1.0); 17];
        let speed = SpeedBounds {
            trunk: 2.0,
            upper_body: 2.0,
            legs: 4.0,
        };
        let r = HumanReach::new(&pose, 2.0, ReachBounds::speed_only(speed), 0.02);
        assert!((r.growth(0, 2.0) - 0.02).abs() < 1e-12);
        assert!((r.growth(0, 2.5) - 1.02).abs() < 1e-12);
        assert!(
            r.growth(14, 2.5) >= 2.02 - 1e-12,
            "a foot at the legs' bound, its tip's margin at least the joints'"
        );
        assert!(
            (r.growth(0, 1.0) - 0.02).abs() < 1e-12,
            "never shrinks below the margin"
        );
        let exact = HumanReach::new(&pose, 0.0, ReachBounds::speed_only(speed), 0.0);
        assert!(exact.margins.iter().all(|&m| m == 0.0));
    }

    /// A walker at 1 m/s whose hand swings at up to 3 m/s for one frame.
    fn swinging_walker() -> crate::motion::Motion {
        let positions = (0..60)
            .flat_map(|t| {
                let x = t as f64 * 0.04;
                let swing = if t % 10 == 5 { 0.08 } else { 0.0 };
                (0..17).map(move |j| {
                    let extra = if j == j17::R_WRIST { swing } else { 0.0 };
                    nalgebra::Vector3::new(x + extra, 0.05 * j as f64, 1.0 + 0.05 * j as f64)
                })
            })
            .collect();
        crate::motion::Motion::new(17, positions)
    }

    #[test]
    fn the_envelope_is_the_farthest_travel_per_frame_count_and_never_shrinks() {
        let m = swinging_walker();
        let e = TravelEnvelope::farthest_in(&m, 25);
        assert_eq!(e.len, 25);
        for g in [&e.trunk, &e.upper_body, &e.legs] {
            assert!(g[..25].windows(2).all(|w| w[1] >= w[0]), "non-decreasing");
        }
        // The trunk walks 4 cm a frame.
        assert!((e.trunk[0] - 0.04).abs() < 1e-9, "{}", e.trunk[0]);
        assert!((e.trunk[9] - 0.40).abs() < 1e-9);
        // The swinging hand (and its tip) travel farther in one frame.
        assert!(e.upper_body[0] > 0.11, "{}", e.upper_body[0]);
        let speed = SpeedBounds::fastest_in(&m);
        assert!((speed.trunk - 1.0).abs() < 1e-9);
        // In 10 frames the hand travels 0.4 m, not 10 frames at its peak.
        let bounds = ReachBounds {
            speed,
            travel: Some(e),
        };
        let arm = FIRST_ARM_SEGMENT;
        let (enveloped, by_speed) = (bounds.travel(arm, 0.4), speed.upper_body * 0.4);
        assert!(enveloped < 0.6 * by_speed, "{enveloped} against {by_speed}");
        // Between frames: the next frame count's travel, and never above
        // the velocity model.
        assert_eq!(bounds.travel(0, 0.05), e.trunk[1].min(speed.trunk * 0.05));
        assert_eq!(bounds.travel(0, 0.04), e.trunk[0]);
        // Past the envelope's second the velocity model carries on.
        let t = 1.5;
        let past = bounds.travel(0, t);
        assert!((past - (e.trunk[24] + speed.trunk * 0.5).min(speed.trunk * t)).abs() < 1e-12);
    }
}
