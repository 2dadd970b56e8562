//! `safehri robot info`, and loading a URDF named on the command line (with
//! a hint at `--package-path` when a mesh package is not found).

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Subcommand;

use safehri::robot::{LoadOptions, RobotInfo, RobotModel, UrdfError, compute_proxies, load_urdf};

/// The `safehri robot` commands.
#[derive(Subcommand)]
pub enum RobotCommand {
    /// Prints a URDF's joints, links, colliders, main chain and collision proxies.
    Info {
        /// The URDF file.
        urdf: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Extra folder searched for package:// meshes (repeatable).
        #[arg(long = "package-path")]
        package_path: Vec<PathBuf>,
    },
}

/// Runs a `safehri robot` command.
pub fn robot(cmd: RobotCommand) -> Result<()> {
    match cmd {
        RobotCommand::Info {
            urdf,
            json,
            package_path,
        } => robot_info(&urdf, json, package_path),
    }
}

/// Loads the URDF at `urdf`, also searching `package_paths` (the
/// `--package-path` folders) for `package://` meshes.
pub fn load_robot(urdf: &Path, package_paths: Vec<PathBuf>) -> Result<RobotModel> {
    let options = LoadOptions {
        package_paths,
        ..Default::default()
    };
    load_urdf(urdf, &options).map_err(|e| match e {
        e @ UrdfError::UnknownPackage { .. } => {
            anyhow::anyhow!("{e} (on the command line: --package-path DIR)")
        }
        e => e.into(),
    })
}

/// `safehri robot info`.
fn robot_info(urdf: &Path, json: bool, package_paths: Vec<PathBuf>) -> Result<()> {
    let model = load_robot(urdf, package_paths)?;
    let proxies = compute_proxies(&model);
    let info = RobotInfo::new(&model, &proxies);
    if json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print!("{}", info.to_text());
    }
    Ok(())
}
