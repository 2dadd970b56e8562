//! The safety shield of `<condition>+shield`: at every control tick it
//! verifies the next command before the motors get it, runs the largest
//! fraction of it that verifies (speed scaling), and executes the last
//! verified failsafe when no fraction does (after SaRA, Schepp et al.
//! 2022, the shield behind human-robot-gym, and ISO/TS 15066 5.5.4's speed
//! reduction).
//!
//! The check: the command (its velocity scaled by a fraction `f` of
//! [`SPEED_SCALES`]) is held for one control period, then the arm brakes
//! along its direction of motion to rest ([`braking::Braking`]) and
//! settles. Along that whole path, sampled every half control period,
//! every collision proxy of the arm (grown by the tracking margin and by
//! how far it can move in a sample) is tested against every person's
//! reachable set ([`reach::HumanReach`]: the capsules of the latest read
//! pose grown by the speed bound times the time since the read, plus the
//! read's margin). Where the two can meet, the proxy's surface speed (a
//! bound from the joint rates: [`crate::robot::Kinematics::capsule_speed_bound`],
//! so a link turning about its own axis counts) must not exceed the
//! certified contact speed of the segment:
//!
//! - `pfl` (the default): the body region's ISO/TS 15066 permissible
//!   transient speed ([`crate::sim::pfl`]; the head at its quasi-static
//!   limit), or its clamping speed where the proxy is within the segment's
//!   thickness of a fixed object, so that a body part could be pinned
//!   against it ([`fixed::FixedGeometry`]). This is the verdict the
//!   monitor applies: the robot's own speed at the contact.
//! - `stop`: 0 (the arm is still wherever a person can touch it).
//!
//! Why this is safe: a verified command leaves a failsafe that was itself
//! verified against a reachable set that contains every later one (the
//! person cannot be anywhere the bounds exclude), so executing it stays
//! safe whatever the person does within the bounds. The premises are
//! watched or bounded: the person's speed at every read
//! ([`premise::PremiseWatch`]; a breach gets the failsafe until the person
//! is back under the bounds), the read's error ([`margin`], a union bound
//! to a stated probability per episode), the arm's distance from the
//! certified path (measured at every tick against `tracking_margin_m`) and
//! its settling (measured against the bound it was verified with, [`settling`]).

pub mod braking;
mod error;
pub mod fit;
pub mod fixed;
mod forecast;
pub mod margin;
pub mod premise;
pub mod reach;
pub mod settling;
mod span;
pub mod ssm;
mod stats;

use std::time::Instant;

use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::robot::{MotorCommand, PlacedCapsule, ProxyArm, RobotModel};
use crate::sim::World;
use crate::sim::pfl::{BodyRegion, PflTable, STILL_SPEED};
use braking::Braking;
pub use error::ShieldError;
use fixed::FixedGeometry;
use premise::PremiseWatch;
use reach::{HumanReach, ReachBounds, SpeedBounds};
use settling::{CatchUp, ServoCatchUp, SettleModel};
pub use settling::{PANDA_SETTLE_GAIN, PANDA_SETTLE_S, SETTLE_FLOOR_M_S, panda_settling};
use span::SpanProxies;
pub use stats::ShieldStats;

/// The fractions of the commanded velocity the shield tries, largest
/// first; below the last it runs the failsafe.
pub const SPEED_SCALES: [f64; 7] = [1.0, 0.6, 0.35, 0.2, 0.1, 0.05, 0.025];

/// A proxy slower than this is still, m/s (half the monitor's
/// [`STILL_SPEED`], for the sampling's approximation).
const STILL_PROXY_SPEED: f64 = 0.5 * STILL_SPEED;

/// A joint slower than this is settled, rad/s (well below what moves a
/// point 1 m out at the monitor's [`STILL_SPEED`]).
const SETTLED_RAD_S: f64 = 1e-3;

