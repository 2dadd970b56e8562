//! CHOMP (N. Ratliff, M. Zucker, J. A. Bagnell, S. Srinivasa, "CHOMP:
//! Gradient optimization techniques for efficient motion planning", ICRA
//! 2009): covariant gradient descent on a [`CostSet`] over the `K`
//! waypoints after the current state.
//!
//! The update is `ξ ← Π(ξ - α M⁻¹ ∇U(ξ))`: `M` is the metric of the
//! quadratic terms (the smoothness matrix A, plus the goal term's diagonal,
//! which keeps it pentadiagonal and makes a step of α = 1 land on the
//! optimum of the quadratic part exactly), solved per joint by a banded
//! Cholesky factorisation (O(K) per joint); `Π` clamps to the joint limits.
//! The step α is adapted (halved until the cost decreases, grown after a
//! success), the loop stops at convergence or at the iteration or time
//! budget. Warm starts come from the previous plan shifted in time
//! ([`warm_start`]).

use std::time::{Duration, Instant};

use super::costs::{CostSet, Evaluation, TrajectoryShape};
use super::waypoints::WaypointStates;
use super::{JointLimits, Plan, PlanError, ProxyArm};

/// CHOMP's budgets and step control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChompConfig {
    /// Most iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Wall-clock safety net (None, the default: the iteration budget
    /// alone ends CHOMP, so a plan never depends on the machine's load).
    pub time_budget: Option<Duration>,
    /// First step size α.
    pub initial_step: f64,
    /// Stop when α falls below this.
    pub min_step: f64,
    /// Stop when an accepted step lowers the cost by less than this share.
    pub tolerance: f64,
    /// Diagonal ridge added to the metric (keeps it definite).
    pub ridge: f64,
}

impl Default for ChompConfig {
    fn default() -> Self {
        ChompConfig {
            max_iterations: 40,
            time_budget: None,
            initial_step: 1.0,
            min_step: 1e-3,
            tolerance: 1e-4,
            ridge: 1e-6,
        }
    }
}

/// What a CHOMP run did.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChompReport {
    /// Iterations run.
    pub iterations: usize,
    /// Cost evaluations.
    pub evaluations: usize,
    /// Cost of the initial trajectory.
    pub initial_cost: f64,
    /// Cost of the result.
    pub final_cost: f64,
    /// Why it stopped: `converged`, `iterations`, `time` or `step`.
    pub stop: &'static str,
    /// Wall-clock time, ms.
    pub elapsed_ms: f64,
    /// Each term's weighted value at the result.
    pub terms: Vec<(&'static str, f64)>,
}

/// Cost and gradient at `x`, the proxies placed when a term needs them
/// (into `states`, whose storage is reused).
fn evaluate<'r>(
    robot: &'r ProxyArm,
    costs: &CostSet,
    shape: &TrajectoryShape,
    x: &[f64],
    grad: &mut [f64],
    states: &mut WaypointStates<'r>,
) -> f64 {
    if costs.needs_kinematics() {
        states.place(robot, shape.q0, x);
    } else {
        states.clear();
    }
    let e = Evaluation { shape, x, states };
    costs.evaluate(&e, grad)
}

