//! The QP refinement (Clarabel 0.11): sequential QP steps around CHOMP's
//! result that enforce what CHOMP only encourages.
//!
//! Each step linearises the clearance of every critical (proxy, capsule,
//! time) triple at the current trajectory, `d(q⁰) + J (q - q⁰) ≥ d_safe`
//! (triples closer than `d_safe + activation`), and solves
//!
//! ```text
//! min ½ (x - x⁰)ᵀ (M + ρI) (x - x⁰) + ∇f(x⁰)ᵀ (x - x⁰)
//! ```
//!
//! (the quadratic cost terms exactly, plus a proximal term) subject to the
//! constraints, each a named object ([`Constraint`]): the current state as
//! an equality, joint position limits, a trust region |x - x⁰|∞ ≤ Δ,
//! velocity and acceleration limits (finite differences, the first
//! acceleration anchored by the current velocity) and the clearances from
//! the people and from the cell's static shapes. The variables are
//! `q_0 … q_H`, `H` the certified horizon: T* (at least
//! [`QpConfig::min_certified`], at most [`QpConfig::max_certified`] when
//! it is set). Later waypoints keep CHOMP's result (made limit-feasible by
//! [`limit_filter`] first), joined to the head by velocity and acceleration
//! rows, and are re-planned long before the robot gets there. Clearance
//! rows are soft with an exact l1 penalty, so the QP is solvable whenever
//! the limits are; a remaining shortfall means infeasible. Solved or
//! AlmostSolved gives a new trajectory
//! whose true clearance is re-checked; any other status, or clearance still
//! violated after the last step, is [`QpOutcome::Infeasible`], which
//! triggers the fallback.
//!
//! [`refine`] runs in named stages, one file each: the objective of a step
//! (`objective`), the constraint rows (`constraints`), the Clarabel solve
//! (`solve`), and the checks of the result (`checks`).

mod checks;
mod constraints;
mod objective;
mod solve;

use std::time::{Duration, Instant};

use clarabel::solver::SolverStatus;

use super::costs::{BandMatrix, CostSet, TrajectoryShape};
use super::environment::StaticObstacles;
use super::obstacles::PredictedObstacles;
use super::waypoints::WaypointStates;
use super::{JointLimits, PlanError, ProxyArm};
use crate::robot::ProxyState;

pub use checks::{limit_filter, limit_violation, min_clearance};
pub use constraints::{
    AccelerationLimits, Clearance, Constraint, EnvironmentClearance, InitialState, PositionLimits,
    QpBuilder, QpContext, TrustRegion, VelocityLimits, default_constraints,
};

/// The QP's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpConfig {
    /// Required clearance between proxies and capsules, m.
    pub d_safe: f64,
    /// Triples closer than `d_safe + activation` get a clearance row, m.
    pub activation: f64,
    /// Trust region Δ per SQP step, rad (or m).
    pub trust_region: f64,
    /// Proximal weight ρ.
    pub proximal: f64,
    /// Most SQP steps.
    pub max_steps: usize,
    /// Clearance shortfall accepted as feasible, m.
    pub tolerance: f64,
    /// Interior-point iterations per solve.
    pub max_solver_iterations: u32,
    /// Clarabel's gap and feasibility tolerances (its default is 1e-8; a
    /// clearance needs micrometres at most, and 1e-6 takes fewer
    /// iterations).
    pub solver_tolerance: f64,
    /// An SQP step that leaves more than this share of the previous step's
    /// shortfall (clearance or limits) ends the refinement as infeasible:
    /// a linearisation that no longer makes progress will not meet the
    /// constraints in the steps left, and the fallback plans sooner.
    pub min_progress: f64,
    /// Wall-clock limit per solve (`None`: none). The default is none:
    /// the iteration cap alone ends a solve, so a loaded machine cannot
    /// change a plan (a 50 ms limit here once made episodes depend on the
    /// machine's load).
    pub time_limit: Option<Duration>,
    /// Skip the QP when CHOMP's result already satisfies every constraint.
    pub skip_if_feasible: bool,
    /// Waypoints certified at least, even past T* (where the grown
    /// volumes apply).
    pub min_certified: usize,
    /// Waypoints certified at most (`None`: the whole trusted horizon T*,
    /// up to the plan's end). The default, [`DEFAULT_MAX_CERTIFIED`]
    /// (1 s), is five replan periods: the plan is replaced long before, and
    /// `bench plan` measured the whole 2 s at twice the replanning time
    /// and twice the fallbacks. The waypoints past the cap keep CHOMP's
    /// result and its cost alone keeps them clear.
    pub max_certified: Option<usize>,
    /// Required clearance between proxies and the cell's static shapes
    /// (the table), m; the CHOMP hinge treats the same distance as contact.
    pub d_environment: f64,
    /// Penalty per metre of clearance slack (an exact l1 penalty: the QP
    /// stays solvable, and a remaining slack means infeasible).
    pub slack_penalty: f64,
}

