//! The Rapier world: the arm (a URDF through rapier3d-urdf), kinematic
//! human capsules driven by replays, and static environment objects (a table
//! URDF), stepped at a fixed physics step (500 Hz by default).
//!
//! Dynamic mode (the default): the arm is a multibody with its root fixed at
//! the base pose; each movable joint's motor tracks the commanded position
//! and velocity (a stiff PD spring solved implicitly by Rapier). Gravity is
//! compensated ideally — the arm's links have gravity scale 0, which equals a
//! feed-forward torque τ_g(q) exactly cancelling gravity — and the motor's
//! force limit each step is the URDF effort limit minus |τ_g,i(q)|, so the
//! compensation plus the motor never exceed the effort limit.
//!
//! Kinematic mode: every arm link is a kinematic position-based body placed
//! by forward kinematics of the (limit- and velocity-clamped) command; the
//! human and the table cannot push it. (This avoids Rapier's kinematic
//! multibody joints, whose limited revolute joints fail on the first step.)
//!
//! Rapier computes only the interactions the physics needs: the arm against
//! the environment, and against humans when they are solid. The arm's own
//! links never collide in Rapier (the monitor measures self contacts), and
//! sensor humans interact with nothing there: nothing reads Rapier's
//! intersection pairs, since the monitor measures robot–human geometry itself.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d::dynamics::{
    JointAxis, MotorModel, MultibodyJointHandle, RigidBodyActivation, RigidBodyBuilder,
    RigidBodyHandle, RigidBodyType,
};
use rapier3d::geometry::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode, SharedShape,
};
use rapier3d::math::{Pose, Vector};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::human::{Capsule, HumanReplay, SEGMENTS};
use crate::robot::pose::{to_iso, to_pose};
use crate::robot::urdf::{JointKind, RobotModel};
use crate::robot::{FkResult, Kinematics};

/// How the arm moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ArmMode {
    /// Multibody joint motors with gravity compensation and effort limits.
    #[default]
    Dynamic,
    /// Links placed by forward kinematics of the command.
    Kinematic,
}

/// Settings of a [`World`].
#[derive(Clone, Debug)]
pub struct WorldConfig {
    /// Physics step, s (default 1/500).
    pub dt: f64,
    /// Gravity magnitude along −z, m/s² (default 9.81).
    pub gravity: f64,
    /// How the arm moves.
    pub mode: ArmMode,
    /// Pose of the arm's root link in the world.
    pub base: Isometry3<f64>,
    /// Motor stiffness (acceleration-based: 1/s²; default 1e4 ≈ 16 Hz).
    pub stiffness: f64,
    /// Motor damping (1/s; default 200, critical for the default stiffness).
    pub damping: f64,
    /// Whether humans push the arm (solid colliders) in dynamic mode.
    pub solid_humans: bool,
    /// Rapier solver iterations (TGS substeps) per step (default 1: at
    /// 500 Hz one substep tracks the sweep of `bench world` within 0.42 mrad
    /// RMS against 0.38 mrad with two, which cost 1.25-1.8 times as much).
    pub solver_iterations: usize,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 1.0 / 500.0,
            gravity: 9.81,
            mode: ArmMode::Dynamic,
            base: Isometry3::identity(),
            stiffness: 1.0e4,
            damping: 200.0,
            solid_humans: true,
            solver_iterations: 1,
        }
    }
}

/// Why a world could not be built or driven.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A setting is out of range.
    #[error("world settings: {0}")]
    Config(String),
    /// A command has the wrong length or a non-finite value.
    #[error("joint command: {0}")]
    Command(String),
    /// The physics produced a non-finite joint position.
    #[error("the physics diverged at t = {time:.3} s (joint {joint} is not finite)")]
    Diverged {
        /// Simulation time, s.
        time: f64,
        /// Index of the first non-finite joint.
        joint: usize,
    },
}

/// One collision shape of the arm or the environment in the world.
#[derive(Clone, Debug)]
pub struct PartCollider {
    /// Link index in its model.
    pub link: usize,
    /// Index among the link's colliders.
    pub index: usize,
    /// The collider.
    pub handle: ColliderHandle,
}

