//! Inverse kinematics of the tool point: damped least squares on the
//! position of the tool point (the tool link's origin, or the scenario's
//! `robot.tool_offset` from it).

use nalgebra::{Matrix3, Point3};

use super::kinematics::Kinematics;
use super::urdf::RobotModel;

/// Iterations of [`reach`].
const ITERATIONS: usize = 200;
/// Position error at which [`reach`] stops, m.
const TOLERANCE: f64 = 1e-4;
/// Damping of the least-squares step (λ² on JJᵀ).
const DAMPING: f64 = 1e-4;
/// Largest joint step per iteration, rad or m.
const MAX_STEP: f64 = 0.2;

/// Joint positions that put the tool point ([`RobotModel::tool_point`]) at
/// `target`, starting from `seed`, within the joint limits; and how
/// far from `target` the tool point ends, m.
pub fn reach(
    model: &RobotModel,
    kin: &Kinematics,
    target: Point3<f64>,
    seed: &[f64],
) -> (Vec<f64>, f64) {
    let n = model.dof();
    let limits = model.dof_limits();
    let tip = model.tip();
    let mut q = seed.to_vec();
    for _ in 0..ITERATIONS {
        let fk = kin.forward(&q);
        let at = model.tool_point(&fk.links);
        let err = target - at;
        if err.norm() < TOLERANCE {
            break;
        }
        let j = kin.point_jacobian(&fk, tip, &at);
        let jjt = &j * j.transpose() + Matrix3::identity() * DAMPING;
        let step = j.transpose() * jjt.try_inverse().unwrap_or_else(Matrix3::identity) * err;
        for k in 0..n {
            q[k] = (q[k] + step[k].clamp(-MAX_STEP, MAX_STEP)).clamp(limits[k].0, limits[k].1);
        }
    }
    let fk = kin.forward(&q);
    let miss = (target - model.tool_point(&fk.links)).norm();
    (q, miss)
}
