//! Forward kinematics and Jacobians for a [`RobotModel`], in f64, without
//! Rapier: link poses for a configuration, the world position and Jacobian
//! of any point on a link, and of every collision proxy.
//!
//! Mimic followers are handled: a follower's motion is `multiplier` times
//! its leader's, so its Jacobian column is added to the leader's.

use nalgebra::{Isometry3, Matrix3xX, Point3, Translation3, UnitQuaternion, Vector3};

use super::proxies::{Proxy, ProxyShape};
use super::urdf::{JointKind, RobotModel};

/// A capsule placed in the world: its segment's ends and its radius.
pub type PlacedCapsule = (Point3<f64>, Point3<f64>, f64);

/// Precomputed kinematic tree of a robot.
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Links in tree order (parents first).
    order: Vec<usize>,
    /// For each link: (parent link, joint index) or `None` for the root.
    parent: Vec<Option<(usize, usize)>>,
    /// For each joint: origin, axis, kind, and (column, multiplier, offset)
    /// giving its value from `q` (`None` for fixed joints).
    joints: Vec<JointKin>,
    /// For each link: the movable joints on its path from the root.
    ancestors: Vec<Vec<usize>>,
    /// Pose of the root link in the world.
    base: Isometry3<f64>,
    dof: usize,
}

#[derive(Clone, Debug)]
struct JointKin {
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    kind: JointKind,
    /// `q[col] * mult + offset`.
    source: Option<(usize, f64, f64)>,
}

/// Link frames and joint axes for one configuration.
#[derive(Clone, Debug)]
pub struct FkResult {
    /// World pose of every link (index = link index).
    pub links: Vec<Isometry3<f64>>,
    /// World position of every joint frame origin (index = joint index).
    pub joint_origins: Vec<Point3<f64>>,
    /// World direction of every joint axis (index = joint index).
    pub joint_axes: Vec<Vector3<f64>>,
}

/// A proxy placed in the world with the Jacobians of its defining points.
#[derive(Clone, Debug)]
pub struct ProxyState {
    /// First point (sphere centre or capsule start), world.
    pub a: Point3<f64>,
    /// Capsule end (equal to `a` for a sphere), world.
    pub b: Point3<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Jacobian of `a` with respect to `q` (3 × dof).
    pub ja: Matrix3xX<f64>,
    /// Jacobian of `b` with respect to `q` (3 × dof).
    pub jb: Matrix3xX<f64>,
}

impl Kinematics {
    /// Builds the tree of `model` with its root at `base`.
    pub fn new(model: &RobotModel, base: Isometry3<f64>) -> Self {
        let n = model.links.len();
        let mut parent = vec![None; n];
        for (ji, j) in model.joints.iter().enumerate() {
            parent[j.child] = Some((j.parent, ji));
        }
        let joints = model
            .joints
            .iter()
            .map(|j| {
                let source = if let Some(d) = j.dof {
                    Some((d, 1.0, 0.0))
                } else if let Some(m) = &j.mimic {
                    model.joints[m.leader]
                        .dof
                        .map(|d| (d, m.multiplier, m.offset))
                } else {
                    None
                };
                JointKin {
                    origin: j.origin,
                    axis: j.axis.into_inner(),
                    kind: j.kind,
                    source: if j.kind.is_movable() { source } else { None },
                }
            })
            .collect::<Vec<_>>();
        let mut ancestors = vec![Vec::new(); n];
        for &l in &model.order {
            if let Some((p, ji)) = parent[l] {
                let mut a = ancestors[p].clone();
                if joints[ji].source.is_some() {
                    a.push(ji);
                }
                ancestors[l] = a;
            }
        }
        Kinematics {
            order: model.order.clone(),
            parent,
            joints,
            ancestors,
            base,
            dof: model.dof(),
        }
    }

    /// Number of independent coordinates.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Pose of the root link in the world.
    pub fn base(&self) -> Isometry3<f64> {
        self.base
    }