/// What the shield certifies about any contact with a person.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShieldRule {
    /// The arm is stopped before any point of the person can reach it.
    Stop,
    /// The arm's points that a person can reach are no faster than the
    /// touched region's ISO/TS 15066 permissible speed (the robot's own
    /// speed, the monitor's verdict; clamping limits near fixed objects).
    #[default]
    Pfl,
}

/// A shield's settings (a scenario's `[shield]` with its defaults filled).
#[derive(Clone, Debug, PartialEq)]
pub struct ShieldConfig {
    /// The person's speed bounds and travel envelope.
    pub reach: ReachBounds,
    /// Age of the shield's observation, s.
    pub latency_s: f64,
    /// Error bound of a read joint position, m (the hand and foot tips
    /// get more: [`margin::tip_margin`]).
    pub measurement_margin_m: f64,
    /// Deceleration of every joint on the braking path, rad/s².
    pub braking_rad_s2: f64,
    /// How far the arm may be from its command, m.
    pub tracking_margin_m: f64,
    /// How fast and how long the arm may move after a commanded stop.
    pub settling: SettleModel,
    /// How the motors close the distance to their last target once the
    /// command stops ([`crate::sim::WorldConfig::servo_poles`]): added to
    /// the settling bound in proportion to the arm's distance from it.
    pub catch_up: ServoCatchUp,
    /// What a contact is certified to be.
    pub rule: ShieldRule,
}

impl Default for ShieldConfig {
    /// SaRA's 2 m/s (4 m/s for the legs), no latency, noise or margin
    /// beyond the tracking's, the arm braking at 8 rad/s² and settling as
    /// the Panda-like arm does ([`PANDA_SETTLING`]), the `pfl` rule.
    fn default() -> Self {
        ShieldConfig {
            reach: ReachBounds::speed_only(SpeedBounds {
                trunk: 2.0,
                upper_body: 2.0,
                legs: 4.0,
            }),
            latency_s: 0.0,
            measurement_margin_m: 0.0,
            braking_rad_s2: 8.0,
            tracking_margin_m: 0.03,
            settling: panda_settling(),
            catch_up: ServoCatchUp::from_poles(crate::sim::WorldConfig::default().servo_poles()),
            rule: ShieldRule::Pfl,
        }
    }
}

/// The shield's decision at one control tick.
#[derive(Clone, Debug, PartialEq)]
pub struct ShieldDecision {
    /// The command to send.
    pub command: MotorCommand,
    /// The fraction of the plan's speed it runs at (the failsafe's velocity
    /// fraction while it brakes, 0 at rest): how far the plan's clock moves.
    pub scale: f64,
    /// Whether the failsafe runs.
    pub failsafe: bool,
}

/// The last verified path: the failsafe to run, the fraction of the
/// command it came from, and what was checked (for the recording).
#[derive(Clone, Debug)]
struct Failsafe {
    braking: Braking,
    scale: f64,
    /// The fastest proxy speed the path's settling bound starts from, m/s.
    braked_from: f64,
    /// The settling staircase of the path (where its braking starts).
    settling: SettleModel,
    /// The motors' catch-up it was verified with.
    catch_up: CatchUp,
}

/// A verified command's failsafe: its braking, the speed its settling
/// bound starts from, the staircase that applies and the configurations
/// checked.
struct Verified {
    braking: Braking,
    braked_from: f64,
    settling: SettleModel,
    catch_up: CatchUp,
    path: Vec<Vec<f64>>,
}