impl Default for QpConfig {
    fn default() -> Self {
        QpConfig {
            d_safe: 0.05,
            activation: 0.10,
            trust_region: 0.25,
            proximal: 1e-2,
            max_steps: 4,
            tolerance: 2e-3,
            max_solver_iterations: 100,
            solver_tolerance: 1e-8,
            min_progress: 0.1,
            time_limit: None,
            skip_if_feasible: false,
            min_certified: 5,
            max_certified: Some(DEFAULT_MAX_CERTIFIED),
            d_environment: 0.03,
            slack_penalty: 1e4,
        }
    }
}

/// The default cap on certified waypoints: 25, 1 s at 25 Hz.
pub const DEFAULT_MAX_CERTIFIED: usize = 25;

/// Limit violation (rad, rad/s, rad/s²) a refined trajectory may keep.
const LIMIT_TOLERANCE: f64 = 1e-5;

/// The QP's verdict.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "outcome", content = "reason")]
pub enum QpOutcome {
    /// Every constraint holds.
    Feasible,
    /// No feasible plan: why.
    Infeasible(String),
}

/// What the refinement did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct QpReport {
    /// The verdict.
    pub outcome: QpOutcome,
    /// SQP steps solved.
    pub steps: usize,
    /// Interior-point iterations, all steps.
    pub solver_iterations: u32,
    /// Constraint rows of the last step.
    pub rows: usize,
    /// Clearance rows of the last step.
    pub clearance_rows: usize,
    /// Waypoints whose clearance is certified: `1..=certified` (T*, at
    /// least [`QpConfig::min_certified`]).
    pub certified: usize,
    /// Smallest true clearance of the result over moving proxies and the
    /// certified waypoints, m (infinite without obstacles).
    pub min_clearance: f64,
    /// How far the result falls short of the static shapes' required
    /// clearance over the certified waypoints, m (0: it does not).
    pub environment_shortfall: f64,
    /// Largest limit violation of the result (position, velocity and
    /// acceleration, in their units).
    pub limit_violation: f64,
    /// Wall-clock time, ms.
    pub elapsed_ms: f64,
}

/// What the QP keeps the robot clear of: the people's predicted capsules
/// and the cell's static shapes.
#[derive(Clone, Copy, Debug)]
pub struct QpObstacles<'a> {
    /// The people's time-indexed capsules.
    pub humans: &'a PredictedObstacles,
    /// The static shapes (the table).
    pub environment: &'a StaticObstacles,
}