    /// Value of joint `ji` for configuration `q`.
    fn joint_value(&self, ji: usize, q: &[f64]) -> f64 {
        match self.joints[ji].source {
            Some((c, m, o)) => q[c] * m + o,
            None => 0.0,
        }
    }

    /// Forward kinematics of every link for configuration `q` (length dof).
    ///
    /// # Panics
    /// If `q.len()` differs from [`Self::dof`] (a programming error).
    pub fn forward(&self, q: &[f64]) -> FkResult {
        let mut fk = FkResult {
            links: Vec::new(),
            joint_origins: Vec::new(),
            joint_axes: Vec::new(),
        };
        self.forward_into(q, &mut fk);
        fk
    }

    /// Like [`Self::forward`], written into `fk` (its storage reused).
    ///
    /// # Panics
    /// If `q.len()` differs from [`Self::dof`] (a programming error).
    pub fn forward_into(&self, q: &[f64], fk: &mut FkResult) {
        assert_eq!(
            q.len(),
            self.dof,
            "configuration length must equal the robot's dof"
        );
        let n = self.parent.len();
        let FkResult {
            links,
            joint_origins,
            joint_axes,
        } = fk;
        links.clear();
        links.resize(n, Isometry3::identity());
        joint_origins.clear();
        joint_origins.resize(self.joints.len(), Point3::origin());
        joint_axes.clear();
        joint_axes.resize(self.joints.len(), Vector3::z());
        for &l in &self.order {
            match self.parent[l] {
                None => links[l] = self.base,
                Some((p, ji)) => {
                    let j = &self.joints[ji];
                    let frame = links[p] * j.origin;
                    joint_origins[ji] = Point3::from(frame.translation.vector);
                    joint_axes[ji] = frame.rotation * j.axis;
                    let v = self.joint_value(ji, q);
                    let motion = match j.kind {
                        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                            Translation3::identity(),
                            UnitQuaternion::from_scaled_axis(j.axis * v),
                        ),
                        JointKind::Prismatic => Isometry3::from_parts(
                            Translation3::from(j.axis * v),
                            UnitQuaternion::identity(),
                        ),
                        JointKind::Fixed => Isometry3::identity(),
                    };
                    links[l] = frame * motion;
                }
            }
        }
    }

    /// Jacobian (3 × dof) of a point `p` (world) rigidly attached to `link`,
    /// for the configuration `fk` was computed at.
    pub fn point_jacobian(&self, fk: &FkResult, link: usize, p: &Point3<f64>) -> Matrix3xX<f64> {
        let mut jac = Matrix3xX::zeros(self.dof);
        self.add_point_jacobian(fk, link, p, &mut jac);
        jac
    }

    fn add_point_jacobian(
        &self,
        fk: &FkResult,
        link: usize,
        p: &Point3<f64>,
        jac: &mut Matrix3xX<f64>,
    ) {
        for &ji in &self.ancestors[link] {
            let j = &self.joints[ji];
            let Some((c, m, _)) = j.source else { continue };
            let axis = fk.joint_axes[ji];
            let col = match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    axis.cross(&(p - fk.joint_origins[ji]))
                }
                JointKind::Prismatic => axis,
                JointKind::Fixed => continue,
            };
            let mut dst = jac.column_mut(c);
            dst += col * m;
        }
    }

    /// Whether some movable joint moves `link`.
    pub fn is_moved(&self, link: usize) -> bool {
        !self.ancestors[link].is_empty()
    }

    /// An upper bound on the speed of every surface point of the capsule
    /// `(a, b, radius)` rigidly attached to `link` (world points of the
    /// configuration `fk` was computed at) when the joints move at `qd`,
    /// m/s. The velocity of an axis point is affine along the axis, so its
    /// norm peaks at an end; a surface point adds the link's spin times the
    /// radius. A capsule on its own joint's axis (a base link turning about
    /// itself) so gets its surface speed, not zero.
    pub fn capsule_speed_bound(
        &self,
        fk: &FkResult,
        link: usize,
        (a, b, radius): (&Point3<f64>, &Point3<f64>, f64),
        qd: &[f64],
    ) -> f64 {
        let mut va = Vector3::zeros();
        let mut vb = Vector3::zeros();
        let mut spin = Vector3::zeros();
        for &ji in &self.ancestors[link] {
            let j = &self.joints[ji];
            let Some((c, m, _)) = j.source else { continue };
            let rate = qd[c] * m;
            let axis = fk.joint_axes[ji];
            match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    let o = fk.joint_origins[ji];
                    va += axis.cross(&(a - o)) * rate;
                    vb += axis.cross(&(b - o)) * rate;
                    spin += axis * rate;
                }
                JointKind::Prismatic => {
                    va += axis * rate;
                    vb += axis * rate;
                }
                JointKind::Fixed => {}
            }
        }
        va.norm().max(vb.norm()) + spin.norm() * radius
    }

    /// Every proxy in the world with the Jacobians of its points.
    pub fn proxies(&self, q: &[f64], proxies: &[Proxy]) -> Vec<ProxyState> {
        let mut out = Vec::new();
        self.proxies_into(q, proxies, &mut out);
        out
    }

    /// Every proxy in the world as `(a, b, radius)`, without Jacobians (for
    /// callers that only test distances, such as the safety shield).
    pub fn proxy_capsules(&self, q: &[f64], proxies: &[Proxy]) -> Vec<PlacedCapsule> {
        let fk = self.forward(q);
        self.proxy_capsules_at(&fk, proxies)
    }

    /// Like [`Self::proxy_capsules`], for an already computed [`FkResult`].
    pub fn proxy_capsules_at(&self, fk: &FkResult, proxies: &[Proxy]) -> Vec<PlacedCapsule> {
        proxies.iter().map(|px| place(fk, px)).collect()
    }

    /// Like [`Self::proxies`], written into `out` (resized to the proxies)
    /// so that its Jacobians' storage is reused: the planners evaluate
    /// every waypoint's proxies at each iteration, and allocating them
    /// took a tenth of an episode's time.
    pub fn proxies_into(&self, q: &[f64], proxies: &[Proxy], out: &mut Vec<ProxyState>) {
        let fk = self.forward(q);
        self.proxies_at_into(&fk, proxies, out);
    }

    /// Like [`Self::proxies`], for an already computed [`FkResult`].
    pub fn proxies_at(&self, fk: &FkResult, proxies: &[Proxy]) -> Vec<ProxyState> {
        let mut out = Vec::new();
        self.proxies_at_into(fk, proxies, &mut out);
        out
    }

    /// Like [`Self::proxies_at`], written into `out` (resized to the
    /// proxies, its Jacobians' storage reused).
    pub fn proxies_at_into(&self, fk: &FkResult, proxies: &[Proxy], out: &mut Vec<ProxyState>) {
        out.resize_with(proxies.len(), unplaced);
        for (px, s) in proxies.iter().zip(out.iter_mut()) {
            let (a, b, radius) = place(fk, px);
            (s.a, s.b, s.radius) = (a, b, radius);
            self.proxy_jacobians_into(fk, px, (&a, &b), (&mut s.ja, &mut s.jb));
        }
    }

    /// Every proxy placed by `fk` (`a`, `b`, `radius`), with Jacobians
    /// left empty (3 × 0): for callers that compute them later, for the
    /// proxies that need them, with [`Self::proxy_jacobians_into`].
    pub fn place_proxies_into(&self, fk: &FkResult, proxies: &[Proxy], out: &mut Vec<ProxyState>) {
        out.resize_with(proxies.len(), unplaced);
        for (px, s) in proxies.iter().zip(out.iter_mut()) {
            (s.a, s.b, s.radius) = place(fk, px);
            for j in [&mut s.ja, &mut s.jb] {
                if j.ncols() != 0 {
                    *j = Matrix3xX::zeros(0);
                }
            }
        }
    }

    /// The Jacobians of proxy `px`'s points `a` and `b` (as placed by
    /// `fk`) into `ja` and `jb` (resized to 3 × dof).
    pub fn proxy_jacobians_into(
        &self,
        fk: &FkResult,
        px: &Proxy,
        (a, b): (&Point3<f64>, &Point3<f64>),
        (ja, jb): (&mut Matrix3xX<f64>, &mut Matrix3xX<f64>),
    ) {
        let dof = self.dof;
        for j in [&mut *ja, &mut *jb] {
            if j.ncols() == dof {
                j.fill(0.0);
            } else {
                *j = Matrix3xX::zeros(dof);
            }
        }
        self.add_point_jacobian(fk, px.link, a, ja);
        if a == b {
            jb.copy_from(ja);
        } else {
            self.add_point_jacobian(fk, px.link, b, jb);
        }
    }
}

