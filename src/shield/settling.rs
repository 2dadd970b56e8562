//! The arm after a commanded stop: how fast its points may still move, and
//! for how long, as a bound measured on the simulated arm
//! (`safehri fit-settle`).
//!
//! The motors track their command with a lag, so an arm told to stop keeps
//! moving for a while. Measured on the shipped arms (docs/shield.md): right
//! after a short braking the arm's points still move at about the speed
//! they braked from (the braking is over before the motors follow it), and
//! that residual decays over a few tenths of a second. So the bound is a
//! staircase: in the `k`-th window after the stop every point moves at up
//! to `gain_k × v₀ + floor`, `v₀` being the fastest proxy speed at the
//! start of the braking, and after the last window the arm is still (below
//! the monitor's still speed). The early windows, with the largest gains,
//! are short, so a person's reach is small while the arm is still fast.

use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::braking::Braking;
use crate::robot::{ProxyArm, RobotModel};
use crate::sim::pfl::STILL_SPEED;
use crate::sim::{SimError, World, WorldConfig};

/// The windows of the settling staircase, s after the commanded stop (the
/// last one ends at the model's settling time).
pub const SETTLE_WINDOWS_S: [f64; 4] = [0.04, 0.1, 0.2, 0.4];

/// The settling windows' ends (s after the stop) and gains of the shipped
/// Panda-like arm at the world's default motor gains, braking at 8 rad/s²
/// under 50 Hz commands, for brakings that start with `q2` inside the band
/// of [`PANDA_AWAY`] (95% of those brakings; the slowest settle in 1.77 s).
/// Another arm measures its own (the UR5e-like arm's is in its scenarios).
pub const PANDA_SETTLE_S: [f64; 5] = [0.05, 0.12, 0.23, 0.45, 1.12];
/// The gains of [`PANDA_SETTLE_S`]'s windows.
pub const PANDA_SETTLE_GAIN: [f64; 5] = [1.54, 1.31, 0.66, 0.51, 0.49];
/// The joint (0-based) and |q| (rad) from which the Panda-like arm's
/// brakings settle by [`PANDA_AWAY_SETTLE_S`]: `q2` at 0.5 rad or more, out
/// of the band where joints 1 and 3 are near coaxial. [`PANDA_SETTLE_S`]
/// is the fit of the brakings inside the band (95% of them), these of those
/// outside it (all of them): `safehri fit-settle robots/panda_like.urdf
/// --duration-quantile 0.95 --split-joint 1 --split-abs-rad 0.5`
/// (results/shield/settle-fit-panda-split.json), 10% to spare.
pub const PANDA_AWAY: (usize, f64) = (1, 0.5);
/// The windows' ends outside the band, s after the stop.
pub const PANDA_AWAY_SETTLE_S: [f64; 4] = [0.05, 0.12, 0.23, 0.31];
/// The gains of [`PANDA_AWAY_SETTLE_S`]'s windows.
pub const PANDA_AWAY_SETTLE_GAIN: [f64; 4] = [1.13, 0.34, 0.24, 0.10];

/// The staircase of windows ending at `ends` with `gains`.
pub fn staircase(ends: &[f64], gains: &[f64]) -> Vec<SettleStep> {
    ends.iter()
        .zip(gains)
        .map(|(&until_s, &gain)| SettleStep { until_s, gain })
        .collect()
}

/// The Panda-like arm's settling: [`PANDA_SETTLE_S`] near `q2 = 0`,
/// [`PANDA_AWAY_SETTLE_S`] away from it ([`PANDA_AWAY`]), above
/// [`SETTLE_FLOOR_M_S`]; the shield's default.
pub fn panda_settling() -> SettleModel {
    SettleModel {
        floor_m_s: SETTLE_FLOOR_M_S,
        steps: staircase(&PANDA_SETTLE_S, &PANDA_SETTLE_GAIN),
        away: Some(panda_away()),
    }
}

/// The Panda-like arm's staircase away from `q2 = 0`.
pub fn panda_away() -> SettleAway {
    SettleAway {
        joint: PANDA_AWAY.0,
        min_abs_rad: PANDA_AWAY.1,
        steps: staircase(&PANDA_AWAY_SETTLE_S, &PANDA_AWAY_SETTLE_GAIN),
    }
}