/// Sequential QP refinement of `x_init` (CHOMP's result). Returns the
/// refined variables (`K · n`) and a report; the variables are only meant to
/// be used when the outcome is feasible.
#[allow(clippy::too_many_arguments)]
pub fn refine(
    robot: &ProxyArm,
    costs: &CostSet,
    shape: &TrajectoryShape,
    limits: &JointLimits,
    obstacles: QpObstacles,
    x_init: &[f64],
    constraints: &[Box<dyn Constraint>],
    config: &QpConfig,
) -> Result<(Vec<f64>, QpReport), PlanError> {
    let start = Instant::now();
    let kk = shape.waypoints;
    // The QP's variables: q_0 and the certified waypoints (T*, at least
    // `min_certified`, at most `max_certified` and the plan).
    let horizon = obstacles
        .humans
        .trusted
        .max(config.min_certified)
        .min(config.max_certified.unwrap_or(kk))
        .min(kk)
        .max(1);
    let metric = costs.metric(shape, 0.0);
    let mut x = if limit_violation(shape, limits, x_init) > 1e-9 {
        limit_filter(shape, limits, x_init)
    } else {
        x_init.to_vec()
    };
    let has_obstacles = !obstacles.humans.has_no_capsules();
    let needs_states = has_obstacles || !obstacles.environment.is_empty();
    let certified = horizon;
    let mut states = if needs_states {
        WaypointStates::of(robot, shape.q0, &x)
    } else {
        WaypointStates::empty()
    };
    let sqp = Sqp {
        robot,
        costs,
        shape,
        limits,
        obstacles,
        constraints,
        config,
        metric,
        horizon,
        has_obstacles,
        needs_states,
        certified,
        start,
    };
    let mut tally = Tally::default();
    if config.skip_if_feasible && sqp.feasible(&states, &x) {
        return Ok((
            x.clone(),
            sqp.report(QpOutcome::Feasible, 0, &tally, &states, &x),
        ));
    }
    let mut grad = vec![0.0; kk * shape.dof];
    let mut shortfall = f64::INFINITY;
    let mut steps = config.max_steps;
    for step in 1..=config.max_steps {
        if let Some(outcome) = sqp.step(step, &mut x, &mut states, &mut grad, &mut tally)? {
            return Ok((x.clone(), sqp.report(outcome, step, &tally, &states, &x)));
        }
        let now = sqp.shortfall(&states, &x);
        if now > (1.0 - config.min_progress) * shortfall {
            steps = step;
            break;
        }
        shortfall = now;
    }
    let worst = sqp.clearance_of(&states);
    Ok((
        x.clone(),
        sqp.report(
            QpOutcome::Infeasible(format!(
                "after {steps} SQP steps: clearance {worst:.4} m (needs {:.4}), environment shortfall {:.4} m (allowed {:.4}), limit violation {:.2e} (allowed {LIMIT_TOLERANCE:.0e})",
                config.d_safe - config.tolerance,
                sqp.environment_shortfall(&states),
                config.tolerance,
                limit_violation(shape, limits, &x),
            )),
            steps,
            &tally,
            &states,
            &x,
        ),
    ))
}

/// Solver figures counted over the SQP steps.
#[derive(Default)]
struct Tally {
    /// Interior-point iterations, all steps.
    solver_iterations: u32,
    /// Constraint rows of the last assembled step.
    rows: usize,
    /// Clearance rows of the last assembled step.
    clearance_rows: usize,
}

/// What every SQP step of one refinement reads.
struct Sqp<'a> {
    robot: &'a ProxyArm,
    costs: &'a CostSet,
    shape: &'a TrajectoryShape<'a>,
    limits: &'a JointLimits,
    obstacles: QpObstacles<'a>,
    constraints: &'a [Box<dyn Constraint>],
    config: &'a QpConfig,
    /// The metric of the quadratic cost terms.
    metric: BandMatrix,
    /// Waypoints `1..=horizon` are variables.
    horizon: usize,
    has_obstacles: bool,
    /// Whether proxy states are needed (people or static shapes to clear).
    needs_states: bool,
    /// Waypoints `1..=certified` get clearance rows.
    certified: usize,
    start: Instant,
}

impl<'a> Sqp<'a> {
    /// The true clearance of `states` over the certified waypoints
    /// (infinite without obstacles).
    fn clearance_of(&self, st: &[Vec<ProxyState>]) -> f64 {
        if self.has_obstacles {
            min_clearance(
                st,
                &self.robot.moving,
                self.obstacles.humans,
                self.certified,
            )
        } else {
            f64::INFINITY
        }
    }

    /// How far `st` falls short of the static shapes' required clearance
    /// over the certified waypoints (0: none).
    fn environment_shortfall(&self, st: &[Vec<ProxyState>]) -> f64 {
        self.obstacles.environment.shortfall(
            st,
            &self.robot.moving,
            self.config.d_environment,
            self.certified,
        )
    }

