//! The loaded robot as plain data: [`RobotModel`] with its links, joints
//! and collision shapes.

use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Unit, Vector3};
use rapier3d::geometry::SharedShape;
use rapier3d_urdf::urdf_rs;

/// The joint types the project handles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rigid connection.
    Fixed,
    /// Rotation about the axis within [lower, upper].
    Revolute,
    /// Unlimited rotation about the axis.
    Continuous,
    /// Translation along the axis within [lower, upper].
    Prismatic,
}

impl JointKind {
    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }

    /// The URDF spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// A mimic relation: `q_this = multiplier * q_leader + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Index (into [`RobotModel::joints`]) of the joint followed.
    pub leader: usize,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset (rad or m).
    pub offset: f64,
}

/// One URDF joint.
#[derive(Clone, Debug)]
pub struct JointInfo {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame (`<origin>`).
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame (z for fixed joints).
    pub axis: Unit<Vector3<f64>>,
    /// Lower position limit (rad or m; `-inf` for continuous joints).
    pub lower: f64,
    /// Upper position limit (rad or m; `+inf` for continuous joints).
    pub upper: f64,
    /// Velocity limit (rad/s or m/s; `inf` when the URDF gives none).
    pub velocity: f64,
    /// Effort limit (N·m or N; `inf` when the URDF gives none).
    pub effort: f64,
    /// The mimic relation, for a joint that follows another.
    pub mimic: Option<Mimic>,
    /// Index of this joint's independent coordinate in `q`, for movable
    /// joints that are not mimic followers.
    pub dof: Option<usize>,
}

/// Where a collision shape came from.
#[derive(Clone, Debug, PartialEq)]
pub enum GeometrySource {
    /// A URDF primitive (`box`, `cylinder`, `capsule`, `sphere`).
    Primitive(&'static str),
    /// A mesh file (absolute path).
    Mesh(PathBuf),
}

/// One collision shape of a link, in the link frame.
#[derive(Clone)]
pub struct ColliderInfo {
    /// The parry shape, centred as parry expects (cylinders and capsules
    /// along their local axis as built by rapier3d-urdf).
    pub shape: SharedShape,
    /// Pose of the shape in the link frame.
    pub local: Isometry3<f64>,
    /// Where it came from.
    pub source: GeometrySource,
}

impl std::fmt::Debug for ColliderInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColliderInfo")
            .field("shape", &self.shape.shape_type())
            .field("local", &self.local)
            .field("source", &self.source)
            .finish()
    }
}

/// One URDF link.
#[derive(Clone, Debug)]
pub struct LinkInfo {
    /// Name.
    pub name: String,
    /// The joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Mass from `<inertial>` (kg; 0 when absent).
    pub mass: f64,
    /// Centre of mass in the link frame.
    pub com: Vector3<f64>,
    /// Collision shapes.
    pub colliders: Vec<ColliderInfo>,
    /// Number of `<visual>` elements.
    pub visuals: usize,
}

/// A loaded, validated robot description.
#[derive(Clone, Debug)]
pub struct RobotModel {
    /// `<robot name>`.
    pub name: String,
    /// The URDF file.
    pub path: PathBuf,
    /// Links, in file order.
    pub links: Vec<LinkInfo>,
    /// Joints, in file order.
    pub joints: Vec<JointInfo>,
    /// The root link.
    pub root: usize,
    /// Links ordered root first, every parent before its children.
    pub order: Vec<usize>,
    /// The joints behind each independent coordinate, in `q` order.
    pub dof_joints: Vec<usize>,
    /// The main chain: link indices from the root to the tool link.
    pub chain: Vec<usize>,
    /// Which link is the tool and why: the scenario's `robot.tool_link`, the
    /// hand of a parallel gripper (the link holding two or more finger
    /// joints, which are prismatic), or the tip of the main chain.
    pub tool_reason: String,
    /// The tool point in the tool link's frame (`robot.tool_offset`; 0 = the
    /// link's origin), m.
    pub tool_offset: Vector3<f64>,
    /// What the loader ignored or assumed, one sentence each.
    pub notes: Vec<String>,
    /// The parsed URDF with every mesh path made absolute.
    pub urdf: urdf_rs::Robot,
}

impl RobotModel {
    /// Number of independent coordinates (movable joints that are not mimic
    /// followers).
    pub fn dof(&self) -> usize {
        self.dof_joints.len()
    }

    /// Index of the link named `name`.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the joint named `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The tool link: the last link of the main chain, which carries the
    /// tool point.
    pub fn tip(&self) -> usize {
        *self.chain.last().unwrap_or(&self.root)
    }

    /// The tool point in the world for the link poses `links` (one per link,
    /// as forward kinematics gives them).
    pub fn tool_point(&self, links: &[Isometry3<f64>]) -> Point3<f64> {
        links[self.tip()] * Point3::from(self.tool_offset)
    }

    /// Whether coordinate `d` moves no link of the main chain (a gripper's
    /// finger below the tool link): it is then held at its neutral value,
    /// its range that one value for the planner, the shield and the task.
    pub fn is_held(&self, d: usize) -> bool {
        !self.chain.contains(&self.joints[self.dof_joints[d]].child)
    }

    /// Lower and upper limits of each independent coordinate; a held one
    /// ([`Self::is_held`]) has its neutral value for both.
    pub fn dof_limits(&self) -> Vec<(f64, f64)> {
        self.dof_joints
            .iter()
            .enumerate()
            .map(|(d, &j)| {
                let (lo, hi) = (self.joints[j].lower, self.joints[j].upper);
                if self.is_held(d) {
                    let v = neutral_value(lo, hi);
                    (v, v)
                } else {
                    (lo, hi)
                }
            })
            .collect()
    }

    /// Value of every joint (followers included) for the independent
    /// coordinates `q`; fixed joints get 0.
    pub fn joint_values(&self, q: &[f64]) -> Vec<f64> {
        let mut v = vec![0.0; self.joints.len()];
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(d) = joint.dof {
                v[j] = q[d];
            }
        }
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(m) = &joint.mimic {
                let leader = self.joints[m.leader].dof.map(|d| q[d]).unwrap_or(0.0);
                v[j] = m.multiplier * leader + m.offset;
            }
        }
        v
    }

    /// A configuration inside the limits: 0 where 0 is allowed, else the
    /// middle of the range.
    pub fn neutral(&self) -> Vec<f64> {
        self.dof_limits()
            .iter()
            .map(|&(lo, hi)| neutral_value(lo, hi))
            .collect()
    }
}

/// 0 where `[lo, hi]` allows it, else the middle of the range.
fn neutral_value(lo: f64, hi: f64) -> f64 {
    if lo <= 0.0 && 0.0 <= hi {
        0.0
    } else {
        0.5 * (lo + hi)
    }
}
