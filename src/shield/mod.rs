//! The safety shield of `<condition>+shield`: at every control tick it
//! verifies the next command before the motors get it, and executes the
//! last verified failsafe when the check fails (after SaRA, Schepp et al.
//! 2022, the shield behind human-robot-gym).
//!
//! The check: the command is held for one control period, then the arm
//! brakes along its direction of motion to rest ([`braking::Braking`]).
//! Along that whole path, sampled every half control period, no collision
//! proxy of the arm (the shapes that contain its colliders, grown by the
//! tracking margin and by how far the proxy moves between samples) may meet
//! any person's reachable set ([`reach::HumanReach`]: the capsules of the
//! latest observed pose grown by the speed bound (the upper body's, or the
//! legs') times the time since the observation, plus the observation's
//! error) while the proxy moves faster
//! than the certified contact speed. Under the `stop` rule that speed is 0
//! (the arm is still when a person can touch it); under `pfl` it is the
//! body region's ISO/TS 15066 permissible speed less the person's own
//! speed bound (their relative speed), 0 where that is negative.
//!
//! Why this is safe: a verified command leaves a failsafe that was itself
//! verified against a reachable set that contains every later one (the
//! person cannot be anywhere the bound excludes), so executing it stays
//! safe whatever the person does within the bounds. The premise is the
//! bounds: a person faster than `human_speed_m_s`, or an arm further from
//! its command than `tracking_margin_m`, is outside what is certified.

pub mod braking;
pub mod reach;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::plan::geometry::capsule_distance;
use crate::plan::{MotorCommand, PlanRobot};
use crate::robot::RobotModel;
use crate::sim::World;
use crate::sim::pfl::{BodyRegion, PflTable, STILL_SPEED};
use braking::Braking;
use reach::{HumanReach, SpeedBounds};

/// Multiples of the sensor's noise σ in a scenario's default observation
/// margin.
pub const NOISE_MARGIN_SIGMAS: f64 = 4.5;

/// A proxy slower than this between two samples is still, m/s (half the
/// monitor's [`STILL_SPEED`], for the sampling's approximation).
const STILL_PROXY_SPEED: f64 = 0.5 * STILL_SPEED;

/// A joint slower than this is settled, rad/s (well below what moves a
/// point 1 m out at the monitor's [`STILL_SPEED`]).
const SETTLED_RAD_S: f64 = 1e-3;

/// What a settling arm's points are taken to move at, m/s (for the `pfl`
/// rule): about the residual speeds seen after a commanded stop at the
/// world's default motor gains (joint speeds up to 0.09 rad/s in the first
/// 40 ms, then below 0.03 rad/s), and above the monitor's [`STILL_SPEED`],
/// so the `stop` rule keeps a settling arm away from people.
const SETTLING_SPEED: f64 = 0.1;

/// What the shield certifies about any contact with a person.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShieldRule {
    /// The arm is stopped before any point of the person can reach it.
    #[default]
    Stop,
    /// The arm's points near a body region are no faster than the region's
    /// ISO/TS 15066 permissible speed less the person's own speed bound
    /// (the relative speed of the contact); stop where that is below 0.
    Pfl,
}

/// A shield's settings (a scenario's `[shield]` with its defaults filled).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShieldConfig {
    /// The person's speed bounds.
    pub speed: SpeedBounds,
    /// Age of the shield's observation, s.
    pub latency_s: f64,
    /// Error of an observed joint position, m.
    pub measurement_margin_m: f64,
    /// Deceleration of every joint on the braking path, rad/s².
    pub braking_rad_s2: f64,
    /// How far the arm may be from its command, m.
    pub tracking_margin_m: f64,
    /// How long the arm may move after a commanded stop, s.
    pub settle_s: f64,
    /// What a contact is certified to be.
    pub rule: ShieldRule,
}