    /// How far `st` and `x` are from meeting every constraint: the largest
    /// of the clearance shortfalls and the limit violation (0: met).
    fn shortfall(&self, st: &[Vec<ProxyState>], x: &[f64]) -> f64 {
        let c = self.config;
        (c.d_safe - c.tolerance - self.clearance_of(st))
            .max(self.environment_shortfall(st) - c.tolerance)
            .max(limit_violation(self.shape, self.limits, x) - LIMIT_TOLERANCE)
            .max(0.0)
    }

    /// Whether `st` and `x` meet the clearances and the limits (within
    /// `limit_tolerance`).
    fn meets_everything(&self, st: &[Vec<ProxyState>], x: &[f64], limit_tolerance: f64) -> bool {
        self.clearance_of(st) >= self.config.d_safe - self.config.tolerance
            && self.environment_shortfall(st) <= self.config.tolerance
            && limit_violation(self.shape, self.limits, x) <= limit_tolerance
    }

    /// The report of a result `x` with proxy states `st` after `steps` steps.
    fn report(
        &self,
        outcome: QpOutcome,
        steps: usize,
        tally: &Tally,
        st: &[Vec<ProxyState>],
        x: &[f64],
    ) -> QpReport {
        QpReport {
            outcome,
            steps,
            solver_iterations: tally.solver_iterations,
            rows: tally.rows,
            clearance_rows: tally.clearance_rows,
            certified: self.certified,
            min_clearance: self.clearance_of(st),
            environment_shortfall: self.environment_shortfall(st),
            limit_violation: limit_violation(self.shape, self.limits, x),
            elapsed_ms: self.start.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// Whether `x` already satisfies the clearance and the limits.
    fn feasible(&self, st: &[Vec<ProxyState>], x: &[f64]) -> bool {
        self.meets_everything(st, x, 1e-6)
    }

    /// SQP step `step` around `x`: objective, rows, solve, then `x` (and
    /// `states`) moved to the solution. Returns the outcome when the
    /// refinement ends here (feasible, or a failure), `None` to go on.
    fn step(
        &self,
        step: usize,
        x: &mut [f64],
        states: &mut WaypointStates<'a>,
        grad: &mut [f64],
        tally: &mut Tally,
    ) -> Result<Option<QpOutcome>, PlanError> {
        let (config, shape) = (self.config, self.shape);
        let n = shape.dof;
        let horizon = self.horizon;
        let nv = (horizon + 1) * n;
        let objective = objective::objective(
            self.costs,
            &self.metric,
            shape,
            x,
            states,
            grad,
            horizon,
            config,
        );
        let ctx = QpContext {
            shape,
            x_lin: x,
            states,
            limits: self.limits,
            obstacles: self.obstacles.humans,
            environment: self.obstacles.environment,
            moving: &self.robot.moving,
            config,
            certified: self.certified,
            horizon,
        };
        let b = constraints::build_rows(&ctx, self.constraints, nv, self.has_obstacles);
        if b.box_is_empty() {
            return Ok(Some(QpOutcome::Infeasible(
                "the position limits and the trust region do not intersect".into(),
            )));
        }
        let rows = solve::assemble(&b);
        tally.rows = rows.count;
        tally.clearance_rows = b.clearance_rows;
        let solution = solve::solve(objective, rows, b.vars, config, step)?;
        tally.solver_iterations += solution.iterations;
        match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            other => {
                return Ok(Some(QpOutcome::Infeasible(format!(
                    "Clarabel status {other:?} at SQP step {step}"
                ))));
            }
        }
        let z = &solution.x;
        if z.iter().any(|v| !v.is_finite()) {
            return Ok(Some(QpOutcome::Infeasible(format!(
                "non-finite QP solution at SQP step {step}"
            ))));
        }
        x[..horizon * n].copy_from_slice(&z[n..nv]);
        for q in x.chunks_mut(n) {
            self.limits.clamp(q);
        }
        if self.needs_states {
            states.place(self.robot, shape.q0, x);
        }
        if self.meets_everything(states, x, LIMIT_TOLERANCE) {
            return Ok(Some(QpOutcome::Feasible));
        }
        Ok(None)
    }
}
