//! [`UrdfError`]: what went wrong while loading a URDF, naming the file, the
//! place (link or joint) and the problem, and the helpers that build it.

use std::path::{Path, PathBuf};

/// What went wrong while loading a URDF. Every variant names the file; the
/// ones about a part of the robot name the link or joint too.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The URDF file could not be read.
    #[error("{}: cannot read the URDF: {source}", file.display())]
    Io {
        /// The URDF file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The XML does not parse as a URDF.
    #[error("{}: not a valid URDF (XML or schema error): {problem}", file.display())]
    Parse {
        /// The URDF file.
        file: PathBuf,
        /// What the parser said.
        problem: String,
    },
    /// The link/joint graph is not a single tree, or an element is invalid.
    #[error("{}: {place}: {problem}", file.display())]
    Structure {
        /// The URDF file.
        file: PathBuf,
        /// The link or joint concerned (e.g. `joint "elbow"`).
        place: String,
        /// What is wrong and what is expected.
        problem: String,
    },
    /// A `package://NAME/...` path names a package found on no search path.
    /// The message names the setting to change (the loader's package paths,
    /// `robot.package_paths` in a scenario); a command-line tool can match
    /// this variant to add its own flag hint.
    #[error(
        "{}: link \"{link}\": mesh \"{uri}\": package \"{package}\" not found; searched {}. Add the folder holding the package to the package paths (`robot.package_paths` in a scenario) or to ROS_PACKAGE_PATH",
        file.display(),
        searched_list(searched)
    )]
    UnknownPackage {
        /// The URDF file.
        file: PathBuf,
        /// The link whose geometry uses the mesh.
        link: String,
        /// The mesh path as written in the URDF.
        uri: String,
        /// The package name.
        package: String,
        /// The folders that were searched.
        searched: Vec<PathBuf>,
    },
    /// A mesh file does not exist or cannot be parsed.
    #[error("{}: link \"{link}\": mesh \"{uri}\" ({}): {problem}", file.display(), resolved.display())]
    Mesh {
        /// The URDF file.
        file: PathBuf,
        /// The link whose geometry uses the mesh.
        link: String,
        /// The mesh path as written in the URDF.
        uri: String,
        /// The file it resolved to.
        resolved: PathBuf,
        /// What went wrong.
        problem: String,
    },
}

fn searched_list(dirs: &[PathBuf]) -> String {
    if dirs.is_empty() {
        return "no folder".into();
    }
    dirs.iter()
        .map(|d| d.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A [`UrdfError::Structure`] about `place` in `file`.
pub(super) fn structure(
    file: &Path,
    place: impl Into<String>,
    problem: impl Into<String>,
) -> UrdfError {
    UrdfError::Structure {
        file: file.to_path_buf(),
        place: place.into(),
        problem: problem.into(),
    }
}

/// An error naming `what` at `place` unless every value is finite.
pub(super) fn check_finite(
    file: &Path,
    place: &str,
    what: &str,
    values: &[f64],
) -> Result<(), UrdfError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(structure(
            file,
            place,
            format!("{what} must be finite numbers"),
        ))
    }
}
