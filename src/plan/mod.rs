//! The σ-aware planner: predicted obstacles ([`obstacles`]), the cell's
//! static obstacles ([`environment`]), named cost terms
//! ([`costs`]), CHOMP ([`chomp`]), the Clarabel sequential-QP refinement
//! ([`qp`]) and the [`planner`] that composes them, with its fallbacks.
//!
//! A plan is a joint trajectory of `K` waypoints after the current state,
//! one per predicted human frame (25 Hz; `K = 50` covers 2 s), so waypoint
//! `k` is compared with the human's capsules predicted for time `k · dt`.
//! The planner is a composition: CHOMP minimises a [`costs::CostSet`]
//! (smoothness + goal, plus the obstacle term when there are forecasts to
//! avoid), then the QP enforces the constraints
//! (clearance, limits, the current state) around CHOMP's result. A condition
//! is a different composition or a different obstacle set, never a copy of
//! the planner.
//!
//! Whatever happens inside, [`Plan`]s handed out are finite: a non-finite
//! or infeasible result is replaced by a fallback, and [`MotorGuard`] is the
//! last check before a command reaches the motors.

pub mod bench;
pub mod chomp;
pub mod costs;
pub mod environment;
pub mod memo;
pub mod obstacles;
pub mod planner;
pub mod qp;
pub mod waypoints;

pub use crate::robot::{
    ArmError, CONTINUOUS_RANGE, DEFAULT_ACCELERATION_LIMIT, DEFAULT_VELOCITY_LIMIT, JointLimits,
    MotorCommand, ProxyArm,
};

pub use chomp::{ChompConfig, ChompReport};
pub use costs::{CostSet, EnvironmentCost, GoalCost, ObstacleCost, Smoothness, SpeedWeightedHinge};
pub use environment::{StaticObstacle, StaticObstacles, StaticShape};
pub use obstacles::{HumanForecast, ObstacleConfig, PastTrust, PredictedObstacles};
pub use planner::{
    CostWeights, Fallback, NoForecast, PlanInput, PlanOutcome, Planner, PlannerConfig,
};
pub use qp::{QpConfig, QpOutcome, QpReport};

/// The planner's time step: one waypoint per predicted human frame, s.
pub const DT: f64 = 1.0 / crate::motion::FPS;

/// Default number of waypoints after the current state (2 s at 25 Hz).
pub const DEFAULT_WAYPOINTS: usize = 50;

/// What went wrong while planning. Bad inputs name the input and the
/// problem; none of these reaches the motors (the planner falls back).
#[derive(Clone, Debug, thiserror::Error)]
pub enum PlanError {
    /// An input has the wrong shape (joint count, frame count, dof).
    #[error("planner input {what}: {problem}")]
    Shape {
        /// The input concerned.
        what: &'static str,
        /// What is wrong and what was expected.
        problem: String,
    },
    /// An input holds NaN or infinity.
    #[error("planner input {what} is not finite ({place})")]
    NotFinite {
        /// The input concerned.
        what: &'static str,
        /// Where (frame, joint, coordinate).
        place: String,
    },
    /// A parameter is out of range.
    #[error("planner parameter {name}: {problem}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong and what is expected.
        problem: String,
    },
    /// The QP solver could not be set up.
    #[error("QP solver setup failed: {0}")]
    Solver(String),
    /// The arm cannot be planned for.
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// No feasible plan was found (the QP's verdict).
    #[error("no feasible plan: {0}")]
    Infeasible(String),
    /// The condition needs an input the caller did not give.
    #[error("condition {condition} needs {needs}")]
    MissingInput {
        /// The condition.
        condition: &'static str,
        /// The input it needs.
        needs: &'static str,
    },
}

/// The robot's state when a plan starts.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    /// Joint positions.
    pub q: Vec<f64>,
    /// Joint velocities.
    pub qd: Vec<f64>,
    /// Simulation time, s.
    pub time: f64,
}

/// Where a plan came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanSource {
    /// CHOMP + QP, feasible.
    Optimised,
    /// A protective stop (decelerate at the acceleration limit, then hold).
    ProtectiveStop,
    /// The slow-down fallback.
    SlowDown,
    /// The reactive fallback with a large inflation.
    ReactiveInflated,
    /// The constant-velocity fallback.
    ConstantVelocityFallback,
}

/// A planned joint trajectory: the current state then `K` waypoints, `dt`
/// apart. Always finite (see [`Plan::is_finite`]; constructors check).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Simulation time of waypoint 0 (the current state), s.
    pub t0: f64,
    /// Waypoint spacing, s.
    pub dt: f64,
    /// Waypoint positions, `K + 1` rows of `dof` values; row 0 is the
    /// current state.
    pub q: Vec<Vec<f64>>,
    /// Where the plan came from.
    pub source: PlanSource,
}

