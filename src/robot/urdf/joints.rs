//! The link and joint stages of loading: unique link names, and every joint
//! checked (known links, supported type, one parent per link, finite origin,
//! axis and limits) and converted, then the mimic relations.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use super::error::{UrdfError, check_finite, structure};
use super::model::{JointInfo, JointKind, Mimic};

/// The index of every link by name; refuses an empty robot and duplicate
/// names.
pub(super) fn index_links(
    file: &Path,
    robot: &urdf_rs::Robot,
) -> Result<HashMap<String, usize>, UrdfError> {
    if robot.links.is_empty() {
        return Err(structure(file, "robot", "the URDF has no <link>"));
    }
    let mut link_by_name: HashMap<String, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_by_name.insert(l.name.clone(), i).is_some() {
            return Err(structure(
                file,
                format!("link \"{}\"", l.name),
                "two links have this name; link names must be unique",
            ));
        }
    }
    Ok(link_by_name)
}

/// The joints as checked data, before mimic relations and coordinates.
pub(super) struct ParsedJoints {
    /// Every joint, in file order (`mimic` and `dof` still unset).
    pub joints: Vec<JointInfo>,
    /// For each link, the joint whose child it is.
    pub parent_joint: Vec<Option<usize>>,
    /// The index of every joint by name.
    pub joint_by_name: HashMap<String, usize>,
}

/// Checks and converts every joint: unique names, known links, supported
/// types, one parent per link. Notes what is ignored or assumed.
pub(super) fn parse_joints(
    file: &Path,
    robot: &urdf_rs::Robot,
    link_by_name: &HashMap<String, usize>,
    notes: &mut Vec<String>,
) -> Result<ParsedJoints, UrdfError> {
    let mut joint_by_name: HashMap<String, usize> = HashMap::new();
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut joints = Vec::with_capacity(robot.joints.len());
    for (ji, j) in robot.joints.iter().enumerate() {
        let place = format!("joint \"{}\"", j.name);
        if joint_by_name.insert(j.name.clone(), ji).is_some() {
            return Err(structure(
                file,
                &place,
                "two joints have this name; joint names must be unique",
            ));
        }
        let parent = *link_by_name.get(&j.parent.link).ok_or_else(|| {
            structure(
                file,
                &place,
                format!("parent link \"{}\" is not defined", j.parent.link),
            )
        })?;
        let child = *link_by_name.get(&j.child.link).ok_or_else(|| {
            structure(
                file,
                &place,
                format!("child link \"{}\" is not defined", j.child.link),
            )
        })?;
        if parent == child {
            return Err(structure(
                file,
                &place,
                "the joint connects a link to itself",
            ));
        }
        if let Some(other) = parent_joint[child] {
            return Err(structure(
                file,
                &place,
                format!(
                    "link \"{}\" is already the child of joint \"{}\"; a URDF must be a tree (each link has one parent)",
                    j.child.link, robot.joints[other].name
                ),
            ));
        }
        parent_joint[child] = Some(ji);
        joints.push(parse_joint(file, &place, j, parent, child, notes)?);
    }
    Ok(ParsedJoints {
        joints,
        parent_joint,
        joint_by_name,
    })
}

/// One joint's type, origin, axis and limits.
fn parse_joint(
    file: &Path,
    place: &str,
    j: &urdf_rs::Joint,
    parent: usize,
    child: usize,
    notes: &mut Vec<String>,
) -> Result<JointInfo, UrdfError> {
    let kind = joint_kind(file, place, &j.joint_type)?;
    check_finite(
        file,
        place,
        "<origin> xyz/rpy",
        &[j.origin.xyz.0, j.origin.rpy.0].concat(),
    )?;
    let origin = pose_to_iso(&j.origin);
    let axis_raw = Vector3::from(j.axis.xyz.0);
    let axis = if kind.is_movable() {
        check_finite(file, place, "<axis xyz>", &j.axis.xyz.0)?;
        Unit::try_new(axis_raw, 1e-9)
            .ok_or_else(|| structure(file, place, "the <axis> is the zero vector"))?
    } else {
        Vector3::z_axis()
    };
    let (lower, upper) = position_limits(file, place, j, kind, notes)?;
    let (velocity, effort) = rate_limits(j, kind, notes);
    if j.calibration.is_some() {
        notes.push(format!("joint \"{}\": <calibration> ignored", j.name));
    }
    Ok(JointInfo {
        name: j.name.clone(),
        kind,
        parent,
        child,
        origin,
        axis,
        lower,
        upper,
        velocity,
        effort,
        mimic: None,
        dof: None,
    })
}