/// The shield of one episode.
#[derive(Debug)]
pub struct Shield {
    arm: ProxyArm,
    /// Whether each proxy is below a movable joint (on its axis or not).
    movable: Vec<bool>,
    fixed: FixedGeometry,
    decel: f64,
    settling: SettleModel,
    catch_up: ServoCatchUp,
    tracking_margin: f64,
    /// The tracking error measured at this tick, m: with the distance to
    /// the command's position, the lag the settling bound's catch-up term
    /// starts from.
    lag_m: f64,
    period: f64,
    /// Certified transient contact speed per human segment, m/s.
    transient: [f64; 15],
    /// Certified clamping contact speed per human segment, m/s.
    clamping: [f64; 15],
    human_reach: ReachBounds,
    latency: f64,
    measurement_margin: f64,
    failsafe: Option<Failsafe>,
    /// Where the certified path puts the arm at the next control tick.
    expected: Option<Vec<f64>>,
    premise: PremiseWatch,
    taken_over: bool,
    scale_sum: f64,
    stats: ShieldStats,
    /// The configurations of the last verified path (for the recording).
    last_path: Vec<Vec<f64>>,
}

impl Shield {
    /// The shield of `model` at `base` under `config`, at a control rate of
    /// `control_hz`, with the body-region limits `pfl`, the arm's effective
    /// mass `robot_mass_kg` and the cell's fixed objects `fixed`. Refuses a
    /// robot without velocity or effort limits.
    pub fn new(
        model: &RobotModel,
        base: Isometry3<f64>,
        config: &ShieldConfig,
        control_hz: u32,
        (pfl, robot_mass_kg): (&PflTable, f64),
        fixed: FixedGeometry,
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
        if let Some(a) = config
            .settling
            .away
            .as_ref()
            .filter(|a| a.joint >= model.dof())
        {
            return Err(ShieldError::SettleJoint {
                robot: model.name.clone(),
                joint: a.joint,
                dof: model.dof(),
            });
        }
        let arm = ProxyArm::new(model, base).map_err(|e| ShieldError::Robot(e.to_string()))?;
        let names = World::segment_names();
        let limit = |clamped: bool| -> [f64; 15] {
            std::array::from_fn(|k| match config.rule {
                ShieldRule::Stop => 0.0,
                ShieldRule::Pfl => BodyRegion::of_segment(names[k])
                    .map_or(0.0, |r| pfl.permissible_speed(r, robot_mass_kg, clamped)),
            })
        };
        let movable = arm
            .proxies
            .iter()
            .map(|p| arm.kinematics.is_moved(p.link))
            .collect();
        Ok(Shield {
            arm,
            movable,
            fixed,
            decel: config.braking_rad_s2,
            settling: config.settling.clone(),
            catch_up: config.catch_up,
            tracking_margin: config.tracking_margin_m,
            lag_m: 0.0,
            period: 1.0 / control_hz as f64,
            transient: limit(false),
            clamping: limit(true),
            human_reach: config.reach,
            latency: config.latency_s,
            measurement_margin: config.measurement_margin_m,
            failsafe: None,
            expected: None,
            premise: PremiseWatch::default(),
            taken_over: false,
            scale_sum: 0.0,
            stats: ShieldStats::default(),
            last_path: Vec::new(),
        })
    }

    /// How old the shield's observation of a person is, s.
    pub fn latency(&self) -> f64 {
        self.latency
    }

    /// The reachable set of person `i` read in `pose`, true at
    /// `observed_at`; the read is checked against the speed bounds.
    pub fn observe(&mut self, i: usize, pose: &[Point3<f64>; 17], observed_at: f64) -> HumanReach {
        let reach = self.reach_of(pose, observed_at);
        self.premise.observe(
            i,
            &reach.capsules,
            &reach.margins,
            observed_at,
            &self.human_reach,
        );
        reach
    }

    /// Whether a person is over the speed bounds at their last read.
    pub fn premise_breached(&self) -> bool {
        self.premise.breached()
    }

    /// What the shield did so far.
    pub fn stats(&self) -> ShieldStats {
        let mut s = self.stats.clone();
        s.premise_breaches = self.premise.breaches;
        s.premise_breach_reads = self.premise.breach_reads;
        s.mean_speed_scale = if s.checked_ticks > 0 {
            self.scale_sum / s.checked_ticks as f64
        } else {
            0.0
        };
        s
    }