/// The residual speed the settling fit allows an arm that braked from rest,
/// m/s: half the monitor's [`STILL_SPEED`].
pub const SETTLE_FLOOR_M_S: f64 = 0.5 * STILL_SPEED;

/// One window of the settling staircase.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleStep {
    /// The window ends this long after the commanded stop, s.
    pub until_s: f64,
    /// Residual speed per unit of the speed braked from, in the window.
    pub gain: f64,
}

/// A second staircase, for brakings that start with one joint away from
/// zero: where an arm settles slowly only near a singular configuration
/// (the Panda-like arm's joints 1 and 3 are coaxial at `q2 = 0`), the
/// rest of its workspace gets the bound measured there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleAway {
    /// The joint, as an index among the arm's moving joints (0-based).
    pub joint: usize,
    /// The staircase applies where that joint's |q| is at least this, on
    /// one side of zero, at the braking's start and at its end (so along
    /// the whole braking, every joint moving one way), rad (m for a sliding
    /// joint).
    pub min_abs_rad: f64,
    /// Its windows, in time order.
    pub steps: Vec<SettleStep>,
}

impl SettleAway {
    /// Whether a braking from `from` to `to` keeps the joint at |q| ≥
    /// `min_abs_rad` on one side of zero.
    pub fn holds_along(&self, from: &[f64], to: &[f64]) -> bool {
        match (from.get(self.joint), to.get(self.joint)) {
            (Some(&a), Some(&b)) => {
                a.abs() >= self.min_abs_rad && b.abs() >= self.min_abs_rad && a * b > 0.0
            }
            _ => false,
        }
    }
}

/// The position servo's catch-up once its target stops: a joint `e` away
/// from its target moves towards it at up to `gain_per_s × e`, decaying as
/// `exp(−decay_per_s t)` (the slow mode of
/// [`crate::sim::WorldConfig::servo_poles`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoCatchUp {
    /// The slow mode's speed per unit of error, 1/s.
    pub gain_per_s: f64,
    /// Its decay rate, 1/s.
    pub decay_per_s: f64,
}

impl ServoCatchUp {
    /// From the servo's slow and fast poles: the slow mode released from an
    /// error `e` (the fast one dies in milliseconds) moves at most at
    /// `slow · fast / (fast − slow) · e`.
    pub fn from_poles((slow, fast): (f64, f64)) -> ServoCatchUp {
        ServoCatchUp {
            gain_per_s: slow * fast / (fast - slow).max(f64::EPSILON),
            decay_per_s: slow,
        }
    }
}

/// The motors' catch-up after a commanded stop, on top of the braking the
/// settling fit measured (it brakes an arm that follows its command
/// closely): an arm whose points are up to `lag_m` from where the servo
/// targets put them moves on towards them at up to
/// `servo.gain_per_s × lag_m`, decaying as `exp(−servo.decay_per_s t)`
/// (docs/shield.md, "The motors' catch-up").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CatchUp {
    /// The servo's catch-up.
    pub servo: ServoCatchUp,
    /// How far any surface point of the arm is from where its joints'
    /// targets put it, m (a first-order bound from the joint errors).
    pub lag_m: f64,
}

impl CatchUp {
    /// No lag: the fit's own brakings.
    pub const NONE: CatchUp = CatchUp {
        servo: ServoCatchUp {
            gain_per_s: 0.0,
            decay_per_s: 0.0,
        },
        lag_m: 0.0,
    };

    /// The catch-up speed `t` s after the stop, m/s.
    pub fn speed_after(&self, t: f64) -> f64 {
        self.servo.gain_per_s * self.lag_m * (-self.servo.decay_per_s * t.max(0.0)).exp()
    }
}

/// How fast and how long the arm's points may move after a commanded stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleModel {
    /// Residual speed of an arm that braked from rest, m/s.
    pub floor_m_s: f64,
    /// The windows, in time order; the arm is still after the last. With
    /// [`SettleModel::away`], the staircase near that joint's zero.
    pub steps: Vec<SettleStep>,
    /// The staircase away from a joint's zero, if the arm has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub away: Option<SettleAway>,
}

