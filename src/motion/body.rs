//! The human body model: the 17-joint skeleton as 15 capsules with radii
//! from an anthropometric table. It is the skeleton's geometry, used by the
//! simulation (the person's colliders), the planner (predicted obstacles)
//! and the recorder.
//!
//! Radii are equal-circumference radii (`circumference / 2π`) of approximate
//! adult male mean girths from the 2012 US Army anthropometric survey
//! (ANSUR II: C. C. Gordon et al., "2012 Anthropometric Survey of U.S. Army
//! Personnel: Methods and Summary Statistics", NATICK/TR-15/007, 2014),
//! rounded to 0.5 cm; hand and foot radii are half the hand and foot
//! breadths, hand and foot lengths from the same survey. See [`SEGMENTS`].

use nalgebra::{Point3, Vector3};

/// Indices within the 17-joint set (`JointSet::J17` order).
pub mod j17 {
    /// Pelvis centre (root).
    pub const HIP: usize = 0;
    /// Right hip.
    pub const R_HIP: usize = 1;
    /// Right knee.
    pub const R_KNEE: usize = 2;
    /// Right ankle.
    pub const R_ANKLE: usize = 3;
    /// Left hip.
    pub const L_HIP: usize = 4;
    /// Left knee.
    pub const L_KNEE: usize = 5;
    /// Left ankle.
    pub const L_ANKLE: usize = 6;
    /// Spine (mid back).
    pub const SPINE: usize = 7;
    /// Thorax.
    pub const THORAX: usize = 8;
    /// Neck / nose.
    pub const NECK: usize = 9;
    /// Head (top).
    pub const HEAD: usize = 10;
    /// Left shoulder.
    pub const L_SHOULDER: usize = 11;
    /// Left elbow.
    pub const L_ELBOW: usize = 12;
    /// Left wrist.
    pub const L_WRIST: usize = 13;
    /// Right shoulder.
    pub const R_SHOULDER: usize = 14;
    /// Right elbow.
    pub const R_ELBOW: usize = 15;
    /// Right wrist.
    pub const R_WRIST: usize = 16;
}

/// How a segment's end points come from the skeleton.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentEnds {
    /// Between two joints.
    Bone(usize, usize),
    /// From a wrist, continuing the forearm (elbow → wrist) by `length` m.
    Hand {
        /// Elbow joint.
        elbow: usize,
        /// Wrist joint.
        wrist: usize,
        /// Distance from the wrist to the far cap centre, m.
        length: f64,
    },
    /// From an ankle, forward (the body's heading) and down.
    Foot {
        /// Ankle joint.
        ankle: usize,
        /// Forward reach of the far cap centre, m.
        length: f64,
    },
}

/// One body segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Name (used in reports and recordings).
    pub name: &'static str,
    /// Where its capsule's end points come from.
    pub ends: SegmentEnds,
    /// Capsule radius, m.
    pub radius: f64,
}

use j17::*;