    /// Whether the failsafe is being executed.
    pub fn has_taken_over(&self) -> bool {
        self.taken_over
    }

    /// Each person's reachable set as the last check used it: the capsules
    /// grown to the end of the verified path (for the recording).
    pub fn checked_reach(&self, people: &[HumanReach]) -> Vec<Vec<crate::motion::body::Capsule>> {
        let end = self
            .failsafe
            .as_ref()
            .map_or(0.0, |f| f.braking.still_time());
        people
            .iter()
            .map(|p| {
                p.capsules
                    .iter()
                    .enumerate()
                    .map(|(s, c)| crate::motion::body::Capsule {
                        radius: c.radius + p.growth(s, end),
                        ..*c
                    })
                    .collect()
            })
            .collect()
    }

    /// The arm's proxies along the last verified path (for the recording).
    pub fn verified_proxies(&self) -> Vec<Vec<PlacedCapsule>> {
        self.last_path
            .iter()
            .map(|q| self.arm.kinematics.proxy_capsules(q, &self.arm.proxies))
            .collect()
    }

    /// The command to send at control tick `t0` with the arm measured at
    /// `(q, qd)`: the largest fraction of `candidate`'s speed (at most
    /// `max_scale`) whose failsafe is verified against `people`, else the
    /// last verified failsafe. `candidate(f)` is the plan's command at the
    /// fraction `f` of its speed. With `ahead` (the people where a forecast
    /// puts them a little later, as [`HumanReach`]es grown from now) the
    /// fraction must verify against those too; when none does, the arm
    /// yields: it runs the slowest fraction that verifies against `people`.
    pub fn filter(
        &mut self,
        t0: f64,
        (q, qd): (&[f64], &[f64]),
        candidate: impl Fn(f64) -> MotorCommand,
        people: &[HumanReach],
        ahead: &[HumanReach],
        max_scale: f64,
    ) -> ShieldDecision {
        let started = Instant::now();
        self.stats.checked_ticks += 1;
        self.measure_tracking(t0, q, qd);
        let decision = self.decide(t0, (q, qd), candidate, (people, ahead), max_scale);
        self.scale_sum += decision.scale;
        let ms = started.elapsed().as_secs_f64() * 1e3;
        self.stats.check_ms.push((ms * 1e3).round() / 1e3);
        decision
    }

    fn decide(
        &mut self,
        t0: f64,
        (q, qd): (&[f64], &[f64]),
        candidate: impl Fn(f64) -> MotorCommand,
        (people, ahead): (&[HumanReach], &[HumanReach]),
        max_scale: f64,
    ) -> ShieldDecision {
        if !self.premise.breached() {
            let top = max_scale.clamp(0.0, 1.0);
            let ladder = if top > 0.0 {
                SPEED_SCALES.map(|f| f * top).to_vec()
            } else {
                vec![0.0]
            };
            // The slowest fraction verified against the people now, should
            // none also verify against the forecast.
            let mut slowest = None;
            for f in ladder {
                let cmd = candidate(f);
                // The arm settles after any motion, commanded or still ringing.
                let moving = cmd.qd.iter().chain(qd).any(|v| v.abs() > SETTLED_RAD_S);
                if let Some(v) = self.verify(t0, (q, qd), &cmd, moving, people) {
                    if ahead.is_empty() || self.verify(t0, (q, qd), &cmd, moving, ahead).is_some() {
                        return self.run_verified(f, cmd, v);
                    }
                    slowest = Some((f, cmd, v));
                }
            }
            if let Some((f, cmd, v)) = slowest {
                self.stats.yielded_ticks += 1;
                return self.run_verified(f, cmd, v);
            }
        }
        self.stats.rejected_ticks += 1;
        if !self.taken_over {
            self.stats.interventions += 1;
            self.taken_over = true;
        }
        // Before any verified command the arm is at rest where it is.
        let failsafe = self.failsafe.get_or_insert_with(|| Failsafe {
            braking: Braking::new(t0, q.to_vec(), vec![0.0; q.len()], 1.0, 0.0),
            scale: 0.0,
            braked_from: 0.0,
            settling: self.settling.along(q, q),
            catch_up: CatchUp::NONE,
        });
        let b = &failsafe.braking;
        if t0 < b.still_time() {
            self.stats.braking_s += self.period;
        } else {
            self.stats.stopped_s += self.period;
        }
        let (cmd_q, cmd_qd) = b.sample(t0);
        let scale = failsafe.scale * b.velocity_fraction(t0);
        self.expected = Some(b.sample(t0 + self.period).0);
        ShieldDecision {
            command: MotorCommand {
                q: cmd_q,
                qd: cmd_qd,
            },
            scale,
            failsafe: true,
        }
    }

