//! The arm in the world: its bodies from rapier3d-urdf (a multibody with
//! joint motors in dynamic mode, kinematic bodies otherwise), reading its
//! joints back, gravity torques, and commanding the motors each step.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use rapier3d::dynamics::{
    JointAxis, MotorModel, MultibodyJointHandle, RigidBodyActivation, RigidBodyHandle,
    RigidBodyType,
};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::{ArmMode, World, WorldConfig};
use crate::robot::FkResult;
use crate::robot::pose::to_pose;
use crate::robot::urdf::{JointKind, RobotModel};

/// The motor of one movable joint of the multibody.
pub(super) struct MotorJoint {
    pub(super) joint: usize,
    pub(super) handle: MultibodyJointHandle,
    pub(super) axis: JointAxis,
}

/// The arm's bodies in the physics.
pub(super) struct ArmBodies {
    /// The body of each link (`None` for links rapier3d-urdf merged away).
    pub(super) link_bodies: Vec<Option<RigidBodyHandle>>,
    /// The motors (dynamic mode; empty in kinematic mode).
    pub(super) motors: Vec<MotorJoint>,
}

/// Inserts the arm's bodies from rapier3d-urdf (without colliders) at
/// `config.base`: a multibody with a motor per movable joint in dynamic
/// mode, kinematic bodies placed at `fk` in kinematic mode.
pub(super) fn insert_arm(
    phys: &mut PhysicsWorld,
    model: &RobotModel,
    config: &WorldConfig,
    fk: &FkResult,
) -> ArmBodies {
    // The arm's bodies from rapier3d-urdf (the colliders stage adds colliders).
    let options = UrdfLoaderOptions {
        create_colliders_from_collision_shapes: false,
        create_colliders_from_visual_shapes: false,
        apply_imported_mass_props: true,
        make_roots_fixed: true,
        shift: to_pose(&config.base),
        ..Default::default()
    };
    let mut urdf_robot = UrdfRobot::from_robot(&model.urdf, options, Path::new("/"));
    let link_src: Vec<usize> = urdf_robot.links.iter().map(|l| l.urdf_link_index).collect();
    let joint_src: Vec<usize> = urdf_robot
        .joints
        .iter()
        .map(|j| j.source_urdf_joint_index())
        .collect();
    let mut link_bodies = vec![None; model.links.len()];
    let mut motors = Vec::new();
    match config.mode {
        ArmMode::Dynamic => {
            for l in urdf_robot.links.iter_mut() {
                if l.body.body_type() == RigidBodyType::Dynamic {
                    l.body.set_gravity_scale(0.0, false);
                    // A resting arm would fall asleep and then ignore new motor
                    // targets (its links stay frozen): keep it awake.
                    *l.body.activation_mut() = RigidBodyActivation::cannot_sleep();
                }
            }
            let handles = urdf_robot.insert_using_multibody_joints(
                &mut phys.bodies,
                &mut phys.colliders,
                &mut phys.multibody_joints,
                UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
            );
            for (k, h) in handles.links.iter().enumerate() {
                link_bodies[link_src[k]] = Some(h.body);
            }
            for (k, h) in handles.joints.iter().enumerate() {
                let ji = joint_src[k];
                let j = &model.joints[ji];
                if !j.kind.is_movable() {
                    continue;
                }
                let Some(handle) = h.joint else { continue };
                let axis = if j.kind == JointKind::Prismatic {
                    JointAxis::LinX
                } else {
                    JointAxis::AngX
                };
                motors.push(MotorJoint {
                    joint: ji,
                    handle,
                    axis,
                });
            }
        }
        ArmMode::Kinematic => {
            for (k, l) in urdf_robot.links.into_iter().enumerate() {
                let mut body = l.body;
                body.set_body_type(RigidBodyType::KinematicPositionBased, false);
                body.set_position(to_pose(&fk.links[link_src[k]]), false);
                link_bodies[link_src[k]] = Some(phys.bodies.insert(body));
            }
        }
    }
    ArmBodies {
        link_bodies,
        motors,
    }
}

impl World {
    /// Places the multibody's joints at `q` (followers by their mimic law).
    pub(super) fn set_multibody_positions(&mut self, q: &[f64]) {
        let values = self.model.joint_values(q);
        for m in &self.motors {
            if let Some((mb, link_id)) = self.phys.multibody_joints.get_mut(m.handle)
                && let Some(link) = mb.link_mut(link_id)
            {
                let coord = if m.axis == JointAxis::LinX { 0 } else { 3 };
                let cur = link.joint.coords()[coord];
                let disp = values[m.joint] as f32 - cur;
                link.joint.apply_displacement(&[disp]);
            }
        }
        if let Some(m) = self.motors.first()
            && let Some((mb, _)) = self.phys.multibody_joints.get_mut(m.handle)
        {
            mb.forward_kinematics(&self.phys.bodies, true);
            mb.update_rigid_bodies(&mut self.phys.bodies, true);
        }
    }

