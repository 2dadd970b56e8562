//! A speed profile along each shielded plan from the forecast (the
//! scenario's `shield.speed_profile`, off by default). Where the forecast
//! puts a person within the shield's reach of the arm at a waypoint, the
//! arm's speed there is capped to what the shield would certify
//! ([`crate::shield::Shield::forecast_speed_cap`]), so that the arm slows
//! before it gets there instead of being stopped. Tried on the S11 suites,
//! it capped the arm far below what the shield certifies tick by tick (the
//! reach is grown over the check's whole horizon at the arm's full speed)
//! and cost most of the task, so it stays an option (docs/shield.md). A
//! condition blind to the person (`none`, `reactive`) has no profile.
//!
//! [`Lookahead`] is the other use of the forecast under the shield
//! (`shield.lookahead_s`): the people where the last replan's forecast puts
//! them a little after each control tick, which the shield makes every
//! command verify against too, so that the arm slows before a person's
//! reach covers it rather than being stopped when it does.

use nalgebra::Point3;

use crate::plan::{HumanForecast, Plan};
use crate::shield::Shield;

/// A speed cap per waypoint of a plan, as a fraction of its speed.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    t0: f64,
    dt: f64,
    caps: Vec<f64>,
}

impl SpeedProfile {
    /// No cap.
    pub fn none() -> Self {
        SpeedProfile {
            t0: 0.0,
            dt: 1.0,
            caps: Vec::new(),
        }
    }

    /// The caps of `plan` against `forecasts` under `shield`: waypoint `k`
    /// (time `k · dt` into the plan) against each person's pose predicted
    /// for that time (the last predicted pose beyond the forecast).
    pub fn new(shield: &Shield, plan: &Plan, forecasts: &[HumanForecast]) -> Self {
        if forecasts.is_empty() {
            return SpeedProfile::none();
        }
        let last = plan.q.len().saturating_sub(1);
        let caps = (0..last)
            .map(|k| {
                let qd: Vec<f64> = plan.q[k + 1]
                    .iter()
                    .zip(&plan.q[k])
                    .map(|(b, a)| (b - a) / plan.dt)
                    .collect();
                let poses: Vec<[Point3<f64>; 17]> = forecasts
                    .iter()
                    .map(|f| pose_at(f, k as f64 * plan.dt))
                    .collect();
                shield.forecast_speed_cap(&plan.q[k], &qd, &poses)
            })
            .collect();
        SpeedProfile {
            t0: plan.t0,
            dt: plan.dt,
            caps,
        }
    }

    /// The cap at plan time `t` (1 outside the plan).
    pub fn cap(&self, t: f64) -> f64 {
        let k = ((t - self.t0) / self.dt).floor();
        if k < 0.0 || !k.is_finite() {
            return 1.0;
        }
        self.caps.get(k as usize).copied().unwrap_or(1.0)
    }
}

/// The people the shield yields to: where the last replan's forecast puts
/// them `lookahead_s` after a control tick.
#[derive(Clone, Debug, Default)]
pub struct Lookahead {
    lookahead_s: f64,
    /// When the forecasts' current poses were true, s.
    from: f64,
    forecasts: Vec<HumanForecast>,
}

impl Lookahead {
    /// Yielding `lookahead_s` ahead (0: never).
    pub fn new(lookahead_s: f64) -> Self {
        Lookahead {
            lookahead_s,
            ..Lookahead::default()
        }
    }

    /// Takes a replan's `forecasts`, whose current poses were true at `from`.
    pub fn update(&mut self, from: f64, forecasts: &[HumanForecast]) {
        if self.lookahead_s > 0.0 {
            self.from = from;
            self.forecasts = forecasts.to_vec();
        }
    }

    /// Each person's forecast pose `lookahead_s` after `now` (none when off
    /// or without a forecast).
    pub fn poses(&self, now: f64) -> Vec<[Point3<f64>; 17]> {
        let t = now + self.lookahead_s - self.from;
        self.forecasts.iter().map(|f| pose_at(f, t)).collect()
    }
}

/// The forecast's pose `t` s after its observation (the current pose at 0,
/// the last predicted one beyond the forecast).
fn pose_at(f: &HumanForecast, t: f64) -> [Point3<f64>; 17] {
    let frame = (t / f.dt).round() as usize;
    match frame {
        0 => f.current,
        k => f
            .poses
            .get(k - 1)
            .or(f.poses.last())
            .copied()
            .unwrap_or(f.current),
    }
}