impl Plan {
    /// Number of waypoints after the current state.
    pub fn waypoints(&self) -> usize {
        self.q.len().saturating_sub(1)
    }

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.t0.is_finite() && self.dt.is_finite() && self.q.iter().flatten().all(|v| v.is_finite())
    }

    /// Position and velocity commanded at time `t` (linear interpolation;
    /// before `t0` the start, after the end the last waypoint at rest).
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.q[0].len();
        let last = self.q.len() - 1;
        let f = ((t - self.t0) / self.dt).max(0.0);
        if !f.is_finite() || f >= last as f64 {
            return (self.q[last].clone(), vec![0.0; n]);
        }
        let i = f.floor() as usize;
        let w = f - i as f64;
        let (a, b) = (&self.q[i], &self.q[i + 1]);
        let q = (0..n).map(|j| a[j] + (b[j] - a[j]) * w).collect();
        let qd = (0..n).map(|j| (b[j] - a[j]) / self.dt).collect();
        (q, qd)
    }

    /// A protective stop from `state`: each joint decelerates at its
    /// acceleration limit to rest (staying inside the position limits), then
    /// holds. Finite for any finite state; a non-finite state holds
    /// `fallback_q` (the last finite command).
    pub fn protective_stop(
        state: &RobotState,
        limits: &JointLimits,
        waypoints: usize,
        dt: f64,
        fallback_q: &[f64],
    ) -> Plan {
        let n = limits.dof();
        let finite = state.q.len() == n
            && state.qd.len() == n
            && state.q.iter().chain(&state.qd).all(|v| v.is_finite());
        let t0 = if state.time.is_finite() {
            state.time
        } else {
            0.0
        };
        let (mut q, mut v) = if finite {
            (state.q.clone(), state.qd.clone())
        } else {
            (fallback_q.to_vec(), vec![0.0; n])
        };
        if q.len() != n || q.iter().any(|x| !x.is_finite()) {
            q = limits
                .lower
                .iter()
                .zip(&limits.upper)
                .map(|(l, u)| 0.5 * (l + u))
                .collect();
            v = vec![0.0; n];
        }
        let mut rows = vec![q.clone()];
        for _ in 0..waypoints {
            for j in 0..n {
                let dv = limits.acceleration[j] * dt;
                v[j] = if v[j].abs() <= dv {
                    0.0
                } else {
                    v[j] - dv * v[j].signum()
                };
                q[j] = (q[j] + v[j] * dt).clamp(limits.lower[j], limits.upper[j]);
            }
            rows.push(q.clone());
        }
        Plan {
            t0,
            dt,
            q: rows,
            source: PlanSource::ProtectiveStop,
        }
    }
}

/// The last check before the motors: passes finite commands of the right
/// length through and replaces anything else with the last good position
/// held at zero velocity. Counts what it rejected.
#[derive(Clone, Debug)]
pub struct MotorGuard {
    last_good: Vec<f64>,
    rejected: u64,
}

impl MotorGuard {
    /// A guard whose first fallback holds `initial` (must be finite; a
    /// non-finite value is replaced by 0).
    pub fn new(initial: &[f64]) -> Self {
        MotorGuard {
            last_good: initial
                .iter()
                .map(|v| if v.is_finite() { *v } else { 0.0 })
                .collect(),
            rejected: 0,
        }
    }

    /// The command to send for a wanted `(q, qd)`.
    pub fn filter(&mut self, q: &[f64], qd: &[f64]) -> MotorCommand {
        let n = self.last_good.len();
        if q.len() == n && qd.len() == n && q.iter().chain(qd).all(|v| v.is_finite()) {
            self.last_good.copy_from_slice(q);
            MotorCommand {
                q: q.to_vec(),
                qd: qd.to_vec(),
            }
        } else {
            self.rejected += 1;
            MotorCommand {
                q: self.last_good.clone(),
                qd: vec![0.0; n],
            }
        }
    }

    /// The command for `plan` at time `t`.
    pub fn command(&mut self, plan: &Plan, t: f64) -> MotorCommand {
        if plan.q.is_empty() {
            self.rejected += 1;
            return MotorCommand {
                q: self.last_good.clone(),
                qd: vec![0.0; self.last_good.len()],
            };
        }
        let (q, qd) = plan.sample(t);
        self.filter(&q, &qd)
    }

    /// Commands rejected so far.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }
}

pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), PlanError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(PlanError::NotFinite {
            what,
            place: format!("value {i} is {}", values[i]),
        }),
    }
}