impl Default for ShieldConfig {
    /// SaRA's 2 m/s (4 m/s for the legs), no latency, noise or margin
    /// beyond the tracking's, the arm braking at 8 rad/s² and settling in
    /// 0.2 s, the `stop` rule.
    fn default() -> Self {
        ShieldConfig {
            speed: SpeedBounds {
                upper_body: 2.0,
                legs: 4.0,
            },
            latency_s: 0.0,
            measurement_margin_m: 0.0,
            braking_rad_s2: 8.0,
            tracking_margin_m: 0.03,
            settle_s: 0.2,
            rule: ShieldRule::Stop,
        }
    }
}

/// Errors setting up a shield.
#[derive(Debug, thiserror::Error)]
pub enum ShieldError {
    /// The robot lacks what the braking model needs.
    #[error(
        "{robot}: joint '{joint}' has {what}; the shield's braking model needs finite positive velocity and effort limits in the URDF"
    )]
    Limits {
        /// Robot name.
        robot: String,
        /// Joint name.
        joint: String,
        /// What is missing.
        what: String,
    },
    /// The planner's view of the robot could not be built.
    #[error("{0}")]
    Robot(String),
}

/// What the shield did over an episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ShieldStats {
    /// Times the shield took over from the condition (a failed check after a
    /// verified one).
    pub interventions: usize,
    /// Control ticks whose command failed the check.
    pub rejected_ticks: usize,
    /// Control ticks checked.
    pub checked_ticks: usize,
    /// Time the failsafe was braking, s.
    pub braking_s: f64,
    /// Time the failsafe held the arm at rest, s.
    pub stopped_s: f64,
}

/// The shield of one episode.
#[derive(Debug)]
pub struct Shield {
    robot: PlanRobot,
    decel: f64,
    settle: f64,
    tracking_margin: f64,
    period: f64,
    /// Certified contact speed per human segment, m/s.
    allowed: [f64; 15],
    human_speed: SpeedBounds,
    latency: f64,
    measurement_margin: f64,
    failsafe: Option<Braking>,
    taken_over: bool,
    stats: ShieldStats,
}

