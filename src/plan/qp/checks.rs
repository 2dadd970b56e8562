//! What a trajectory achieves: its clearance, its limit violation, and the
//! limit filter that makes CHOMP's result limit-feasible before the QP.

use crate::plan::JointLimits;
use crate::plan::costs::{TrajectoryShape, near_pairs};
use crate::plan::obstacles::PredictedObstacles;
use crate::robot::ProxyState;

/// Smallest clearance over moving proxies and the capsules of waypoints
/// `1..=upto`.
pub fn min_clearance(
    states: &[Vec<ProxyState>],
    moving: &[bool],
    obstacles: &PredictedObstacles,
    upto: usize,
) -> f64 {
    let mut best = f64::INFINITY;
    for (k, st) in states.iter().enumerate().skip(1).take(upto) {
        let Some(caps) = obstacles
            .frames
            .get(k.min(obstacles.frames.len().saturating_sub(1)))
        else {
            continue;
        };
        near_pairs(st, moving, caps, f64::INFINITY, |p| {
            best = best.min(p.distance.distance);
        });
    }
    best
}

/// Largest violation of the position, velocity and acceleration limits by
/// the trajectory `q0, x` (0 when every limit holds).
pub fn limit_violation(shape: &TrajectoryShape, limits: &JointLimits, x: &[f64]) -> f64 {
    let n = shape.dof;
    let dt = shape.dt;
    let q = |k: i64, j: usize| -> f64 {
        match k {
            -1 => shape.q0[j] - shape.v0[j] * dt,
            0 => shape.q0[j],
            k => x[(k as usize - 1) * n + j],
        }
    };
    let mut worst: f64 = 0.0;
    for k in 1..=shape.waypoints as i64 {
        for j in 0..n {
            let v = q(k, j);
            worst = worst
                .max(limits.lower[j] - v)
                .max(v - limits.upper[j])
                .max(((q(k, j) - q(k - 1, j)) / dt).abs() - limits.velocity[j]);
            if k < shape.waypoints as i64 + 1 && k >= 1 {
                let acc = (q(k, j) - 2.0 * q(k - 1, j) + q(k - 2, j)) / (dt * dt);
                worst = worst.max(acc.abs() - limits.acceleration[j]);
            }
        }
    }
    if worst.is_nan() { f64::INFINITY } else { worst }
}

/// A trajectory that follows `x` (`K · n`) as closely as the limits allow,
/// joint by joint forward in time: each step's velocity moves toward the one
/// that would reach `x`'s waypoint, by at most `a_max dt`, within `±v_max`,
/// and slow enough to brake before a position limit. The QP linearises
/// around it, so its trust region always contains a point that satisfies
/// the velocity and acceleration rows.
pub fn limit_filter(shape: &TrajectoryShape, limits: &JointLimits, x: &[f64]) -> Vec<f64> {
    let n = shape.dof;
    let dt = shape.dt;
    let mut out = x.to_vec();
    for j in 0..n {
        let (lo, hi) = (limits.lower[j], limits.upper[j]);
        let (vmax, amax) = (limits.velocity[j], limits.acceleration[j]);
        let mut q = shape.q0[j];
        let mut v = shape.v0[j];
        for k in 0..shape.waypoints {
            let want = (x[k * n + j] - q) / dt;
            let dv = (want - v).clamp(-amax * dt, amax * dt);
            // Braking: from q + v dt the joint must stop before the limit.
            let up = (2.0 * amax * (hi - q).max(0.0)).sqrt() - amax * dt;
            let down = -(2.0 * amax * (q - lo).max(0.0)).sqrt() + amax * dt;
            let vmin_b = down.min(v + amax * dt);
            let vmax_b = up.max(v - amax * dt);
            v = (v + dv).clamp(-vmax, vmax);
            // Near a limit (or in a zero-width range, a held joint) the two
            // braking bounds can cross; the velocity between them is then
            // the one closest to stopping at the limit on both sides.
            v = if vmin_b <= vmax_b {
                v.clamp(vmin_b, vmax_b)
            } else {
                0.5 * (vmin_b + vmax_b)
            };
            q = (q + v * dt).clamp(lo, hi);
            out[k * n + j] = q;
        }
    }
    out
}