impl SettleModel {
    /// The staircase of a braking from configuration `from` to `to`.
    pub fn along(&self, from: &[f64], to: &[f64]) -> SettleModel {
        let steps = match &self.away {
            Some(a) if a.holds_along(from, to) => &a.steps,
            _ => &self.steps,
        };
        SettleModel {
            floor_m_s: self.floor_m_s,
            steps: steps.clone(),
            away: None,
        }
    }

    /// The longer settling time of the two staircases, s.
    pub fn longest_s(&self) -> f64 {
        let away = self.away.as_ref().and_then(|a| a.steps.last());
        self.duration_s().max(away.map_or(0.0, |s| s.until_s))
    }

    /// How long after the commanded stop the arm may move, s.
    pub fn duration_s(&self) -> f64 {
        self.steps.last().map_or(0.0, |s| s.until_s)
    }

    /// The fastest any point moves in window `k` after braking from a
    /// fastest proxy speed of `start_speed` with the motors' `catch_up`
    /// (taken at the window's start, where it is largest), m/s.
    pub fn speed(&self, k: usize, start_speed: f64, catch_up: CatchUp) -> f64 {
        let start = k.checked_sub(1).map_or(0.0, |j| self.steps[j].until_s);
        self.steps[k].gain * start_speed + self.floor_m_s + catch_up.speed_after(start)
    }

    /// The bound `t` s after the stop (0 once the arm is still), m/s.
    pub fn speed_at(&self, t: f64, start_speed: f64, catch_up: CatchUp) -> f64 {
        self.steps
            .iter()
            .position(|s| t <= s.until_s)
            .map_or(0.0, |k| self.speed(k, start_speed, catch_up))
    }
}

/// The braking trials of a settling measurement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleSweep {
    /// Fractions of the joints' velocity limits braked from (the fastest
    /// joint at that fraction).
    pub speed_fractions: Vec<f64>,
    /// Trials per fraction (a random configuration and direction each).
    pub trials: usize,
    /// Seed of the configurations and directions.
    pub seed: u64,
    /// Deceleration of the braking, rad/s² (the shield's `braking_rad_s2`).
    pub braking_rad_s2: f64,
    /// Command rate, Hz (the scenario's `timing.control_hz`).
    pub control_hz: u32,
    /// How long the arm cruises before it brakes, s.
    pub cruise_s: f64,
    /// How long after the stop the arm is watched, s.
    pub window_s: f64,
}

impl Default for SettleSweep {
    /// 9 speeds from 1% to 100% of the limits, 40 trials each, braking at
    /// the shield's default 8 rad/s², 50 Hz commands, 0.2 s of cruise and
    /// 3 s of watching.
    fn default() -> Self {
        SettleSweep {
            speed_fractions: vec![0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0],
            trials: 40,
            seed: 1,
            braking_rad_s2: 8.0,
            control_hz: 50,
            cruise_s: 0.2,
            window_s: 3.0,
        }
    }
}

/// One braking trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettleSample {
    /// The fraction of the velocity limits braked from.
    pub speed_fraction: f64,
    /// The fastest proxy speed of the commanded motion at the braking
    /// start, m/s.
    pub start_speed: f64,
    /// The fastest proxy speed of the measured arm after the commanded
    /// stop, m/s.
    pub residual_speed: f64,
    /// The same in each window of [`SETTLE_WINDOWS_S`] and after the last
    /// (to the end of the watch), m/s.
    pub window_speed: Vec<f64>,
    /// When after the commanded stop the arm was last faster than the
    /// monitor's still speed, s (0: never).
    pub still_after_s: f64,
    /// Whether the arm was still moving at the end of the window.
    pub censored: bool,
    /// The commanded configuration where the braking began, rad (or m):
    /// where in the workspace slow settling happens.
    #[serde(default)]
    pub q_brake: Vec<f64>,
    /// The commanded configuration where the braking ended.
    #[serde(default)]
    pub q_stop: Vec<f64>,
}

