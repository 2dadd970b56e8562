//! The objective of one SQP step: `½ (x - x⁰)ᵀ (M + ρI) (x - x⁰) +
//! ∇f(x⁰)ᵀ (x - x⁰)` over the head's variables, as the upper triangle of `P`
//! (triplets) and the linear term.

use super::QpConfig;
use super::constraints::var;
use crate::plan::costs::{BandMatrix, CostSet, Evaluation, TrajectoryShape};
use crate::plan::waypoints::WaypointStates;

/// `P` (upper triangle, as triplets) and the linear term `q` of the QP's
/// objective over `q_0 … q_horizon`.
pub(super) struct Objective {
    /// Row indices of `P`.
    pub(super) pi: Vec<usize>,
    /// Column indices of `P`.
    pub(super) pj: Vec<usize>,
    /// Values of `P`.
    pub(super) pv: Vec<f64>,
    /// The linear term (one entry per variable; slacks are added later).
    pub(super) lin: Vec<f64>,
}

/// The objective at the linearisation point `x` (with proxy `states`):
/// the cost gradient (into `grad`), the metric `metric` of the quadratic
/// terms, and the proximal weight.
#[allow(clippy::too_many_arguments)]
pub(super) fn objective(
    costs: &CostSet,
    metric: &BandMatrix,
    shape: &TrajectoryShape,
    x: &[f64],
    states: &WaypointStates,
    grad: &mut [f64],
    horizon: usize,
    config: &QpConfig,
) -> Objective {
    let n = shape.dof;
    let nv = (horizon + 1) * n;
    // Objective at the linearisation point.
    let e = Evaluation { shape, x, states };
    costs.evaluate_quadratic(&e, grad);
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    let mut lin = vec![0.0; nv];
    for j in 0..n {
        pi.push(var(n, 0, j));
        pj.push(var(n, 0, j));
        pv.push(config.proximal.max(1e-9));
        lin[var(n, 0, j)] = -config.proximal.max(1e-9) * shape.q0[j];
    }
    let band = metric.bandwidth();
    for k in 1..=horizon {
        for j in 0..n {
            // Row k-1 of the head block of M times x_lin (joint j), for
            // the linear term; the tail is fixed.
            let lo = (k - 1).saturating_sub(band);
            let hi = (k - 1 + band).min(horizon - 1);
            let mut mx = 0.0;
            for c in lo..=hi {
                mx += metric.get(k - 1, c) * x[c * n + j];
            }
            let xl = x[(k - 1) * n + j];
            lin[var(n, k, j)] = grad[(k - 1) * n + j] - mx - config.proximal * xl;
            // Upper triangle: (row = earlier waypoint, col = later).
            for c in lo..k {
                let v = metric.get(k - 1, c) + if c == k - 1 { config.proximal } else { 0.0 };
                if v != 0.0 {
                    pi.push(var(n, c + 1, j));
                    pj.push(var(n, k, j));
                    pv.push(v);
                }
            }
        }
    }
    Objective { pi, pj, pv, lin }
}