    /// Reads the joint positions from the physics (or the kinematic state).
    pub(super) fn read_joint_positions(&self) -> Vec<f64> {
        match self.config.mode {
            ArmMode::Kinematic => self.kin_q.clone(),
            ArmMode::Dynamic => {
                let mut q = vec![0.0; self.model.dof()];
                for m in &self.motors {
                    let Some(d) = self.model.joints[m.joint].dof else {
                        continue;
                    };
                    if let Some((mb, link_id)) = self.phys.multibody_joints.get(m.handle)
                        && let Some(link) = mb.link(link_id)
                    {
                        let coord = if m.axis == JointAxis::LinX { 0 } else { 3 };
                        q[d] = link.joint.coords()[coord] as f64;
                    }
                }
                q
            }
        }
    }

    /// Measured joint velocities of the independent coordinates.
    pub fn joint_velocities(&self) -> Vec<f64> {
        let mut qd = vec![0.0; self.model.dof()];
        if self.config.mode == ArmMode::Kinematic {
            return self.kin_qd.clone();
        }
        for m in &self.motors {
            let Some(d) = self.model.joints[m.joint].dof else {
                continue;
            };
            if let Some((mb, link_id)) = self.phys.multibody_joints.get(m.handle)
                && let Some(link) = mb.link(link_id)
            {
                qd[d] = mb.joint_velocity(link)[0] as f64;
            }
        }
        qd
    }

    /// Gravity torques τ_g(q) of the independent coordinates (what holding
    /// the arm still against gravity costs), N·m or N.
    pub fn gravity_torques(&self, q: &[f64]) -> Vec<f64> {
        let fk = self.kin.forward(q);
        let mut tau = vec![0.0; self.model.dof()];
        let g = Vector3::new(0.0, 0.0, self.config.gravity);
        for (li, link) in self.model.links.iter().enumerate() {
            if link.mass <= 0.0 {
                continue;
            }
            let com = fk.links[li] * Point3::from(link.com);
            let j = self.kin.point_jacobian(&fk, li, &com);
            let f = g * link.mass;
            for (d, t) in tau.iter_mut().enumerate() {
                *t += j.column(d).dot(&f);
            }
        }
        tau
    }

    /// Sends the command to the arm: rate-limited link placement in
    /// kinematic mode, motor targets and effort budgets (the effort limit
    /// minus the gravity torque) in dynamic mode.
    pub(super) fn apply_motors(&mut self) {
        let n = self.model.dof();
        let q: Vec<f64> = (0..n)
            .map(|d| {
                let j = &self.model.joints[self.model.dof_joints[d]];
                self.command.q[d].clamp(j.lower, j.upper)
            })
            .collect();
        let values = self.model.joint_values(&q);
        match self.config.mode {
            ArmMode::Kinematic => {
                // Rate-limit toward the command, then place the links.
                let dt = self.config.dt;
                for (d, target) in q.iter().enumerate() {
                    let j = &self.model.joints[self.model.dof_joints[d]];
                    let step = (target - self.kin_q[d]).clamp(-j.velocity * dt, j.velocity * dt);
                    self.kin_q[d] += step;
                    self.kin_qd[d] = step / dt;
                }
                let fk = self.kin.forward(&self.kin_q);
                for (li, b) in self.link_bodies.iter().enumerate() {
                    if let Some(h) = b {
                        self.phys.bodies[*h].set_next_kinematic_position(to_pose(&fk.links[li]));
                    }
                }
            }
            ArmMode::Dynamic => {
                let tau_g = self.gravity_torques(&self.measured_q);
                // Velocity of every joint, followers by their mimic law.
                let mut qd_all = vec![0.0; self.model.joints.len()];
                for (ji, j) in self.model.joints.iter().enumerate() {
                    if let Some(d) = j.dof {
                        qd_all[ji] = self.command.qd[d];
                    } else if let Some(m) = &j.mimic
                        && let Some(d) = self.model.joints[m.leader].dof
                    {
                        qd_all[ji] = self.command.qd[d] * m.multiplier;
                    }
                }
                for m in &self.motors {
                    let j = &self.model.joints[m.joint];
                    let budget = match j.dof {
                        Some(d) => (j.effort - tau_g[d].abs()).max(0.0),
                        None => j.effort,
                    };
                    let vel = qd_all[m.joint].clamp(-j.velocity, j.velocity);
                    if let Some((mb, link_id)) = self.phys.multibody_joints.get_mut(m.handle)
                        && let Some(link) = mb.link_mut(link_id)
                    {
                        let data = &mut link.joint.data;
                        data.set_motor_model(m.axis, MotorModel::AccelerationBased);
                        data.set_motor(
                            m.axis,
                            values[m.joint] as f32,
                            vel as f32,
                            self.config.stiffness as f32,
                            self.config.damping as f32,
                        );
                        data.set_motor_max_force(m.axis, budget.min(f32::MAX as f64) as f32);
                    }
                }
            }
        }
    }
}