/// Brakes the arm of `model` at `base` in `world` from the sweep's speeds
/// and measures what it does after the commanded stop. No person, no
/// fixed object: the arm alone.
pub fn measure_settling(
    model: &RobotModel,
    base: Isometry3<f64>,
    world: &WorldConfig,
    sweep: &SettleSweep,
) -> Result<Vec<SettleSample>, SimError> {
    let arm = ProxyArm::new(model, base).map_err(|e| SimError::Config(e.to_string()))?;
    let joints: Vec<(f64, f64, f64)> = model
        .dof_joints
        .iter()
        .map(|&j| {
            let joint = &model.joints[j];
            let lo = joint.lower.max(-std::f64::consts::PI);
            let hi = joint.upper.min(std::f64::consts::PI);
            (lo, hi, joint.velocity)
        })
        .collect();
    let config = WorldConfig {
        base,
        ..world.clone()
    };
    let dt = config.dt;
    let steps_per_command = ((1.0 / sweep.control_hz as f64) / dt).round().max(1.0) as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(sweep.seed);
    let mut samples = Vec::new();
    for &f in &sweep.speed_fractions {
        for _ in 0..sweep.trials {
            // The middle 70% of each joint's range, a random direction with
            // its fastest joint at `f` of that joint's limit.
            let q0: Vec<f64> = joints
                .iter()
                .map(|&(lo, hi, _)| {
                    let (mid, half) = (0.5 * (lo + hi), 0.35 * (hi - lo));
                    rng.random_range(mid - half..=mid + half)
                })
                .collect();
            let dir: Vec<f64> = joints.iter().map(|_| rng.random_range(-1.0..1.0)).collect();
            let norm = dir
                .iter()
                .zip(&joints)
                .map(|(d, j)| d.abs() / j.2)
                .fold(0.0, f64::max)
                .max(1e-12);
            let v: Vec<f64> = dir.iter().map(|d| f * d / norm).collect();
            samples.push(brake_trial(
                &arm,
                model,
                &config,
                sweep,
                steps_per_command,
                (&q0, &v),
                f,
            )?);
        }
    }
    Ok(samples)
}

/// Accelerates from rest at `q0` to `v` at the braking deceleration,
/// cruises, brakes, and watches the arm.
fn brake_trial(
    arm: &ProxyArm,
    model: &RobotModel,
    config: &WorldConfig,
    sweep: &SettleSweep,
    steps_per_command: usize,
    (q0, v): (&[f64], &[f64]),
    speed_fraction: f64,
) -> Result<SettleSample, SimError> {
    let mut world = World::new(model, q0, Vec::new(), Vec::new(), config.clone())?;
    let decel = sweep.braking_rad_s2;
    let fastest = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let ramp = fastest / decel;
    let brake_at = ramp + sweep.cruise_s;
    let cruise = |t: f64| -> (Vec<f64>, Vec<f64>) {
        let (s, rate) = if t < ramp {
            (0.5 * t * t / ramp, t / ramp)
        } else {
            (0.5 * ramp + (t - ramp), 1.0)
        };
        let q = q0.iter().zip(v).map(|(q, x)| q + x * s).collect();
        (q, v.iter().map(|x| x * rate).collect())
    };
    let (q_brake, _) = cruise(brake_at);
    let braking = Braking::new(brake_at, q_brake.clone(), v.to_vec(), decel, 0.0);
    let start_speed = arm
        .moving_proxies(&q_brake, &[v])
        .iter()
        .fold(0.0f64, |m, p| m.max(p.speed));
    let (mut residual, mut last_moving) = (0.0f64, 0.0f64);
    let mut window_speed = vec![0.0f64; SETTLE_WINDOWS_S.len() + 1];
    let end = braking.stop_time() + sweep.window_s;
    let mut step = 0usize;
    while world.time() < end {
        if step.is_multiple_of(steps_per_command) {
            let t = world.time();
            let (q, qd) = if t < brake_at {
                cruise(t)
            } else {
                braking.sample(t)
            };
            world.set_command(&q, &qd)?;
        }
        world.step()?;
        step += 1;
        let t = world.time();
        if t >= braking.stop_time() {
            let fastest = arm
                .moving_proxies(&world.joint_positions(), &[&world.joint_velocities()])
                .iter()
                .fold(0.0f64, |m, p| m.max(p.speed));
            residual = residual.max(fastest);
            let since = t - braking.stop_time();
            let k = SETTLE_WINDOWS_S
                .iter()
                .position(|&w| since <= w)
                .unwrap_or(SETTLE_WINDOWS_S.len());
            window_speed[k] = window_speed[k].max(fastest);
            if fastest > STILL_SPEED {
                last_moving = t - braking.stop_time();
            }
        }
    }
    Ok(SettleSample {
        speed_fraction,
        start_speed,
        residual_speed: residual,
        window_speed,
        still_after_s: last_moving,
        censored: last_moving >= sweep.window_s - 2.0 * config.dt,
        q_stop: braking.sample(braking.stop_time()).0,
        q_brake,
    })
}

