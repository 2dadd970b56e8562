//! Robots: URDF loading ([`urdf`]), collision proxies ([`proxies`]),
//! kinematics with Jacobians ([`kinematics`]), the arm as the planner and
//! the shield see it ([`arm`], [`limits`]), the motor command they pass on
//! ([`command`]), capsule geometry ([`geometry`]) and the pose conversions
//! between nalgebra and Rapier ([`pose`]).
//!
//! [`RobotInfo`] is the summary `safehri robot info` prints.

pub mod arm;
pub mod command;
pub mod geometry;
pub mod ik;
pub mod kinematics;
pub mod limits;
pub mod pose;
pub mod proxies;
pub mod urdf;

pub use arm::{ArmError, MovingProxy, ProxyArm};
pub use command::MotorCommand;
pub use geometry::{CapsuleDistance, capsule_distance, closest_segment_params};
pub use kinematics::{FkResult, Kinematics, PlacedCapsule, ProxyState};
pub use limits::{
    CONTINUOUS_RANGE, DEFAULT_ACCELERATION_LIMIT, DEFAULT_VELOCITY_LIMIT, JointLimits,
};
pub use pose::{to_iso, to_pose};
pub use proxies::{Proxy, ProxyShape, compute_proxies};
pub use urdf::{JointKind, LoadOptions, RobotModel, UrdfError, load_urdf};

use serde::Serialize;

/// What `safehri robot info` reports about a robot.
#[derive(Clone, Debug, Serialize)]
pub struct RobotInfo {
    /// `<robot name>`.
    pub name: String,
    /// The URDF file.
    pub file: String,
    /// Independent coordinates.
    pub dof: usize,
    /// Every joint.
    pub joints: Vec<JointSummary>,
    /// Every link.
    pub links: Vec<LinkSummary>,
    /// Link names from the root to the tool link.
    pub chain: Vec<String>,
    /// The tool link and why it is the tool.
    pub tool: String,
    /// One proxy per collider.
    pub proxies: Vec<ProxySummary>,
    /// Total proxy volume over total collider volume (1 = exact).
    pub proxy_volume_ratio: f64,
    /// What the loader ignored or assumed.
    pub notes: Vec<String>,
}

/// One joint in [`RobotInfo`]. Unlimited values are `null` in JSON.
#[derive(Clone, Debug, Serialize)]
pub struct JointSummary {
    /// Name.
    pub name: String,
    /// `fixed`, `revolute`, `continuous` or `prismatic`.
    #[serde(rename = "type")]
    pub kind: JointKind,
    /// Parent link.
    pub parent: String,
    /// Child link.
    pub child: String,
    /// Lower limit (rad or m).
    pub lower: Option<f64>,
    /// Upper limit.
    pub upper: Option<f64>,
    /// Velocity limit.
    pub velocity: Option<f64>,
    /// Effort limit.
    pub effort: Option<f64>,
    /// Index in `q` for an independent coordinate.
    pub dof_index: Option<usize>,
    /// The leader joint, for a mimic follower.
    pub mimic: Option<String>,
    /// The value a coordinate off the tool's chain (a finger) is held at.
    pub held_at: Option<f64>,
}

/// One link in [`RobotInfo`].
#[derive(Clone, Debug, Serialize)]
pub struct LinkSummary {
    /// Name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Collision shapes, e.g. `["capsule", "mesh:/path/link.stl"]`.
    pub colliders: Vec<String>,
    /// Number of visual elements.
    pub visuals: usize,
}