/// Runs CHOMP from `init` (`K · n` values); returns the optimised
/// variables and a report. The result is inside the position limits.
pub fn optimise(
    robot: &ProxyArm,
    costs: &CostSet,
    shape: &TrajectoryShape,
    limits: &JointLimits,
    init: &[f64],
    config: &ChompConfig,
) -> Result<(Vec<f64>, ChompReport), PlanError> {
    let start = Instant::now();
    let n = shape.dof;
    let kk = shape.waypoints;
    if init.len() != n * kk {
        return Err(PlanError::Shape {
            what: "initial trajectory",
            problem: format!("{} values for {kk} waypoints × {n} joints", init.len()),
        });
    }
    let metric = costs.metric(shape, config.ridge.max(1e-12));
    let chol = metric.cholesky().ok_or(PlanError::Parameter {
        name: "cost weights",
        problem: "the quadratic terms' metric is not positive definite".into(),
    })?;
    let project = |x: &mut [f64]| {
        for q in x.chunks_mut(n) {
            limits.clamp(q);
        }
    };
    let mut x = init.to_vec();
    project(&mut x);
    let mut grad = vec![0.0; x.len()];
    let mut states = WaypointStates::empty();
    let mut cost = evaluate(robot, costs, shape, &x, &mut grad, &mut states);
    let initial_cost = cost;
    let mut evaluations = 1;
    let mut alpha = config.initial_step;
    let mut stop = "iterations";
    let mut iterations = 0;
    let mut trial = vec![0.0; x.len()];
    let mut trial_grad = vec![0.0; x.len()];
    let mut dir = vec![0.0; x.len()];
    while iterations < config.max_iterations {
        if config.time_budget.is_some_and(|b| start.elapsed() >= b) {
            stop = "time";
            break;
        }
        iterations += 1;
        if !cost.is_finite() || grad.iter().any(|g| !g.is_finite()) {
            return Err(PlanError::NotFinite {
                what: "CHOMP cost",
                place: format!("iteration {iterations}"),
            });
        }
        dir.copy_from_slice(&grad);
        for j in 0..n {
            chol.solve_strided(&mut dir, j, n);
        }
        for i in 0..x.len() {
            trial[i] = x[i] - alpha * dir[i];
        }
        project(&mut trial);
        let c = evaluate(robot, costs, shape, &trial, &mut trial_grad, &mut states);
        evaluations += 1;
        if c < cost {
            let gain = (cost - c) / cost.abs().max(1e-12);
            std::mem::swap(&mut x, &mut trial);
            std::mem::swap(&mut grad, &mut trial_grad);
            cost = c;
            alpha = (alpha * 1.5).min(config.initial_step);
            if gain < config.tolerance {
                stop = "converged";
                break;
            }
        } else {
            alpha *= 0.5;
            if alpha < config.min_step {
                stop = "step";
                break;
            }
        }
    }
    if costs.needs_kinematics() {
        states.place(robot, shape.q0, &x);
    } else {
        states.clear();
    }
    let terms = costs.breakdown(&Evaluation {
        shape,
        x: &x,
        states: &states,
    });
    Ok((
        x,
        ChompReport {
            iterations,
            evaluations,
            initial_cost,
            final_cost: cost,
            stop,
            elapsed_ms: start.elapsed().as_secs_f64() * 1e3,
            terms,
        },
    ))
}

/// The initial trajectory from the previous plan shifted to `time`: the
/// previous plan sampled at `time + k dt` (its last waypoint held past its
/// end), offset so it starts at `q0` with the offset fading over the first
/// few waypoints, clamped to the limits. Without a usable previous plan
/// (none, another dof, non-finite), `q0` held.
pub fn warm_start(
    previous: Option<&Plan>,
    time: f64,
    q0: &[f64],
    waypoints: usize,
    dt: f64,
    limits: &JointLimits,
) -> Vec<f64> {
    let n = q0.len();
    let usable = previous
        .filter(|p| p.is_finite() && !p.q.is_empty() && p.q[0].len() == n && time.is_finite());
    let mut x = Vec::with_capacity(n * waypoints);
    match usable {
        None => {
            for _ in 0..waypoints {
                x.extend_from_slice(q0);
            }
        }
        Some(p) => {
            let (start, _) = p.sample(time);
            for k in 1..=waypoints {
                let (q, _) = p.sample(time + k as f64 * dt);
                let fade = (-(k as f64) / 5.0).exp();
                let mut row: Vec<f64> = (0..n).map(|j| q[j] + (q0[j] - start[j]) * fade).collect();
                limits.clamp(&mut row);
                x.extend(row);
            }
        }
    }
    x
}