/// The tightest staircase with floor `floor_m_s` over `samples`: the
/// settling time is the `quantile` (in (0, 1]; 1 = every trial) of the
/// times the arm became still, its windows those of [`SETTLE_WINDOWS_S`]
/// that end before it, and each window's gain the largest
/// `(residual − floor) / v₀` in it or in any later window (so the
/// staircase never rises).
pub fn fit_settling(samples: &[SettleSample], floor_m_s: f64, quantile: f64) -> SettleModel {
    let mut still: Vec<f64> = samples.iter().map(|s| s.still_after_s).collect();
    still.sort_by(f64::total_cmp);
    let k = ((quantile * still.len() as f64).ceil() as usize).clamp(1, still.len().max(1));
    let duration = still.get(k - 1).copied().unwrap_or(0.0);
    let mut ends: Vec<f64> = SETTLE_WINDOWS_S
        .iter()
        .copied()
        .filter(|&w| w < duration)
        .collect();
    ends.push(duration);
    let windows = SETTLE_WINDOWS_S.len() + 1;
    // Gain per measured window, then the tail maximum from the last.
    let mut gains = vec![0.0f64; windows];
    for s in samples.iter().filter(|s| s.start_speed > 0.0) {
        for (g, &v) in gains.iter_mut().zip(&s.window_speed) {
            *g = g.max((v - floor_m_s) / s.start_speed);
        }
    }
    for i in (0..windows - 1).rev() {
        gains[i] = gains[i].max(gains[i + 1]);
    }
    SettleModel {
        floor_m_s,
        steps: ends
            .iter()
            .enumerate()
            .map(|(i, &until_s)| SettleStep {
                until_s,
                gain: gains[i],
            })
            .collect(),
        away: None,
    }
}

/// [`fit_settling`] split by joint `joint`'s |q| at the braking start: the
/// brakings below `min_abs_rad` fitted at `quantile`, those at or above it
/// at `away_quantile`, into one model. `None` when either side has no
/// braking.
pub fn fit_settling_split(
    samples: &[SettleSample],
    floor_m_s: f64,
    (quantile, away_quantile): (f64, f64),
    joint: usize,
    min_abs_rad: f64,
) -> Option<SettleModel> {
    let mut split = SettleAway {
        joint,
        min_abs_rad,
        steps: Vec::new(),
    };
    let (away, near): (Vec<SettleSample>, Vec<SettleSample>) = samples
        .iter()
        .cloned()
        .partition(|s| split.holds_along(&s.q_brake, &s.q_stop));
    if away.is_empty() || near.is_empty() {
        return None;
    }
    let mut model = fit_settling(&near, floor_m_s, quantile);
    split.steps = fit_settling(&away, floor_m_s, away_quantile).steps;
    model.away = Some(split);
    Some(model)
}

