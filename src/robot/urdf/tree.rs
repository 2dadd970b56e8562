//! The tree stage of loading: one root, every link reachable from it, the
//! independent coordinates in tree order, the main chain and the tool link.

use std::path::Path;

use rapier3d_urdf::urdf_rs;

use super::LoadOptions;
use super::error::{UrdfError, structure};
use super::model::{JointInfo, JointKind, LinkInfo};

/// The link tree: its root, the joints below each link, and the links
/// ordered root first.
pub(super) struct Tree {
    /// The root link.
    pub root: usize,
    /// For each link, the joints whose parent it is.
    pub children: Vec<Vec<usize>>,
    /// Links ordered root first, every parent before its children.
    pub order: Vec<usize>,
}

/// Finds the one root and orders the links; refuses several roots and
/// cycles.
pub(super) fn build_tree(
    file: &Path,
    robot: &urdf_rs::Robot,
    joints: &[JointInfo],
    parent_joint: &[Option<usize>],
) -> Result<Tree, UrdfError> {
    // Root: exactly one link without a parent; every link reachable from it.
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(structure(
                file,
                "joints",
                "every link is the child of a joint, so the joints form a cycle and there is no root link",
            ));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&i| robot.links[i].name.as_str()).collect();
            return Err(structure(
                file,
                "links",
                format!(
                    "{} links have no parent joint ({}); a URDF must be one tree with one root",
                    names.len(),
                    names.join(", ")
                ),
            ));
        }
    };
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in joints.iter().enumerate() {
        children[j.parent].push(ji);
    }
    let mut order = vec![root];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        for &ji in &children[l] {
            order.push(joints[ji].child);
        }
        k += 1;
    }
    if order.len() != robot.links.len() {
        let unreachable: Vec<&str> = (0..robot.links.len())
            .filter(|i| !order.contains(i))
            .map(|i| robot.links[i].name.as_str())
            .collect();
        return Err(structure(
            file,
            "joints",
            format!(
                "the joints form a cycle: links {} cannot be reached from the root \"{}\"",
                unreachable.join(", "),
                robot.links[root].name
            ),
        ));
    }
    Ok(Tree {
        root,
        children,
        order,
    })
}

/// Numbers the independent coordinates in tree order (setting each joint's
/// `dof`), refuses a robot without a movable joint when `options` asks for
/// one, and notes the mimic followers. Returns the joint behind each
/// coordinate.
pub(super) fn assign_coordinates(
    file: &Path,
    tree: &Tree,
    parent_joint: &[Option<usize>],
    joints: &mut [JointInfo],
    options: &LoadOptions,
    notes: &mut Vec<String>,
) -> Result<Vec<usize>, UrdfError> {
    let mut dof_joints = Vec::new();
    for &l in &tree.order[1..] {
        let ji = parent_joint[l].expect("non-root links have a parent joint");
        if joints[ji].kind.is_movable() && joints[ji].mimic.is_none() {
            joints[ji].dof = Some(dof_joints.len());
            dof_joints.push(ji);
        }
    }
    let movable = joints.iter().filter(|j| j.kind.is_movable()).count();
    if options.require_movable_joint && movable == 0 {
        return Err(structure(
            file,
            "joints",
            "no movable joint: an arm needs at least one revolute, continuous or prismatic joint",
        ));
    }
    for j in joints.iter() {
        if let Some(m) = &j.mimic {
            notes.push(format!(
                "joint \"{}\" mimics \"{}\" (x{} {:+}); it is not an independent coordinate",
                j.name, joints[m.leader].name, m.multiplier, m.offset
            ));
        }
    }
    Ok(dof_joints)
}