/// The project's joint type for a URDF type; refuses floating, planar and
/// spherical joints.
fn joint_kind(
    file: &Path,
    place: &str,
    joint_type: &urdf_rs::JointType,
) -> Result<JointKind, UrdfError> {
    Ok(match joint_type {
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Floating => {
            return Err(structure(
                file,
                place,
                "floating joints (floating bases) are not supported: the arm must be bolted down; remove the joint and place the robot with the scenario's base pose",
            ));
        }
        urdf_rs::JointType::Planar | urdf_rs::JointType::Spherical => {
            return Err(structure(
                file,
                place,
                "planar and spherical joints are not supported (use revolute, continuous, prismatic or fixed)",
            ));
        }
    })
}

/// Lower and upper position limits: checked for limited joints, infinite
/// for continuous ones, 0 for fixed ones.
fn position_limits(
    file: &Path,
    place: &str,
    j: &urdf_rs::Joint,
    kind: JointKind,
    notes: &mut Vec<String>,
) -> Result<(f64, f64), UrdfError> {
    let (mut lower, mut upper) = (j.limit.lower, j.limit.upper);
    match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            check_finite(file, place, "<limit lower/upper>", &[lower, upper])?;
            if lower > upper {
                return Err(structure(
                    file,
                    place,
                    format!("<limit> lower {lower} is above upper {upper}"),
                ));
            }
            if lower == 0.0 && upper == 0.0 {
                notes.push(format!(
                    "joint \"{}\": limits lower = upper = 0 (missing <limit>?); the joint cannot move",
                    j.name
                ));
            }
        }
        JointKind::Continuous => {
            lower = f64::NEG_INFINITY;
            upper = f64::INFINITY;
        }
        JointKind::Fixed => {
            lower = 0.0;
            upper = 0.0;
        }
    }
    Ok((lower, upper))
}

/// Velocity and effort limits (infinite where the URDF gives none), noting
/// the elements of a movable joint that are ignored.
fn rate_limits(j: &urdf_rs::Joint, kind: JointKind, notes: &mut Vec<String>) -> (f64, f64) {
    let mut velocity = j.limit.velocity;
    let mut effort = j.limit.effort;
    if kind.is_movable() {
        if !(velocity.is_finite() && velocity > 0.0) {
            notes.push(format!(
                "joint \"{}\": no positive velocity limit; treated as unlimited",
                j.name
            ));
            velocity = f64::INFINITY;
        }
        if !(effort.is_finite() && effort > 0.0) {
            notes.push(format!(
                "joint \"{}\": no positive effort limit; the motor force is unlimited",
                j.name
            ));
            effort = f64::INFINITY;
        }
        if j.dynamics.is_some() {
            notes.push(format!(
                "joint \"{}\": <dynamics> damping/friction ignored",
                j.name
            ));
        }
        if j.safety_controller.is_some() {
            notes.push(format!(
                "joint \"{}\": <safety_controller> ignored (the hard <limit> is used)",
                j.name
            ));
        }
    }
    (velocity, effort)
}

/// Sets the mimic relation of every follower joint; refuses unknown,
/// self-referencing, chained and fixed leaders.
pub(super) fn resolve_mimics(
    file: &Path,
    robot: &urdf_rs::Robot,
    joint_by_name: &HashMap<String, usize>,
    joints: &mut [JointInfo],
    notes: &mut Vec<String>,
) -> Result<(), UrdfError> {
    for (ji, j) in robot.joints.iter().enumerate() {
        let Some(m) = &j.mimic else { continue };
        let place = format!("joint \"{}\"", j.name);
        if !joints[ji].kind.is_movable() {
            notes.push(format!(
                "joint \"{}\": <mimic> on a fixed joint ignored",
                j.name
            ));
            continue;
        }
        let leader = *joint_by_name.get(&m.joint).ok_or_else(|| {
            structure(
                file,
                &place,
                format!("<mimic joint=\"{}\">: no joint has that name", m.joint),
            )
        })?;
        if leader == ji {
            return Err(structure(file, &place, "<mimic> names the joint itself"));
        }
        if robot.joints[leader].mimic.is_some() {
            return Err(structure(
                file,
                &place,
                format!(
                    "<mimic> leader \"{}\" is itself a mimic joint; chains of mimic joints are not supported",
                    m.joint
                ),
            ));
        }
        if !joints[leader].kind.is_movable() {
            return Err(structure(
                file,
                &place,
                format!("<mimic> leader \"{}\" is a fixed joint", m.joint),
            ));
        }
        let multiplier = m.multiplier.unwrap_or(1.0);
        let offset = m.offset.unwrap_or(0.0);
        check_finite(
            file,
            &place,
            "<mimic> multiplier/offset",
            &[multiplier, offset],
        )?;
        joints[ji].mimic = Some(Mimic {
            leader,
            multiplier,
            offset,
        });
    }
    Ok(())
}

/// A URDF `<origin>` as an isometry.
pub(super) fn pose_to_iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}