/// Whether `model` holds sample `s`: in every window its residual speed
/// under the bound (a measured window holds if the model's bound at its
/// start does, the staircase being non-increasing), and the arm still by
/// the model's settling time.
pub fn holds(model: &SettleModel, s: &SettleSample) -> bool {
    let model = &model.along(&s.q_brake, &s.q_stop);
    let starts = std::iter::once(0.0).chain(SETTLE_WINDOWS_S);
    let speeds_hold = starts.zip(&s.window_speed).all(|(t0, &v)| {
        v <= model.speed_at(t0, s.start_speed, CatchUp::NONE) + 1e-12 || v <= STILL_SPEED
    });
    speeds_hold && s.still_after_s <= model.duration_s()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(start_speed: f64, window_speed: [f64; 5], still_after_s: f64) -> SettleSample {
        SettleSample {
            speed_fraction: 0.1,
            start_speed,
            residual_speed: window_speed.iter().copied().fold(0.0, f64::max),
            window_speed: window_speed.to_vec(),
            still_after_s,
            censored: false,
            q_brake: Vec::new(),
            q_stop: Vec::new(),
        }
    }

    #[test]
    fn the_fit_is_the_tightest_non_increasing_staircase_that_holds_every_trial() {
        let samples = [
            sample(0.1, [0.12, 0.05, 0.0, 0.0, 0.0], 0.08),
            sample(1.0, [0.5, 0.3, 0.1, 0.2, 0.0], 0.3),
            sample(2.0, [0.2, 0.1, 0.05, 0.0, 0.0], 0.15),
        ];
        let m = fit_settling(&samples, 0.0, 1.0);
        let gains: Vec<f64> = m.steps.iter().map(|s| s.gain).collect();
        let ends: Vec<f64> = m.steps.iter().map(|s| s.until_s).collect();
        // 0.12 / 0.1 first; the third window's 0.1 is lifted to the
        // fourth's 0.2; the fourth window ends at the settling time.
        assert_eq!(ends, vec![0.04, 0.1, 0.2, 0.3]);
        for (g, want) in gains.iter().zip([1.2, 0.5, 0.2, 0.2]) {
            assert!((g - want).abs() < 1e-12, "{gains:?}");
        }
        assert!(samples.iter().all(|s| holds(&m, s)));
        let mut tighter = m.clone();
        tighter.steps[0].gain = 1.0;
        assert!(!holds(&tighter, &samples[0]));
        let mut shorter = m.clone();
        shorter.steps[3].until_s = 0.25;
        assert!(!holds(&shorter, &samples[1]));
        assert_eq!(m.speed_at(0.05, 1.0, CatchUp::NONE), 0.5);
        assert_eq!(m.speed_at(0.31, 1.0, CatchUp::NONE), 0.0);
        // Two of the three trials are still by the 2/3 quantile.
        assert_eq!(fit_settling(&samples, 0.0, 2.0 / 3.0).duration_s(), 0.15);
    }

    #[test]
    fn a_lagging_arm_may_move_faster_in_the_first_windows_by_the_catch_up() {
        let m = SettleModel {
            floor_m_s: 0.0,
            steps: staircase(&[0.05, 0.12], &[1.0, 0.5]),
            away: None,
        };
        // 4 mm behind at 12.5/s: 0.05 m/s at the stop, e^-0.625 of it from
        // the second window's start.
        let lag = CatchUp {
            servo: ServoCatchUp {
                gain_per_s: 12.5,
                decay_per_s: 12.5,
            },
            lag_m: 0.004,
        };
        assert!((m.speed(0, 0.1, lag) - 0.15).abs() < 1e-12);
        let second = 0.05 + 0.05 * (-0.625f64).exp();
        assert!((m.speed_at(0.1, 0.1, lag) - second).abs() < 1e-12);
        assert_eq!(m.speed_at(0.2, 0.1, lag), 0.0);
        assert_eq!(m.speed(0, 0.1, CatchUp::NONE), 0.1);
    }

    #[test]
    fn the_catch_up_is_the_servos_slow_mode() {
        // s² + 800 s + 1e4: roots 12.70 and 787.3.
        let servo = ServoCatchUp::from_poles(crate::sim::WorldConfig::default().servo_poles());
        assert!((servo.decay_per_s - 12.702).abs() < 1e-3, "{servo:?}");
        let fast = 800.0 - servo.decay_per_s;
        let gain = servo.decay_per_s * fast / (fast - servo.decay_per_s);
        assert!((servo.gain_per_s - gain).abs() < 1e-9 && gain > servo.decay_per_s);
        // The slow mode of q̈ = −k q − c q̇ from rest at 1 mm: its speed
        // never exceeds the bound, at any time.
        let (k, c, dt) = (1e4, 800.0, 1e-6);
        let (mut q, mut v, mut t) = (0.001f64, 0.0f64, 0.0);
        let lag = CatchUp {
            servo,
            lag_m: 0.001,
        };
        while t < 0.5 {
            let a = -k * q - c * v;
            v += a * dt;
            q += v * dt;
            t += dt;
            assert!(
                v.abs() <= lag.speed_after(t) * (1.0 + 1e-3),
                "t {t}: {v} against {}",
                lag.speed_after(t)
            );
        }
    }
}