/// A static object in the world (e.g. the table).
#[derive(Clone, Debug)]
pub struct EnvObject {
    /// Its model (links and colliders).
    pub model: RobotModel,
    /// Pose of its root link.
    pub pose: Isometry3<f64>,
    /// Its colliders in the world.
    pub colliders: Vec<PartCollider>,
    /// World pose of every link.
    pub link_poses: Vec<Isometry3<f64>>,
}

struct HumanBodies {
    replay: HumanReplay,
    bodies: Vec<RigidBodyHandle>,
    colliders: Vec<ColliderHandle>,
    half_lengths: Vec<f64>,
    capsules: [Capsule; 15],
}

struct MotorJoint {
    joint: usize,
    handle: MultibodyJointHandle,
    axis: JointAxis,
}

/// A joint-space command: positions and velocities of the independent
/// coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct JointCommand {
    /// Positions (rad or m).
    pub q: Vec<f64>,
    /// Velocities (rad/s or m/s).
    pub qd: Vec<f64>,
}

/// The simulated scene.
pub struct World {
    config: WorldConfig,
    phys: PhysicsWorld,
    model: RobotModel,
    kin: Kinematics,
    link_bodies: Vec<Option<RigidBodyHandle>>,
    arm_colliders: Vec<PartCollider>,
    collider_owner: HashMap<ColliderHandle, Owner>,
    motors: Vec<MotorJoint>,
    humans: Vec<HumanBodies>,
    env: Vec<EnvObject>,
    command: JointCommand,
    /// q used in kinematic mode (clamped, rate-limited command).
    kin_q: Vec<f64>,
    /// Joint rates in kinematic mode.
    kin_qd: Vec<f64>,
    /// Joint positions read after the last step (what `fk` is of).
    measured_q: Vec<f64>,
    fk: FkResult,
    time: f64,
    tick: u64,
}

/// What a collider belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Owner {
    /// The arm: link index, collider index.
    Arm(usize, usize),
    /// A human: human index, segment index.
    Human(usize, usize),
    /// An environment object: object index, link index.
    Env(usize, usize),
}

const ARM_GROUP: Group = Group::GROUP_1;
const ENV_GROUP: Group = Group::GROUP_2;
const HUMAN_GROUP: Group = Group::GROUP_3;

/// Collision groups of the arm, the environment and the humans (see the
/// module docs for which pairs Rapier computes).
fn collision_groups(solid_humans: bool) -> [InteractionGroups; 3] {
    let groups = |member, filter| InteractionGroups::new(member, filter, InteractionTestMode::And);
    let human_filter = if solid_humans { ARM_GROUP } else { Group::NONE };
    let arm_filter = if solid_humans {
        ENV_GROUP | HUMAN_GROUP
    } else {
        ENV_GROUP
    };
    [
        groups(ARM_GROUP, arm_filter),
        groups(ENV_GROUP, ARM_GROUP),
        groups(HUMAN_GROUP, human_filter),
    ]
}

fn capsule_pose(c: &Capsule) -> (Isometry3<f64>, f64) {
    let mid = nalgebra::center(&c.a, &c.b);
    let d = c.b - c.a;
    let len = d.norm();
    let rot = if len > 1e-9 {
        UnitQuaternion::rotation_between(&Vector3::y(), &(d / len)).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        })
    } else {
        UnitQuaternion::identity()
    };
    (
        Isometry3::from_parts(Translation3::from(mid.coords), rot),
        len / 2.0,
    )
}