    /// Runs `cmd`, the fraction `f` of the plan's command, whose failsafe
    /// `verified` is: it becomes the failsafe to fall back on.
    fn run_verified(&mut self, f: f64, cmd: MotorCommand, verified: Verified) -> ShieldDecision {
        let Verified {
            braking,
            braked_from,
            settling,
            catch_up,
            path,
        } = verified;
        self.expected = Some(braking.q0.clone());
        self.failsafe = Some(Failsafe {
            braking,
            scale: f,
            braked_from,
            settling,
            catch_up,
        });
        self.last_path = path;
        self.taken_over = false;
        if f < 1.0 {
            self.stats.scaled_ticks += 1;
        }
        ShieldDecision {
            command: cmd,
            scale: f,
            failsafe: false,
        }
    }

    /// Compares the measured arm with where the certified path put it, and
    /// a settling arm's speed with what the check assumed.
    fn measure_tracking(&mut self, t0: f64, q: &[f64], qd: &[f64]) {
        if let Some(expected) = &self.expected {
            let err = self.proxy_distance(q, expected);
            self.stats.max_tracking_error_m = self.stats.max_tracking_error_m.max(err);
            self.lag_m = err;
            if err > self.tracking_margin {
                self.stats.tracking_excess_ticks += 1;
            }
        }
        if let Some(f) = self.failsafe.as_ref().filter(|_| self.taken_over) {
            let b = &f.braking;
            if t0 >= b.stop_time() {
                let limit = f
                    .settling
                    .speed_at(t0 - b.stop_time(), f.braked_from, f.catch_up)
                    .max(STILL_SPEED);
                let fastest = self
                    .arm
                    .moving_proxies(q, &[qd])
                    .iter()
                    .map(|p| p.speed)
                    .fold(0.0, f64::max);
                if fastest > limit {
                    self.stats.settle_excess_ticks += 1;
                }
            }
        }
    }

