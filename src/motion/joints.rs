//! Named joint sets and their averaging rules.

use serde::{Deserialize, Serialize};
use std::fmt;

use super::Motion;
use std::str::FromStr;

/// A named subset of the 32 Human3.6M joints, as used by the literature.
///
/// Errors are averaged over the joints of the set: `J17` over its 17 joints,
/// `J22` over its 22 joints, `J32` over all 32 (the rule behind the published
/// figures, which equals copying duplicates and static joints from ground
/// truth in the root-relative convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum JointSet {
    /// 17 joints: 3D pose estimation and stochastic prediction.
    J17,
    /// 22 joints: what deterministic predictors since Mao et al. 2019 predict.
    J22,
    /// All 32 joints.
    J32,
}

/// Indices of the 17-joint set in the 32-joint skeleton.
pub const J17_INDICES: [usize; 17] = [0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27];
/// Parents within the 17-joint set (`-1` for the root).
pub const J17_PARENTS: [i32; 17] = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15];
/// Names of the 17 joints, in order.
pub const J17_NAMES: [&str; 17] = [
    "hip",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "spine",
    "thorax",
    "neck",
    "head",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
];
/// Indices of the 22-joint set in the 32-joint skeleton.
pub const J22_INDICES: [usize; 22] = [
    2, 3, 4, 5, 7, 8, 9, 10, 12, 13, 14, 15, 17, 18, 19, 21, 22, 25, 26, 27, 29, 30,
];
const J32_INDICES: [usize; 32] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25,
    26, 27, 28, 29, 30, 31,
];

impl JointSet {
    /// Indices of the set's joints in the 32-joint skeleton.
    pub fn indices(self) -> &'static [usize] {
        match self {
            JointSet::J17 => &J17_INDICES,
            JointSet::J22 => &J22_INDICES,
            JointSet::J32 => &J32_INDICES,
        }
    }

    /// Number of joints in the set.
    pub fn len(self) -> usize {
        self.indices().len()
    }

    /// Always false: every set has joints (kept for clippy's `len` rule).
    pub fn is_empty(self) -> bool {
        false
    }

    /// The number as written on the command line (17, 22 or 32).
    pub fn count(self) -> usize {
        self.len()
    }
}

/// The joints of the 32 outside the 22-joint set that never move in the
/// root-relative convention (hips, both hip bases, spine base).
pub const J32_STATIC: [usize; 4] = [0, 1, 6, 11];
/// The duplicated joints of the 32 outside the 22-joint set, each with the
/// twin it coincides with (shoulder bases on the thorax, thumbs and wrist
/// ends on their hands and wrists).
pub const J32_TWINS: [(usize, usize); 6] =
    [(16, 13), (20, 19), (23, 22), (24, 13), (28, 27), (31, 30)];

/// A 22-joint motion completed to the 32 joints as the literature scores
/// it (Mao et al. 2019 and the works after): the 22 from `predicted`, each
/// duplicate copied from its twin, each static joint from `truth` (32
/// joints, the same frames).
///
/// # Panics
/// If `predicted` is not 22 joints, `truth` not 32, or their frames differ
/// (caller bugs: eval checks the shapes first).
pub fn complete_j22_to_j32(predicted: &Motion, truth: &Motion) -> Motion {
    assert_eq!(predicted.joints(), J22_INDICES.len(), "a 22-joint motion");
    assert_eq!(truth.joints(), J32_INDICES.len(), "a 32-joint truth");
    assert_eq!(predicted.frames(), truth.frames(), "the same frames");
    let mut positions = Vec::with_capacity(truth.positions().len());
    for t in 0..truth.frames() {
        let mut frame = truth.frame(t).to_vec();
        for (k, &j) in J22_INDICES.iter().enumerate() {
            frame[j] = predicted.frame(t)[k];
        }
        for (dup, twin) in J32_TWINS {
            frame[dup] = frame[twin];
        }
        positions.extend(frame);
    }
    Motion::new(J32_INDICES.len(), positions)
}

impl fmt::Display for JointSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.len())
    }
}

impl FromStr for JointSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "17" | "J17" | "j17" => Ok(JointSet::J17),
            "22" | "J22" | "j22" => Ok(JointSet::J22),
            "32" | "J32" | "j32" => Ok(JointSet::J32),
            other => Err(format!(
                "unknown joint set '{other}': expected 17, 22 or 32"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::PARENTS;

    #[test]
    fn j17_parents_match_the_skeleton() {
        // The parent within the set is the nearest ancestor in the set, with
        // the shoulder bases (16, 24) standing for their twin, the thorax (13).
        for (k, &joint) in J17_INDICES.iter().enumerate().skip(1) {
            let mut a = PARENTS[joint];
            while a >= 0 && !J17_INDICES.contains(&(a as usize)) {
                a = if a == 16 || a == 24 {
                    13
                } else {
                    PARENTS[a as usize]
                };
            }
            let expected = J17_INDICES.iter().position(|&j| j as i32 == a).unwrap() as i32;
            assert_eq!(J17_PARENTS[k], expected, "joint {joint}");
        }
    }

    #[test]
    fn the_22_and_the_rest_make_the_32() {
        let mut seen = [0; 32];
        for &j in J22_INDICES.iter().chain(&J32_STATIC) {
            seen[j] += 1;
        }
        for (dup, twin) in J32_TWINS {
            seen[dup] += 1;
            assert!(J22_INDICES.contains(&twin), "twin {twin} is predicted");
        }
        assert_eq!(seen, [1; 32], "each of the 32 exactly once");
    }

    #[test]
    fn completion_takes_predictions_twins_and_static_truth() {
        let p = |j: usize, s: f64| nalgebra::Vector3::new(j as f64, s, 0.0);
        let truth = Motion::new(32, (0..64).map(|k| p(k % 32, 1.0)).collect());
        let pred = Motion::new(22, (0..44).map(|k| p(k % 22, 2.0)).collect());
        let full = complete_j22_to_j32(&pred, &truth);
        assert_eq!((full.joints(), full.frames()), (32, 2));
        for t in 0..2 {
            let f = full.frame(t);
            assert_eq!(f[0], p(0, 1.0), "static from truth");
            assert_eq!(f[11], p(11, 1.0));
            assert_eq!(f[13], p(9, 2.0), "13 is the 22-set's 10th joint");
            assert_eq!(f[16], f[13], "a duplicate from its twin");
            assert_eq!(f[31], f[30]);
        }
    }

    #[test]
    fn parses_counts() {
        assert_eq!("17".parse::<JointSet>().unwrap(), JointSet::J17);
        assert_eq!("32".parse::<JointSet>().unwrap().len(), 32);
        assert!("18".parse::<JointSet>().is_err());
    }
}
