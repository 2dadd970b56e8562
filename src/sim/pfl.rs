//! ISO/TS 15066 power and force limiting (PFL): the body regions of the
//! standard's Annex A, their limits, the permissible relative speed of a
//! transient contact, and the class of a robot–human contact.
//!
//! Limits are ISO/TS 15066:2016 Annex A: the maximum permissible
//! quasi-static force per body region (Table A.2), the effective spring
//! constant and the effective mass of each region (Table A.3). Transient
//! contact is allowed twice the quasi-static force (A.3.2's factor, the
//! common reading). The permissible relative speed of a transient contact
//! follows from the energy balance of A.3.3 (equation A.6):
//! `v_rel,max = F_max / √(μ k)`, with the reduced mass
//! `μ = (1/m_H + 1/m_R)⁻¹` and the robot's effective mass
//! `m_R = M/2 + m_L` (`M` the mass of the robot's moving parts, `m_L` the
//! payload).

use serde::{Deserialize, Serialize};

use crate::robot::RobotModel;

/// Transient contact may reach this multiple of the quasi-static force.
pub const TRANSIENT_FACTOR: f64 = 2.0;

/// A robot contact point slower than this is a still robot, m/s: a person
/// who walks into it is not struck (human-robot-gym draws the same line at
/// 0.001 m/s for its kinematic robot; a motor-held arm in physics creeps by
/// a few mm/s, so the line here is 0.01 m/s).
pub const STILL_SPEED: f64 = 0.01;

/// An ISO/TS 15066 body region (Annex A, Table A.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyRegion {
    /// Face (the head capsule includes it: its limits are the lower ones of
    /// the head, so they apply to the whole head).
    Face,
    /// Chest.
    Chest,
    /// Pelvis.
    Pelvis,
    /// Upper arms and elbow joints.
    UpperArm,
    /// Lower arms and wrist joints.
    LowerArm,
    /// Hands and fingers.
    Hand,
    /// Thighs and knees.
    Thigh,
    /// Lower legs (the standard lists no feet: the feet take the lower
    /// legs' limits).
    LowerLeg,
}

/// The limits of one body region.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionLimits {
    /// Maximum permissible quasi-static force, N (Table A.2).
    pub max_force_n: f64,
    /// Effective spring constant, N/mm (Table A.3).
    pub spring_n_per_mm: f64,
    /// Effective mass of the region, kg (Table A.3).
    pub mass_kg: f64,
}

impl BodyRegion {
    /// Every region, in table order.
    pub const ALL: [BodyRegion; 8] = [
        BodyRegion::Face,
        BodyRegion::Chest,
        BodyRegion::Pelvis,
        BodyRegion::UpperArm,
        BodyRegion::LowerArm,
        BodyRegion::Hand,
        BodyRegion::Thigh,
        BodyRegion::LowerLeg,
    ];

    /// The region named `name` (as in [`BodyRegion::as_str`]).
    pub fn from_name(name: &str) -> Option<BodyRegion> {
        BodyRegion::ALL.into_iter().find(|r| r.as_str() == name)
    }

    /// The region's name in results.
    pub fn as_str(self) -> &'static str {
        match self {
            BodyRegion::Face => "face",
            BodyRegion::Chest => "chest",
            BodyRegion::Pelvis => "pelvis",
            BodyRegion::UpperArm => "upper_arm",
            BodyRegion::LowerArm => "lower_arm",
            BodyRegion::Hand => "hand",
            BodyRegion::Thigh => "thigh",
            BodyRegion::LowerLeg => "lower_leg",
        }
    }

    /// The region's limits in the standard (ISO/TS 15066:2016 Tables A.2
    /// and A.3).
    pub fn limits(self) -> RegionLimits {
        let (max_force_n, spring_n_per_mm, mass_kg) = match self {
            BodyRegion::Face => (65.0, 75.0, 4.4),
            BodyRegion::Chest => (140.0, 25.0, 40.0),
            BodyRegion::Pelvis => (180.0, 25.0, 40.0),
            BodyRegion::UpperArm => (150.0, 30.0, 3.0),
            BodyRegion::LowerArm => (160.0, 40.0, 2.0),
            BodyRegion::Hand => (140.0, 75.0, 0.6),
            BodyRegion::Thigh => (220.0, 50.0, 75.0),
            BodyRegion::LowerLeg => (130.0, 60.0, 75.0),
        };
        RegionLimits {
            max_force_n,
            spring_n_per_mm,
            mass_kg,
        }
    }

    /// The region of one of the body model's 15 segments (by name).
    pub fn of_segment(segment: &str) -> Option<BodyRegion> {
        let side = segment
            .strip_prefix("left_")
            .or_else(|| segment.strip_prefix("right_"))
            .unwrap_or(segment);
        Some(match side {
            "head" => BodyRegion::Face,
            "torso" => BodyRegion::Chest,
            "pelvis" => BodyRegion::Pelvis,
            "upper_arm" => BodyRegion::UpperArm,
            "lower_arm" => BodyRegion::LowerArm,
            "hand" => BodyRegion::Hand,
            "thigh" => BodyRegion::Thigh,
            "shin" | "foot" => BodyRegion::LowerLeg,
            _ => return None,
        })
    }

    /// The permissible relative speed of a transient contact with a robot
    /// of effective mass `robot_mass_kg` under the standard's limits, m/s.
    pub fn permissible_speed(self, robot_mass_kg: f64) -> f64 {
        self.limits().permissible_speed(robot_mass_kg)
    }
}