/// The 15 segments: name, ends, radius.
///
/// | segment | girth used (ANSUR II, approx. male mean) | radius |
/// |---|---|---|
/// | head | head circumference 57 cm | 0.091 |
/// | torso | chest circumference 105 cm | 0.167 |
/// | pelvis | waist circumference 94 cm | 0.150 |
/// | upper arm | biceps circumference 35 cm | 0.056 |
/// | lower arm | forearm circumference 30 cm | 0.048 |
/// | hand | hand breadth 9 cm (half), hand length 19 cm | 0.045 |
/// | thigh | thigh circumference 62 cm | 0.099 |
/// | shin | calf circumference 39 cm | 0.062 |
/// | foot | foot breadth 10 cm (half), foot length 27 cm | 0.050 |
pub const SEGMENTS: [Segment; 15] = [
    Segment {
        name: "head",
        ends: SegmentEnds::Bone(NECK, HEAD),
        radius: 0.091,
    },
    Segment {
        name: "torso",
        ends: SegmentEnds::Bone(SPINE, THORAX),
        radius: 0.167,
    },
    Segment {
        name: "pelvis",
        ends: SegmentEnds::Bone(HIP, SPINE),
        radius: 0.150,
    },
    Segment {
        name: "left_upper_arm",
        ends: SegmentEnds::Bone(L_SHOULDER, L_ELBOW),
        radius: 0.056,
    },
    Segment {
        name: "left_lower_arm",
        ends: SegmentEnds::Bone(L_ELBOW, L_WRIST),
        radius: 0.048,
    },
    Segment {
        name: "left_hand",
        ends: SegmentEnds::Hand {
            elbow: L_ELBOW,
            wrist: L_WRIST,
            length: 0.19 - 0.045,
        },
        radius: 0.045,
    },
    Segment {
        name: "right_upper_arm",
        ends: SegmentEnds::Bone(R_SHOULDER, R_ELBOW),
        radius: 0.056,
    },
    Segment {
        name: "right_lower_arm",
        ends: SegmentEnds::Bone(R_ELBOW, R_WRIST),
        radius: 0.048,
    },
    Segment {
        name: "right_hand",
        ends: SegmentEnds::Hand {
            elbow: R_ELBOW,
            wrist: R_WRIST,
            length: 0.19 - 0.045,
        },
        radius: 0.045,
    },
    Segment {
        name: "left_thigh",
        ends: SegmentEnds::Bone(L_HIP, L_KNEE),
        radius: 0.099,
    },
    Segment {
        name: "left_shin",
        ends: SegmentEnds::Bone(L_KNEE, L_ANKLE),
        radius: 0.062,
    },
    Segment {
        name: "left_foot",
        ends: SegmentEnds::Foot {
            ankle: L_ANKLE,
            length: 0.16,
        },
        radius: 0.050,
    },
    Segment {
        name: "right_thigh",
        ends: SegmentEnds::Bone(R_HIP, R_KNEE),
        radius: 0.099,
    },
    Segment {
        name: "right_shin",
        ends: SegmentEnds::Bone(R_KNEE, R_ANKLE),
        radius: 0.062,
    },
    Segment {
        name: "right_foot",
        ends: SegmentEnds::Foot {
            ankle: R_ANKLE,
            length: 0.16,
        },
        radius: 0.050,
    },
];

/// One capsule of a posed human, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// Segment start (cap centre).
    pub a: Point3<f64>,
    /// Segment end (cap centre).
    pub b: Point3<f64>,
    /// Radius, m.
    pub radius: f64,
}

/// The capsules of a 17-joint pose, in [`SEGMENTS`] order.
pub fn capsules(pose: &[Point3<f64>; 17]) -> [Capsule; 15] {
    // Heading: the left-pointing hip axis crossed with up.
    let lateral = pose[L_HIP] - pose[R_HIP];
    let mut forward = lateral.cross(&Vector3::z());
    forward.z = 0.0;
    let forward = forward.try_normalize(1e-9).unwrap_or_else(Vector3::x);
    std::array::from_fn(|k| {
        let s = &SEGMENTS[k];
        let (a, b) = match s.ends {
            SegmentEnds::Bone(i, j) => (pose[i], pose[j]),
            SegmentEnds::Hand {
                elbow,
                wrist,
                length,
            } => {
                let dir = (pose[wrist] - pose[elbow])
                    .try_normalize(1e-9)
                    .unwrap_or(-Vector3::z());
                (pose[wrist], pose[wrist] + dir * length)
            }
            SegmentEnds::Foot { ankle, length } => {
                let a = pose[ankle];
                let mut b = a + forward * length;
                // Toward the floor, never below a cap resting on it.
                b.z = (a.z - 0.03).max(s.radius);
                (a, b)
            }
        };
        Capsule {
            a,
            b,
            radius: s.radius,
        }
    })
}