    /// The largest distance between the arm's proxy end points at `a` and
    /// at `b`, m.
    fn proxy_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        let at_a = self.arm.kinematics.proxy_capsules(a, &self.arm.proxies);
        let at_b = self.arm.kinematics.proxy_capsules(b, &self.arm.proxies);
        at_a.iter()
            .zip(&at_b)
            .map(|(a, b)| (a.0 - b.0).norm().max((a.1 - b.1).norm()))
            .fold(0.0, f64::max)
    }

    /// The failsafe of `candidate`, the speed its settling bound starts from
    /// with the staircase that applies, and the configurations checked, if
    /// the path it commits to (one control period of the command, then
    /// braking and, for an arm that is `moving`, settling) is verified.
    fn verify(
        &self,
        t0: f64,
        (q, qd): (&[f64], &[f64]),
        candidate: &MotorCommand,
        moving: bool,
        people: &[HumanReach],
    ) -> Option<Verified> {
        let dt = self.period;
        let q1: Vec<f64> = candidate
            .q
            .iter()
            .zip(&candidate.qd)
            .map(|(q, v)| q + v * dt)
            .collect();
        // The staircase of the braking from q1 to where it stops.
        let mut braking = Braking::new(t0 + dt, q1.clone(), candidate.qd.clone(), self.decel, 0.0);
        let model = self
            .settling
            .along(&q1, &braking.sample(braking.stop_time()).0);
        braking.settle = if moving { model.duration_s() } else { 0.0 };
        // (time, proxies with their speed bounds) along the committed path:
        // now (the measured and the commanded rates), after the period, then
        // the braking every half period, then (settling) the final
        // configuration held until the arm is still. Each span is checked as
        // soon as its end is known, so a failing fraction stops early.
        let h = 0.5 * dt;
        let settling = braking.settle > 0.0;
        let mut configs = vec![q.to_vec(), q1.clone()];
        let mut prev = (t0, self.arm.moving_proxies(q, &[qd, &candidate.qd]));
        let first = self.arm.moving_proxies(&q1, &[&candidate.qd]);
        // The settling bound scales with the fastest point the arm brakes
        // from (now, measured or commanded, and at the braking start).
        let braked_from = prev
            .1
            .iter()
            .chain(&first)
            .fold(0.0f64, |m, p| m.max(p.speed));
        // An arm away from its servo target moves on towards it after the
        // stop: the larger of the lag behind the certified path and how far
        // the arm's surface is from this command's position (after a
        // failsafe the plan's position may be millimetres from where the
        // braking left the arm), bounded from the joint errors.
        let gap: Vec<f64> = candidate.q.iter().zip(q).map(|(c, m)| c - m).collect();
        let surface_gap = self
            .arm
            .moving_proxies(q, &[&gap])
            .iter()
            .fold(0.0f64, |m, p| m.max(p.speed));
        let catch_up = CatchUp {
            servo: self.catch_up,
            lag_m: self.lag_m.max(surface_gap),
        };
        let mut next = Some((t0 + dt, first));
        // The settling window being checked once the braking is over, and
        // how far a settling point may have gone by its end.
        let mut window: Option<usize> = None;
        let mut settle_travel = 0.0;
        while let Some((t_next, state_next)) = next.take() {
            let span = (t_next - prev.0).max(1e-9);
            let settle_speed = window.map(|k| model.speed(k, braked_from, catch_up));
            if let Some(v) = settle_speed {
                settle_travel += v * span;
            }
            // How fast and how far each proxy may move in the span.
            let motion: Vec<(f64, f64)> = prev
                .1
                .iter()
                .zip(&state_next)
                .enumerate()
                .map(|(p, (a, b))| match (settle_speed, self.movable[p]) {
                    (Some(v), true) => (v, settle_travel),
                    (Some(_), false) => (0.0, 0.0),
                    (None, _) => {
                        let v = a.speed.max(b.speed);
                        (v, v * span)
                    }
                })
                .collect();
            let span_proxies = SpanProxies {
                at_start: &prev.1,
                motion: &motion,
            };
            for (p, &(speed, _)) in motion.iter().enumerate() {
                if speed < STILL_PROXY_SPEED {
                    continue;
                }
                if !self.span_is_safe(p, &span_proxies, t_next, people) {
                    return None;
                }
            }
            prev = (t_next, state_next);
            if t_next < braking.stop_time() {
                let t = (t_next + h).min(braking.stop_time());
                let (bq, bqd) = braking.sample(t);
                next = Some((t, self.arm.moving_proxies(&bq, &[&bqd])));
                configs.push(bq);
            } else if settling {
                // The settling at the final configuration, window by window:
                // the arm is taken to move at each window's bound.
                let k = window.map_or(0, |k| k + 1);
                if let Some(step) = model.steps.get(k) {
                    window = Some(k);
                    next = Some((braking.stop_time() + step.until_s, prev.1.clone()));
                    if k == 0 {
                        configs.push(configs[configs.len() - 1].clone());
                    }
                }
            }
        }
        Some(Verified {
            braking,
            braked_from,
            settling: model,
            catch_up,
            path: configs,
        })
    }
}