impl RegionLimits {
    /// The permissible relative speed of a transient contact with a robot
    /// of effective mass `robot_mass_kg`, m/s (equation A.6 with the
    /// transient force).
    pub fn permissible_speed(&self, robot_mass_kg: f64) -> f64 {
        let mu = 1.0 / (1.0 / self.mass_kg + 1.0 / robot_mass_kg);
        let k = self.spring_n_per_mm * 1000.0;
        TRANSIENT_FACTOR * self.max_force_n / (mu * k).sqrt()
    }
}

/// The limits of every body region: the standard's by default, or a
/// scenario's override (`[pfl.regions]`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PflTable {
    limits: [RegionLimits; 8],
}

impl Default for PflTable {
    fn default() -> Self {
        PflTable {
            limits: BodyRegion::ALL.map(BodyRegion::limits),
        }
    }
}

impl PflTable {
    /// A table with `limits` for every region (indexed as
    /// [`BodyRegion::ALL`]); the scenario checks make sure that each value
    /// is positive.
    pub fn new(limits: [RegionLimits; 8]) -> Self {
        PflTable { limits }
    }

    /// The limits of `region`.
    pub fn limits(&self, region: BodyRegion) -> RegionLimits {
        self.limits[region as usize]
    }

    /// The permissible transient contact speed of `region` against a robot
    /// of effective mass `robot_mass_kg`, m/s.
    pub fn permissible_speed(&self, region: BodyRegion, robot_mass_kg: f64) -> f64 {
        self.limits(region).permissible_speed(robot_mass_kg)
    }
}

/// Why PFL cannot be evaluated for an arm.
#[derive(Debug, thiserror::Error)]
pub enum PflError {
    /// The moving links carry no mass.
    #[error(
        "robot {robot}: its moving links have no mass (<inertial><mass>); ISO/TS 15066 PFL needs the effective mass m_R = M/2 + m_L"
    )]
    Massless {
        /// The robot's name.
        robot: String,
    },
}

/// The robot's effective mass `m_R = M/2 + m_L`, kg: `M` the mass of every
/// link that a movable joint moves, `m_L` the payload.
pub fn effective_mass(model: &RobotModel, payload_kg: f64) -> Result<f64, PflError> {
    let moving = moving_links(model);
    let m: f64 = moving.iter().map(|&l| model.links[l].mass).sum();
    if !(m > 0.0 && m.is_finite()) {
        return Err(PflError::Massless {
            robot: model.name.clone(),
        });
    }
    Ok(m / 2.0 + payload_kg)
}

/// Links below at least one movable joint.
fn moving_links(model: &RobotModel) -> Vec<usize> {
    let mut moving = vec![false; model.links.len()];
    // Joints are visited until nothing changes: a link moves if its parent
    // joint is movable or its parent link moves.
    loop {
        let mut changed = false;
        for j in &model.joints {
            let m = j.kind.is_movable() || moving[j.parent];
            if m && !moving[j.child] {
                moving[j.child] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    (0..model.links.len()).filter(|&l| moving[l]).collect()
}

/// The class of a robot–human contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactClass {
    /// The robot's contact point stayed slower than [`STILL_SPEED`]: the
    /// person touched a still robot.
    RobotStill,
    /// The robot moved, below the permissible speed of the region.
    PflOk,
    /// The robot moved into the person faster than the region permits.
    PflViolation,
}

impl ContactClass {
    /// The class of one tick of contact: the robot point's speed and the
    /// relative approach speed along the contact normal against the
    /// permissible speed.
    pub fn of_tick(robot_speed: f64, relative_speed: f64, permissible: f64) -> ContactClass {
        if robot_speed < STILL_SPEED {
            ContactClass::RobotStill
        } else if relative_speed > permissible {
            ContactClass::PflViolation
        } else {
            ContactClass::PflOk
        }
    }

    /// The name in results.
    pub fn as_str(self) -> &'static str {
        match self {
            ContactClass::RobotStill => "robot_still",
            ContactClass::PflOk => "pfl_ok",
            ContactClass::PflViolation => "pfl_violation",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permissible_speed_follows_the_energy_balance() {
        // Hand, 0.6 kg, 75 N/mm, 140 N; a 10 kg effective robot mass.
        let mu = 1.0 / (1.0 / 0.6 + 1.0 / 10.0);
        let expected = 280.0 / (mu * 75_000.0_f64).sqrt();
        assert!((BodyRegion::Hand.permissible_speed(10.0) - expected).abs() < 1e-12);
        // A heavier robot is allowed less speed.
        assert!(BodyRegion::Hand.permissible_speed(20.0) < expected);
    }

    #[test]
    fn every_segment_has_a_region() {
        for s in crate::motion::body::SEGMENTS {
            assert!(BodyRegion::of_segment(s.name).is_some(), "{}", s.name);
        }
        assert_eq!(
            BodyRegion::of_segment("left_shin"),
            Some(BodyRegion::LowerLeg)
        );
        assert_eq!(BodyRegion::of_segment("tail"), None);
    }

    #[test]
    fn classes_draw_the_line_at_the_still_speed_and_the_limit() {
        assert_eq!(
            ContactClass::of_tick(0.005, 1.0, 0.5),
            ContactClass::RobotStill
        );
        assert_eq!(ContactClass::of_tick(0.2, 0.1, 0.5), ContactClass::PflOk);
        assert_eq!(
            ContactClass::of_tick(0.6, 0.6, 0.5),
            ContactClass::PflViolation
        );
    }
}