impl World {
    /// Builds the world: the arm at `config.base` in configuration `q0`
    /// (clamped to the limits), the humans, and the static objects.
    pub fn new(
        model: &RobotModel,
        q0: &[f64],
        humans: Vec<HumanReplay>,
        env: Vec<(RobotModel, Isometry3<f64>)>,
        config: WorldConfig,
    ) -> Result<World, SimError> {
        if !(config.dt.is_finite() && config.dt > 0.0 && config.dt <= 0.05) {
            return Err(SimError::Config(format!(
                "dt must be in (0, 0.05] s, got {}",
                config.dt
            )));
        }
        if !(config.stiffness.is_finite()
            && config.stiffness > 0.0
            && config.damping.is_finite()
            && config.damping >= 0.0)
        {
            return Err(SimError::Config(
                "stiffness must be positive and damping non-negative".into(),
            ));
        }
        if !(1..=64).contains(&config.solver_iterations) {
            return Err(SimError::Config(format!(
                "solver_iterations must be in 1..=64, got {}",
                config.solver_iterations
            )));
        }
        if !config.gravity.is_finite() {
            return Err(SimError::Config("gravity must be finite".into()));
        }
        if q0.len() != model.dof() || q0.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Command(format!(
                "initial configuration needs {} finite values, got {}",
                model.dof(),
                q0.len()
            )));
        }
        let q0 = clamp_to_limits(model, q0);
        let mut phys = PhysicsWorld::new();
        phys.gravity = Vector::new(0.0, 0.0, -config.gravity as f32);
        phys.integration_parameters.dt = config.dt as f32;
        phys.integration_parameters.num_solver_iterations = config.solver_iterations;
        let kin = Kinematics::new(model, config.base);
        let fk = kin.forward(&q0);
        let mut collider_owner = HashMap::new();

        // The arm's bodies from rapier3d-urdf (colliders are added below).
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
        let [arm_groups, env_groups, human_groups] = collision_groups(config.solid_humans);
        let mut arm_colliders = Vec::new();
        for (li, link) in model.links.iter().enumerate() {
            let Some(body) = link_bodies[li] else {
                continue;
            };
            for (ci, c) in link.colliders.iter().enumerate() {
                let col = ColliderBuilder::new(c.shape.clone())
                    .position(to_pose(&c.local))
                    .density(0.0)
                    .collision_groups(arm_groups)
                    .build();
                let handle = phys
                    .colliders
                    .insert_with_parent(col, body, &mut phys.bodies);
                collider_owner.insert(handle, Owner::Arm(li, ci));
                arm_colliders.push(PartCollider {
                    link: li,
                    index: ci,
                    handle,
                });
            }
        }
        // Static objects.
        let mut env_objects = Vec::new();
        for (oi, (m, pose)) in env.into_iter().enumerate() {
            let k = Kinematics::new(&m, pose);
            let poses = k.forward(&m.neutral()).links;
            let mut cols = Vec::new();
            for (li, link) in m.links.iter().enumerate() {
                if link.colliders.is_empty() {
                    continue;
                }
                let body = phys
                    .bodies
                    .insert(RigidBodyBuilder::fixed().pose(to_pose(&poses[li])).build());
                for (ci, c) in link.colliders.iter().enumerate() {
                    let col = ColliderBuilder::new(c.shape.clone())
                        .position(to_pose(&c.local))
                        .collision_groups(env_groups)
                        .build();
                    let handle = phys
                        .colliders
                        .insert_with_parent(col, body, &mut phys.bodies);
                    collider_owner.insert(handle, Owner::Env(oi, li));
                    cols.push(PartCollider {
                        link: li,
                        index: ci,
                        handle,
                    });
                }
            }
            env_objects.push(EnvObject {
                model: m,
                pose,
                colliders: cols,
                link_poses: poses,
            });
        }
        // Humans.
        let mut human_bodies = Vec::new();
        for (hi, replay) in humans.into_iter().enumerate() {
            let caps = replay.capsules_at(0.0);
            let mut bodies = Vec::new();
            let mut cols = Vec::new();
            let mut halves = Vec::new();
            for (si, c) in caps.iter().enumerate() {
                let (pose, half) = capsule_pose(c);
                let body = phys.bodies.insert(
                    RigidBodyBuilder::kinematic_position_based()
                        .pose(to_pose(&pose))
                        .build(),
                );
                let col = ColliderBuilder::capsule_y(half as f32, c.radius as f32)
                    .sensor(!config.solid_humans)
                    .collision_groups(human_groups)
                    .build();
                let handle = phys
                    .colliders
                    .insert_with_parent(col, body, &mut phys.bodies);
                collider_owner.insert(handle, Owner::Human(hi, si));
                bodies.push(body);
                cols.push(handle);
                halves.push(half);
            }
            human_bodies.push(HumanBodies {
                replay,
                bodies,
                colliders: cols,
                half_lengths: halves,
                capsules: caps,
            });
        }
        let dof = model.dof();
        let mut world = World {
            config,
            phys,
            model: model.clone(),
            kin,
            link_bodies,
            arm_colliders,
            collider_owner,
            motors,
            humans: human_bodies,
            env: env_objects,
            command: JointCommand {
                q: q0.clone(),
                qd: vec![0.0; dof],
            },
            kin_q: q0.clone(),
            kin_qd: vec![0.0; dof],
            measured_q: q0.clone(),
            fk,
            time: 0.0,
            tick: 0,
        };
        if world.config.mode == ArmMode::Dynamic {
            world.set_multibody_positions(&q0);
        }
        world.measured_q = world.read_joint_positions();
        world.apply_motors();
        // Make the query structures consistent before the first step.
        world.phys.step();
        world.time = 0.0;
        world.refresh_fk()?;
        Ok(world)
    }

    /// Places the multibody's joints at `q` (followers by their mimic law).
    fn set_multibody_positions(&mut self, q: &[f64]) {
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

    /// The settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The arm's model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The arm's kinematics (base at the configured pose).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Physics steps taken.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The current command.
    pub fn command(&self) -> &JointCommand {
        &self.command
    }

    /// Sets the joint command (positions are clamped to the limits when applied).
    pub fn set_command(&mut self, q: &[f64], qd: &[f64]) -> Result<(), SimError> {
        let n = self.model.dof();
        if q.len() != n || qd.len() != n {
            return Err(SimError::Command(format!(
                "expected {n} positions and velocities, got {} and {}",
                q.len(),
                qd.len()
            )));
        }
        if q.iter().chain(qd).any(|v| !v.is_finite()) {
            return Err(SimError::Command("values must be finite".into()));
        }
        self.command = JointCommand {
            q: q.to_vec(),
            qd: qd.to_vec(),
        };
        Ok(())
    }

    /// Measured joint positions of the independent coordinates (read once
    /// per step).
    pub fn joint_positions(&self) -> Vec<f64> {
        self.measured_q.clone()
    }

    /// Reads the joint positions from the physics (or the kinematic state).
    fn read_joint_positions(&self) -> Vec<f64> {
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

    fn apply_motors(&mut self) {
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

    fn update_humans(&mut self, t: f64) {
        for h in &mut self.humans {
            h.capsules = h.replay.capsules_at(t);
            for (si, c) in h.capsules.iter().enumerate() {
                let (pose, half) = capsule_pose(c);
                if (half - h.half_lengths[si]).abs() > 5e-4 {
                    h.half_lengths[si] = half;
                    if let Some(col) = self.phys.colliders.get_mut(h.colliders[si]) {
                        col.set_shape(SharedShape::capsule_y(half as f32, c.radius as f32));
                    }
                }
                self.phys.bodies[h.bodies[si]].set_next_kinematic_position(to_pose(&pose));
            }
        }
    }

    /// Advances the world by one physics step. An error means the physics
    /// diverged (a joint position is no longer finite); the world must not
    /// be stepped again, since Rapier would panic on the next step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let t_next = self.time + self.config.dt;
        self.apply_motors();
        self.update_humans(t_next);
        self.phys.step();
        self.time = t_next;
        self.tick += 1;
        self.refresh_fk()
    }

    fn refresh_fk(&mut self) -> Result<(), SimError> {
        self.measured_q = self.read_joint_positions();
        if let Some(joint) = self.measured_q.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Diverged {
                time: self.time,
                joint,
            });
        }
        self.fk = self.kin.forward(&self.measured_q);
        Ok(())
    }

    /// Forward kinematics at the measured configuration (updated every step).
    pub fn fk(&self) -> &FkResult {
        &self.fk
    }

    /// World pose of every arm link, from the physics bodies where the link
    /// has one and from forward kinematics otherwise (pure frames).
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        (0..self.model.links.len())
            .map(|li| match self.link_bodies[li] {
                Some(h) => to_iso(self.phys.bodies[h].position()),
                None => self.fk.links[li],
            })
            .collect()
    }

    /// The arm's colliders.
    pub fn arm_colliders(&self) -> &[PartCollider] {
        &self.arm_colliders
    }

    /// The static objects.
    pub fn env(&self) -> &[EnvObject] {
        &self.env
    }

    /// Number of humans.
    pub fn human_count(&self) -> usize {
        self.humans.len()
    }

    /// The capsules of human `i` at the current time.
    pub fn human_capsules(&self, i: usize) -> &[Capsule; 15] {
        &self.humans[i].capsules
    }

    /// The replay of human `i`.
    pub fn human_replay(&self, i: usize) -> &HumanReplay {
        &self.humans[i].replay
    }

    /// Names of the human segments, in capsule order.
    pub fn segment_names() -> [&'static str; 15] {
        std::array::from_fn(|k| SEGMENTS[k].name)
    }

    /// World pose and shape of a collider.
    pub fn collider(&self, h: ColliderHandle) -> (Pose, &SharedShape) {
        let c = &self.phys.colliders[h];
        (*c.position(), c.shared_shape())
    }

    /// What a collider belongs to.
    pub fn owner(&self, h: ColliderHandle) -> Option<Owner> {
        self.collider_owner.get(&h).copied()
    }

    /// World velocity of a point `p` moving with arm link `link`, m/s.
    pub fn arm_point_velocity(&self, link: usize, p: &Point3<f64>) -> Vector3<f64> {
        match self.link_bodies[link] {
            Some(h) if self.config.mode == ArmMode::Dynamic => {
                let v = self.phys.bodies[h]
                    .velocity_at_point(Vector::new(p.x as f32, p.y as f32, p.z as f32));
                Vector3::new(v.x as f64, v.y as f64, v.z as f64)
            }
            _ => {
                let j = self.kin.point_jacobian(&self.fk, link, p);
                j * nalgebra::DVector::from_vec(self.joint_velocities())
            }
        }
    }

    /// Whether the arm's joints are all within their limits (with `tol`).
    pub fn within_limits(&self, tol: f64) -> bool {
        self.measured_q
            .iter()
            .zip(self.model.dof_limits())
            .all(|(q, (lo, hi))| *q >= lo - tol && *q <= hi + tol)
    }
}