/// One proxy in [`RobotInfo`].
#[derive(Clone, Debug, Serialize)]
pub struct ProxySummary {
    /// Link name.
    pub link: String,
    /// Index of the covered collider in the link.
    pub collider: usize,
    /// `sphere` or `capsule`.
    pub kind: &'static str,
    /// Radius, m.
    pub radius: f64,
    /// Sphere centre or capsule start, link frame.
    pub a: [f64; 3],
    /// Capsule end (the centre again for a sphere), link frame.
    pub b: [f64; 3],
    /// Proxy volume over collider volume.
    pub volume_ratio: f64,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl RobotInfo {
    /// Summarises a loaded robot and its proxies.
    pub fn new(model: &RobotModel, proxies: &[Proxy]) -> Self {
        let limits = model.dof_limits();
        let joints = model
            .joints
            .iter()
            .map(|j| JointSummary {
                name: j.name.clone(),
                kind: j.kind,
                parent: model.links[j.parent].name.clone(),
                child: model.links[j.child].name.clone(),
                lower: if j.kind.is_movable() {
                    finite(j.lower)
                } else {
                    None
                },
                upper: if j.kind.is_movable() {
                    finite(j.upper)
                } else {
                    None
                },
                velocity: if j.kind.is_movable() {
                    finite(j.velocity)
                } else {
                    None
                },
                effort: if j.kind.is_movable() {
                    finite(j.effort)
                } else {
                    None
                },
                dof_index: j.dof,
                held_at: j.dof.filter(|&d| model.is_held(d)).map(|d| limits[d].0),
                mimic: j
                    .mimic
                    .as_ref()
                    .map(|m| model.joints[m.leader].name.clone()),
            })
            .collect();
        let links = model
            .links
            .iter()
            .map(|l| LinkSummary {
                name: l.name.clone(),
                mass: l.mass,
                colliders: l
                    .colliders
                    .iter()
                    .map(|c| match &c.source {
                        urdf::GeometrySource::Primitive(p) => p.to_string(),
                        urdf::GeometrySource::Mesh(m) => format!("mesh:{}", m.display()),
                    })
                    .collect(),
                visuals: l.visuals,
            })
            .collect();
        let mut pv = 0.0;
        let mut cv = 0.0;
        let proxies_out = proxies
            .iter()
            .map(|p| {
                let c = &model.links[p.link].colliders[p.collider];
                pv += p.shape.volume();
                cv += proxies::collider_volume(c);
                let (kind, a, b) = match p.shape {
                    ProxyShape::Sphere { center, .. } => ("sphere", center, center),
                    ProxyShape::Capsule { a, b, .. } => ("capsule", a, b),
                };
                ProxySummary {
                    link: model.links[p.link].name.clone(),
                    collider: p.collider,
                    kind,
                    radius: p.shape.radius(),
                    a: [a.x, a.y, a.z],
                    b: [b.x, b.y, b.z],
                    volume_ratio: p.volume_ratio,
                }
            })
            .collect();
        RobotInfo {
            name: model.name.clone(),
            file: model.path.display().to_string(),
            dof: model.dof(),
            joints,
            links,
            chain: model
                .chain
                .iter()
                .map(|&l| model.links[l].name.clone())
                .collect(),
            tool: model.tool_reason.clone(),
            proxies: proxies_out,
            proxy_volume_ratio: if cv > 0.0 { pv / cv } else { 0.0 },
            notes: model.notes.clone(),
        }
    }

    /// Human-readable text.
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "robot \"{}\" ({}): {} dof",
            self.name, self.file, self.dof
        );
        let _ = writeln!(s, "chain: {}", self.chain.join(" -> "));
        let _ = writeln!(s, "tool: {}", self.tool);
        let _ = writeln!(s, "joints:");
        let f = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into());
        for j in &self.joints {
            let _ = writeln!(
                s,
                "  {:<24} {:<10} {} -> {}  lower {} upper {} velocity {} effort {}{}{}{}",
                j.name,
                j.kind.as_str(),
                j.parent,
                j.child,
                f(j.lower),
                f(j.upper),
                f(j.velocity),
                f(j.effort),
                j.dof_index.map(|d| format!("  q[{d}]")).unwrap_or_default(),
                j.mimic
                    .as_ref()
                    .map(|m| format!("  mimics {m}"))
                    .unwrap_or_default(),
                j.held_at
                    .map(|v| format!("  held at {v} (off the tool's chain)"))
                    .unwrap_or_default(),
            );
        }
        let _ = writeln!(s, "links:");
        for l in &self.links {
            let _ = writeln!(
                s,
                "  {:<24} mass {:>7.3} kg  colliders [{}]  visuals {}",
                l.name,
                l.mass,
                l.colliders.join(", "),
                l.visuals
            );
        }
        let _ = writeln!(
            s,
            "proxies: {} (total volume {:.2}x the colliders')",
            self.proxies.len(),
            self.proxy_volume_ratio
        );
        for p in &self.proxies {
            let _ = writeln!(
                s,
                "  {:<24} #{} {:<7} r {:.4}  a ({:.4}, {:.4}, {:.4})  b ({:.4}, {:.4}, {:.4})  volume x{:.2}",
                p.link,
                p.collider,
                p.kind,
                p.radius,
                p.a[0],
                p.a[1],
                p.a[2],
                p.b[0],
                p.b[1],
                p.b[2],
                p.volume_ratio
            );
        }
        if !self.notes.is_empty() {
            let _ = writeln!(s, "notes:");
            for n in &self.notes {
                let _ = writeln!(s, "  {n}");
            }
        }
        s
    }
}
