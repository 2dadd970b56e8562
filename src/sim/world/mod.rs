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
//!
//! Building the world runs in named stages, one file each: the arm's bodies
//! and motors (`arm`), the colliders of the arm and the static objects with
//! the collision groups (`colliders`), and the human bodies (`humans`).
//! [`JointPath`] (`path`) is the scripted command the replay follows.

mod arm;
mod colliders;
mod humans;
mod path;

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::dynamics::RigidBodyHandle;
use rapier3d::geometry::ColliderHandle;
use rapier3d::math::Vector;
use rapier3d::pipeline::PhysicsWorld;

use crate::robot::pose::to_iso;
use crate::robot::urdf::RobotModel;
use crate::robot::{FkResult, Kinematics};
use crate::sim::human::HumanReplay;
use arm::MotorJoint;
use humans::HumanBodies;

pub use path::JointPath;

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
    /// Motor damping (1/s; default 800). 200 is critical for the default
    /// stiffness on paper, but under Rapier's multibody solver at 500 Hz a
    /// Panda-like arm told to hold still then rang at ~6 Hz with a damping
    /// ratio near 0.13 (joint speeds above 0.01 rad/s for over 1 s); at 800
    /// it settles within about 0.15 s.
    pub damping: f64,
    /// Whether humans push the arm (solid colliders) in dynamic mode.
    pub solid_humans: bool,
    /// Rapier solver iterations (TGS substeps) per step (default 1: at
    /// 500 Hz one substep tracks the sweep of `bench world` within 0.42 mrad
    /// RMS against 0.38 mrad with two, which cost 1.25-1.8 times as much).
    pub solver_iterations: usize,
}

impl WorldConfig {
    /// The poles of the joints' position servo, 1/s, slow then fast: the
    /// motors are acceleration-based (`q̈ = k (q* − q) + c (q̇* − q̇)`, the
    /// same for every link whatever its inertia), so an error decays as
    /// the roots of `s² + c s + k` (12.7 and 787 at the defaults). Until the
    /// effort budget saturates, a joint `e` from a target that has stopped
    /// closes it at `slow · fast / (fast − slow) · e` at most, decaying as
    /// `exp(−slow t)`. An underdamped servo (`c² < 4k`) rings instead: both
    /// are then `c / 2`, and a catch-up bound built from them is so large
    /// that a shield holds a lagging arm wherever a person can reach it.
    pub fn servo_poles(&self) -> (f64, f64) {
        let (k, c) = (self.stiffness, self.damping);
        let root = (c * c - 4.0 * k).max(0.0).sqrt();
        ((c - root) / 2.0, (c + root) / 2.0)
    }
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            dt: 1.0 / 500.0,
            gravity: 9.81,
            mode: ArmMode::Dynamic,
            base: Isometry3::identity(),
            stiffness: 1.0e4,
            damping: 800.0,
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
        check_settings(model, q0, &config)?;
        let q0 = clamp_to_limits(model, q0);
        let mut phys = physics(&config);
        let kin = Kinematics::new(model, config.base);
        let fk = kin.forward(&q0);
        let mut collider_owner = HashMap::new();
        let arm = arm::insert_arm(&mut phys, model, &config, &fk);
        let [arm_groups, env_groups, human_groups] =
            colliders::collision_groups(config.solid_humans);
        let arm_colliders = colliders::add_arm_colliders(
            &mut phys,
            &mut collider_owner,
            model,
            &arm.link_bodies,
            arm_groups,
        );
        let env_objects =
            colliders::add_env_objects(&mut phys, &mut collider_owner, env, env_groups);
        let human_bodies = humans::add_humans(
            &mut phys,
            &mut collider_owner,
            humans,
            human_groups,
            config.solid_humans,
        );
        let dof = model.dof();
        let mut world = World {
            config,
            phys,
            model: model.clone(),
            kin,
            link_bodies: arm.link_bodies,
            arm_colliders,
            collider_owner,
            motors: arm.motors,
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
        world.settle(&q0)?;
        Ok(world)
    }

    /// The last stage of building: the arm placed at `q0`, the motors
    /// commanded, and one step so the query structures are consistent
    /// before the first real step (time stays 0).
    fn settle(&mut self, q0: &[f64]) -> Result<(), SimError> {
        if self.config.mode == ArmMode::Dynamic {
            self.set_multibody_positions(q0);
        }
        self.measured_q = self.read_joint_positions();
        self.apply_motors();
        // Make the query structures consistent before the first step.
        self.phys.step();
        self.time = 0.0;
        self.refresh_fk()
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

    /// Reads the joints back and updates the forward kinematics; an error
    /// when the physics diverged.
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

/// Refuses settings out of range and an initial configuration of the wrong
/// length or with non-finite values.
fn check_settings(model: &RobotModel, q0: &[f64], config: &WorldConfig) -> Result<(), SimError> {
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
    Ok(())
}

/// An empty physics world with the configured gravity, step and solver
/// iterations.
fn physics(config: &WorldConfig) -> PhysicsWorld {
    let mut phys = PhysicsWorld::new();
    phys.gravity = Vector::new(0.0, 0.0, -config.gravity as f32);
    phys.integration_parameters.dt = config.dt as f32;
    phys.integration_parameters.num_solver_iterations = config.solver_iterations;
    phys
}