/// The main chain: the leaf with the most rotary joints on its path, then
/// the fewest prismatic ones (gripper fingers), then the deepest; link
/// indices from the root to that tip.
pub(super) fn main_chain(tree: &Tree, links: &[LinkInfo], joints: &[JointInfo]) -> Vec<usize> {
    let mut best: Option<((usize, i64, usize), usize)> = None;
    for &l in &tree.order {
        if !tree.children[l].is_empty() {
            continue;
        }
        let path = path_to(links, joints, l);
        let mut rotary = 0;
        let mut prismatic = 0;
        for &pl in &path {
            if let Some(ji) = links[pl].parent_joint {
                match joints[ji].kind {
                    JointKind::Revolute | JointKind::Continuous => rotary += 1,
                    JointKind::Prismatic => prismatic += 1,
                    JointKind::Fixed => {}
                }
            }
        }
        let key = (rotary, -(prismatic as i64), path.len());
        if best.as_ref().is_none_or(|(k, _)| key > *k) {
            best = Some((key, l));
        }
    }
    let tip = best.map(|(_, l)| l).unwrap_or(tree.root);
    path_to(links, joints, tip)
}

/// The tool link and why it was chosen: `requested` (a scenario's
/// `robot.tool_link`) when given; else, where the chain ends in a finger
/// (below a prismatic joint, no rotary joint after it), the deepest link of
/// the chain that holds two or more prismatic joints (the hand of a
/// parallel gripper: its fingers open and close relative to it, so it, not
/// a finger, carries the tool); else the chain's tip. Returns the chain
/// from the root to the tool link.
pub(super) fn tool_chain(
    file: &Path,
    tree: &Tree,
    links: &[LinkInfo],
    joints: &[JointInfo],
    chain: Vec<usize>,
    requested: Option<&str>,
) -> Result<(Vec<usize>, String), UrdfError> {
    if let Some(name) = requested {
        let Some(l) = links.iter().position(|l| l.name == name) else {
            let names: Vec<&str> = links.iter().map(|l| l.name.as_str()).collect();
            return Err(structure(
                file,
                "robot.tool_link",
                format!("no link is named \"{name}\" (links: {})", names.join(", ")),
            ));
        };
        return Ok((
            path_to(links, joints, l),
            format!("{name}: robot.tool_link"),
        ));
    }
    let prismatic_children = |l: usize| -> Vec<usize> {
        tree.children[l]
            .iter()
            .copied()
            .filter(|&j| joints[j].kind == JointKind::Prismatic)
            .collect()
    };
    for (k, &l) in chain.iter().enumerate().rev() {
        let fingers = prismatic_children(l);
        if fingers.len() >= 2 {
            // Only where the chain's tip is itself a finger (below a
            // prismatic joint): a fixed TCP link under the hand stays the tool.
            let tail_kinds: Vec<JointKind> = chain[k + 1..]
                .iter()
                .filter_map(|&c| links[c].parent_joint.map(|j| joints[j].kind))
                .collect();
            let tail_ok = tail_kinds.contains(&JointKind::Prismatic)
                && tail_kinds
                    .iter()
                    .all(|k| matches!(k, JointKind::Prismatic | JointKind::Fixed));
            if tail_ok {
                let names: Vec<&str> = fingers.iter().map(|&j| joints[j].name.as_str()).collect();
                let reason = format!(
                    "{}: the gripper's fingers move on the prismatic joints {} below it, so it is the last link that carries the tool (robot.tool_link names another)",
                    links[l].name,
                    names.join(", ")
                );
                return Ok((chain[..=k].to_vec(), reason));
            }
        }
        let rotary = links[l]
            .parent_joint
            .is_some_and(|j| matches!(joints[j].kind, JointKind::Revolute | JointKind::Continuous));
        if rotary {
            break;
        }
    }
    let tip = *chain.last().unwrap_or(&tree.root);
    Ok((
        chain,
        format!(
            "{}: the tip of the main chain (the leaf with the most rotary joints above it)",
            links[tip].name
        ),
    ))
}

/// Link indices from the root to `link`.
fn path_to(links: &[LinkInfo], joints: &[JointInfo], link: usize) -> Vec<usize> {
    let mut path = vec![link];
    let mut l = link;
    while let Some(j) = links[l].parent_joint {
        l = joints[j].parent;
        path.push(l);
    }
    path.reverse();
    path
}
