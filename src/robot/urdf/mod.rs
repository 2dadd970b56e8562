//! URDF loading for any URDF a user brings: parsing (urdf-rs, as used by
//! rapier3d-urdf), structural checks (one root, no cycles, supported joint
//! types, mimic joints), `package://` and relative mesh path resolution, mesh
//! loading (STL, OBJ, DAE) with errors that name the link and the file, and a
//! list of what the loader ignores.
//!
//! The result, [`RobotModel`], is plain data: the links, the joints, the
//! collision shapes (as parry shapes in their link frame) and the URDF with
//! every mesh path made absolute, ready for `rapier3d_urdf::UrdfRobot`.
//!
//! Loading runs in named stages, one file each: the links and joints
//! (`joints`), the tree and its coordinates (`tree`), the geometry (`links`,
//! with `packages` resolving paths and `mesh` loading mesh files). The
//! types are in `model`, the errors in `error`.

mod error;
mod joints;
mod links;
mod mesh;
mod model;
mod packages;
mod tree;

use std::path::{Path, PathBuf};

use rapier3d_urdf::urdf_rs;

pub use error::UrdfError;
pub use model::{ColliderInfo, GeometrySource, JointInfo, JointKind, LinkInfo, Mimic, RobotModel};

/// How to load a URDF.
#[derive(Clone, Debug)]
pub struct LoadOptions {
    /// Extra folders searched for `package://NAME/...` (a folder that is the
    /// package itself, or holds it as a subfolder), before `ROS_PACKAGE_PATH`.
    pub package_paths: Vec<PathBuf>,
    /// Also search the folders of the `ROS_PACKAGE_PATH` environment variable.
    pub use_ros_package_path: bool,
    /// Refuse a URDF with no revolute, continuous or prismatic joint (an arm
    /// must move; a static environment such as a table need not).
    pub require_movable_joint: bool,
    /// The link whose origin is the tool point (`robot.tool_link`); `None`
    /// picks it by the rule of [`RobotModel::tool_reason`].
    pub tool_link: Option<String>,
    /// The tool point in the tool link's frame (`robot.tool_offset`), m.
    pub tool_offset: [f64; 3],
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            package_paths: Vec::new(),
            use_ros_package_path: true,
            require_movable_joint: true,
            tool_link: None,
            tool_offset: [0.0; 3],
        }
    }
}

/// Loads and validates a URDF file.
pub fn load_urdf(path: &Path, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| UrdfError::Parse {
        file: path.to_path_buf(),
        problem: e.to_string(),
    })?;
    build_model(path, robot, options)
}

/// Checks and converts a parsed URDF, stage by stage.
fn build_model(
    file: &Path,
    mut robot: urdf_rs::Robot,
    options: &LoadOptions,
) -> Result<RobotModel, UrdfError> {
    let mut notes = Vec::new();
    let link_by_name = joints::index_links(file, &robot)?;
    let joints::ParsedJoints {
        mut joints,
        parent_joint,
        joint_by_name,
    } = joints::parse_joints(file, &robot, &link_by_name, &mut notes)?;
    joints::resolve_mimics(file, &robot, &joint_by_name, &mut joints, &mut notes)?;
    let tree = tree::build_tree(file, &robot, &joints, &parent_joint)?;
    let dof_joints =
        tree::assign_coordinates(file, &tree, &parent_joint, &mut joints, options, &mut notes)?;
    let links = links::load_links(file, &mut robot, &parent_joint, options)?;
    let chain = tree::main_chain(&tree, &links, &joints);
    let (chain, tool_reason) = tree::tool_chain(
        file,
        &tree,
        &links,
        &joints,
        chain,
        options.tool_link.as_deref(),
    )?;
    if !robot.materials.is_empty() {
        notes.push("top-level <material> colours are used for display only".into());
    }
    Ok(RobotModel {
        name: robot.name.clone(),
        path: file.to_path_buf(),
        links,
        joints,
        root: tree.root,
        order: tree.order,
        dof_joints,
        chain,
        tool_reason,
        tool_offset: options.tool_offset.into(),
        notes,
        urdf: robot,
    })
}