impl Shield {
    /// The shield of `model` at `base` under `config`, at a control rate of
    /// `control_hz`, with the body-region limits `pfl` and the arm's
    /// effective mass `robot_mass_kg` (for the `pfl` rule). Refuses a robot
    /// without velocity or effort limits.
    pub fn new(
        model: &RobotModel,
        base: Isometry3<f64>,
        config: &ShieldConfig,
        control_hz: u32,
        pfl: &PflTable,
        robot_mass_kg: f64,
    ) -> Result<Self, ShieldError> {
        for &j in &model.dof_joints {
            let joint = &model.joints[j];
            for (what, v) in [("velocity", joint.velocity), ("effort", joint.effort)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(ShieldError::Limits {
                        robot: model.name.clone(),
                        joint: joint.name.clone(),
                        what: format!("{what} limit {v}"),
                    });
                }
            }
        }
        let robot = PlanRobot::new(model, base).map_err(|e| ShieldError::Robot(e.to_string()))?;
        let names = World::segment_names();
        let bounds = config.speed;
        let allowed = std::array::from_fn(|k| match config.rule {
            ShieldRule::Stop => 0.0,
            ShieldRule::Pfl => BodyRegion::of_segment(names[k]).map_or(0.0, |r| {
                (pfl.permissible_speed(r, robot_mass_kg) - bounds.of_segment(k)).max(0.0)
            }),
        });
        Ok(Shield {
            robot,
            decel: config.braking_rad_s2,
            settle: config.settle_s,
            tracking_margin: config.tracking_margin_m,
            period: 1.0 / control_hz as f64,
            allowed,
            human_speed: bounds,
            latency: config.latency_s,
            measurement_margin: config.measurement_margin_m,
            failsafe: None,
            taken_over: false,
            stats: ShieldStats::default(),
        })
    }

    /// How old the shield's observation of a person is, s.
    pub fn latency(&self) -> f64 {
        self.latency
    }

    /// The reachable set of a person observed (noisily) in `pose`, true at
    /// `observed_at`.
    pub fn reach(&self, pose: &[nalgebra::Point3<f64>; 17], observed_at: f64) -> HumanReach {
        HumanReach::new(pose, observed_at, self.human_speed, self.measurement_margin)
    }

    /// What the shield did so far.
    pub fn stats(&self) -> ShieldStats {
        self.stats
    }

    /// Whether the failsafe is being executed.
    pub fn has_taken_over(&self) -> bool {
        self.taken_over
    }

    /// The command to send at control tick `t0` with the arm measured at
    /// `(q, qd)`: `candidate` if its failsafe is verified against `people`,
    /// else the last verified failsafe's command.
    pub fn filter(
        &mut self,
        t0: f64,
        (q, qd): (&[f64], &[f64]),
        candidate: &MotorCommand,
        people: &[HumanReach],
    ) -> MotorCommand {
        self.stats.checked_ticks += 1;
        // The arm settles after any motion, commanded or still ringing.
        let moving = candidate
            .qd
            .iter()
            .chain(qd)
            .any(|v| v.abs() > SETTLED_RAD_S);
        let settle = if moving { self.settle } else { 0.0 };
        if let Some(b) = self.verify(t0, q, candidate, settle, people) {
            self.failsafe = Some(b);
            self.taken_over = false;
            return candidate.clone();
        }
        self.stats.rejected_ticks += 1;
        if !self.taken_over {
            self.stats.interventions += 1;
            self.taken_over = true;
        }
        // Before any verified command the arm is at rest where it is.
        let failsafe = self
            .failsafe
            .get_or_insert_with(|| Braking::new(t0, q.to_vec(), vec![0.0; q.len()], 1.0, 0.0));
        if t0 < failsafe.still_time() {
            self.stats.braking_s += self.period;
        } else {
            self.stats.stopped_s += self.period;
        }
        let (q, qd) = failsafe.sample(t0);
        MotorCommand { q, qd }
    }

    /// The failsafe of `candidate` if the path it commits to (one control
    /// period of the command, then braking) is verified.
    fn verify(
        &self,
        t0: f64,
        q: &[f64],
        candidate: &MotorCommand,
        settle: f64,
        people: &[HumanReach],
    ) -> Option<Braking> {
        let dt = self.period;
        let q1: Vec<f64> = candidate
            .q
            .iter()
            .zip(&candidate.qd)
            .map(|(q, v)| q + v * dt)
            .collect();
        let braking = Braking::new(
            t0 + dt,
            q1.clone(),
            candidate.qd.clone(),
            self.decel,
            settle,
        );
        // (time, configuration) along the committed path; the last span
        // (the settling at the final configuration) moves however little
        // the samples show.
        let mut path = vec![(t0, q.to_vec()), (t0 + dt, q1)];
        let h = 0.5 * dt;
        let mut t = t0 + dt;
        while t < braking.stop_time() {
            t = (t + h).min(braking.stop_time());
            path.push((t, braking.sample(t).0));
        }
        let settling = braking.settle > 0.0;
        if settling {
            let last = path[path.len() - 1].1.clone();
            path.push((braking.still_time(), last));
        }
        let states: Vec<_> = path
            .iter()
            .map(|(_, q)| self.robot.kinematics.proxy_capsules(q, &self.robot.proxies))
            .collect();
        for k in 0..path.len() - 1 {
            let span = (path[k + 1].0 - path[k].0).max(1e-9);
            let t_end = path[k + 1].0;
            let settle_span = settling && k + 2 == path.len();
            for (p, (a, b)) in states[k].iter().zip(&states[k + 1]).enumerate() {
                if !self.robot.moving[p] {
                    continue;
                }
                let sweep = (b.0 - a.0).norm().max((b.1 - a.1).norm());
                let speed = if settle_span {
                    SETTLING_SPEED
                } else {
                    sweep / span
                };
                if speed < STILL_PROXY_SPEED {
                    continue;
                }
                let r_robot = a.2 + sweep + self.tracking_margin;
                for person in people {
                    for (s, c) in person.capsules.iter().enumerate() {
                        if speed <= self.allowed[s] {
                            continue;
                        }
                        let grow = person.growth(s, t_end);
                        let d = capsule_distance(&a.0, &a.1, r_robot, &c.a, &c.b, c.radius + grow);
                        if d.distance <= 0.0 {
                            return None;
                        }
                    }
                }
            }
        }
        Some(braking)
    }
}
