//! Resolution of `package://` and relative mesh paths: the loader's package
//! paths, `ROS_PACKAGE_PATH`, and the URDF's folder and its parents.

use std::path::{Path, PathBuf};

use super::LoadOptions;
use super::error::UrdfError;

/// Resolves `package://` and relative mesh paths.
pub(super) struct PackageSearch {
    urdf_dir: PathBuf,
    roots: Vec<PathBuf>,
}

impl PackageSearch {
    /// The search roots for a URDF in `urdf_dir`.
    pub(super) fn new(urdf_dir: &Path, options: &LoadOptions) -> Self {
        let mut roots: Vec<PathBuf> = options.package_paths.clone();
        if options.use_ros_package_path
            && let Some(v) = std::env::var_os("ROS_PACKAGE_PATH")
        {
            roots.extend(std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()));
        }
        // The URDF's folder and its parents.
        let mut d = Some(urdf_dir.to_path_buf());
        while let Some(dir) = d {
            roots.push(dir.clone());
            d = dir.parent().map(Path::to_path_buf);
        }
        PackageSearch {
            urdf_dir: urdf_dir.to_path_buf(),
            roots,
        }
    }

    /// The folder of package `name`, if a search root is that package or
    /// holds it (directly, or one level down as in a colcon/catkin `src`).
    fn package_dir(&self, name: &str) -> Option<PathBuf> {
        for root in &self.roots {
            if root.file_name().and_then(|n| n.to_str()) == Some(name)
                || package_xml_name(root).as_deref() == Some(name)
            {
                return Some(root.clone());
            }
            let direct = root.join(name);
            if direct.is_dir() {
                return Some(direct);
            }
        }
        // One level deeper (e.g. ROS_PACKAGE_PATH=ws/src holding repo/pkg).
        for root in &self.roots {
            let Ok(entries) = std::fs::read_dir(root) else {
                continue;
            };
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() && package_xml_name(&p).as_deref() == Some(name) {
                    return Some(p);
                }
            }
        }
        None
    }

    /// The absolute path of mesh `uri` of `link`.
    pub(super) fn resolve(&self, file: &Path, link: &str, uri: &str) -> Result<PathBuf, UrdfError> {
        if let Some(rest) = uri.strip_prefix("package://") {
            let (package, sub) = rest.split_once('/').unwrap_or((rest, ""));
            let dir = self
                .package_dir(package)
                .ok_or_else(|| UrdfError::UnknownPackage {
                    file: file.to_path_buf(),
                    link: link.to_string(),
                    uri: uri.to_string(),
                    package: package.to_string(),
                    searched: self.roots.clone(),
                })?;
            let joined = dir.join(sub);
            return Ok(joined.canonicalize().unwrap_or(joined));
        }
        let path = uri.strip_prefix("file://").unwrap_or(uri);
        let p = Path::new(path);
        let joined = if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.urdf_dir.join(p)
        };
        // `..` and symlinks resolved where the file exists; a missing file
        // keeps the joined path for the error message.
        Ok(joined.canonicalize().unwrap_or(joined))
    }
}

/// The `<name>` in `dir/package.xml`, if there is one.
fn package_xml_name(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("package.xml")).ok()?;
    let start = text.find("<name>")? + "<name>".len();
    let end = text[start..].find("</name>")? + start;
    Some(text[start..end].trim().to_string())
}