/// `q` clamped to the model's limits.
pub fn clamp_to_limits(model: &RobotModel, q: &[f64]) -> Vec<f64> {
    q.iter()
        .zip(model.dof_limits())
        .map(|(v, (lo, hi))| v.clamp(lo, hi))
        .collect()
}

/// A scripted joint path: positions at increasing times, linearly
/// interpolated, held after the last point.
#[derive(Clone, Debug, PartialEq)]
pub struct JointPath {
    times: Vec<f64>,
    points: Vec<Vec<f64>>,
}

impl JointPath {
    /// A path through `points` at `times` (strictly increasing, same count,
    /// every point of length `dof`).
    pub fn new(times: Vec<f64>, points: Vec<Vec<f64>>, dof: usize) -> Result<Self, SimError> {
        if times.is_empty() || times.len() != points.len() {
            return Err(SimError::Command(format!(
                "a path needs as many times as points ({} vs {}) and at least one",
                times.len(),
                points.len()
            )));
        }
        if times.windows(2).any(|w| w[1] <= w[0]) || times.iter().any(|t| !t.is_finite()) {
            return Err(SimError::Command(
                "path times must be finite and strictly increasing".into(),
            ));
        }
        if let Some((k, p)) = points
            .iter()
            .enumerate()
            .find(|(_, p)| p.len() != dof || p.iter().any(|v| !v.is_finite()))
        {
            return Err(SimError::Command(format!(
                "path point {k} needs {dof} finite values, has {}",
                p.len()
            )));
        }
        Ok(JointPath { times, points })
    }

    /// A path that holds `q` forever.
    pub fn hold(q: Vec<f64>) -> Self {
        JointPath {
            times: vec![0.0],
            points: vec![q],
        }
    }

    /// Position and velocity at time `t`.
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.times.len();
        if t <= self.times[0] || n == 1 {
            return (self.points[0].clone(), vec![0.0; self.points[0].len()]);
        }
        if t >= self.times[n - 1] {
            return (self.points[n - 1].clone(), vec![0.0; self.points[0].len()]);
        }
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let w = (t - t0) / (t1 - t0);
        let (a, b) = (&self.points[k], &self.points[k + 1]);
        let q = a.iter().zip(b).map(|(x, y)| x + (y - x) * w).collect();
        let qd = a.iter().zip(b).map(|(x, y)| (y - x) / (t1 - t0)).collect();
        (q, qd)
    }

    /// Time of the last point.
    pub fn end_time(&self) -> f64 {
        *self.times.last().expect("non-empty")
    }
}