/// A proxy state not yet placed, its Jacobians empty (3 × 0; they are
/// sized when first computed).
fn unplaced() -> ProxyState {
    ProxyState {
        a: Point3::origin(),
        b: Point3::origin(),
        radius: 0.0,
        ja: Matrix3xX::zeros(0),
        jb: Matrix3xX::zeros(0),
    }
}

/// Proxy `px` placed by its link's pose in `fk`: `(a, b, radius)` in the
/// world (`a == b` for a sphere).
fn place(fk: &FkResult, px: &Proxy) -> PlacedCapsule {
    let pose = fk.links[px.link];
    match px.shape {
        ProxyShape::Sphere { center, radius } => {
            let c = pose * center;
            (c, c, radius)
        }
        ProxyShape::Capsule { a, b, radius } => (pose * a, pose * b, radius),
    }
}

/// Rapier's own forward kinematics, as a reference for [`Kinematics`]: the
/// URDF inserted as a multibody (through rapier3d-urdf) with its root fixed
/// at `base`, its joints displaced to `q` (followers by their mimic law) and
/// `Multibody::forward_kinematics` run. Returns the pose of every link that
/// Rapier keeps as a body (frames-only links squeezed out by rapier3d-urdf
/// give `None`).
pub fn rapier_forward_kinematics(
    model: &RobotModel,
    base: &Isometry3<f64>,
    q: &[f64],
) -> Vec<Option<Isometry3<f64>>> {
    use rapier3d::dynamics::{ImpulseJointSet, MultibodyJointSet, RigidBodySet};
    use rapier3d::geometry::ColliderSet;
    use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

    use super::pose::{to_iso, to_pose};

    let options = UrdfLoaderOptions {
        create_colliders_from_collision_shapes: false,
        make_roots_fixed: true,
        shift: to_pose(base),
        ..Default::default()
    };
    let robot = UrdfRobot::from_robot(&model.urdf, options, std::path::Path::new("/"));
    let link_src: Vec<usize> = robot.links.iter().map(|l| l.urdf_link_index).collect();
    let joint_src: Vec<usize> = robot
        .joints
        .iter()
        .map(|j| j.source_urdf_joint_index())
        .collect();
    let mut bodies = RigidBodySet::new();
    let mut colliders = ColliderSet::new();
    let mut mbs = MultibodyJointSet::new();
    let _unused = ImpulseJointSet::new();
    let handles = robot.insert_using_multibody_joints(
        &mut bodies,
        &mut colliders,
        &mut mbs,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let values = model.joint_values(q);
    let mut any = None;
    for (k, h) in handles.joints.iter().enumerate() {
        let j = &model.joints[joint_src[k]];
        let Some(handle) = h.joint else { continue };
        if !j.kind.is_movable() {
            continue;
        }
        if let Some((mb, link_id)) = mbs.get_mut(handle)
            && let Some(link) = mb.link_mut(link_id)
        {
            link.joint
                .apply_displacement(&[values[joint_src[k]] as f32]);
            any = Some(handle);
        }
    }
    if let Some(h) = any
        && let Some((mb, _)) = mbs.get_mut(h)
    {
        mb.forward_kinematics(&bodies, true);
        mb.update_rigid_bodies(&mut bodies, false);
    }
    let mut out = vec![None; model.links.len()];
    for (k, lh) in handles.links.iter().enumerate() {
        out[link_src[k]] = Some(to_iso(bodies[lh.body].position()));
    }
    out
}
