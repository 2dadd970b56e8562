//! Mesh loading (STL, OBJ, DAE) as triangle-mesh shapes, with errors that
//! name the URDF, the link and the mesh file.

use std::path::Path;

use nalgebra::Isometry3;
use rapier3d::geometry::{MeshConverter, SharedShape, TriMeshFlags};
use rapier3d::math::Vector;

use super::error::UrdfError;
use crate::robot::pose::to_iso;

/// Whether the file's extension is a supported mesh format.
fn mesh_kind_ok(resolved: &Path) -> Result<(), String> {
    let ext = resolved
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "stl" | "obj" | "dae" => Ok(()),
        other => Err(format!(
            "unsupported mesh format \"{other}\" (supported: .stl, .obj, .dae)"
        )),
    }
}

/// A [`UrdfError::Mesh`].
fn mesh_error(file: &Path, link: &str, uri: &str, resolved: &Path, problem: String) -> UrdfError {
    UrdfError::Mesh {
        file: file.to_path_buf(),
        link: link.to_string(),
        uri: uri.to_string(),
        resolved: resolved.to_path_buf(),
        problem,
    }
}

/// Checks that a (visual) mesh file exists and loads.
pub(super) fn check_mesh_file(
    file: &Path,
    link: &str,
    uri: &str,
    resolved: &Path,
    scale: Option<[f64; 3]>,
) -> Result<(), UrdfError> {
    load_mesh(file, link, uri, resolved, scale).map(|_| ())
}

/// Loads a mesh as triangle-mesh shapes with their pose in the geometry frame.
pub(super) fn load_mesh(
    file: &Path,
    link: &str,
    uri: &str,
    resolved: &Path,
    scale: Option<[f64; 3]>,
) -> Result<Vec<(SharedShape, Isometry3<f64>)>, UrdfError> {
    if !resolved.is_file() {
        return Err(mesh_error(
            file,
            link,
            uri,
            resolved,
            "file not found".into(),
        ));
    }
    mesh_kind_ok(resolved).map_err(|p| mesh_error(file, link, uri, resolved, p))?;
    let s = scale.unwrap_or([1.0, 1.0, 1.0]);
    if !s.iter().all(|v| v.is_finite() && *v != 0.0) {
        return Err(mesh_error(
            file,
            link,
            uri,
            resolved,
            "mesh scale must be finite and non-zero".into(),
        ));
    }
    let scale = Vector::new(s[0] as f32, s[1] as f32, s[2] as f32);
    let converter = MeshConverter::TriMeshWithFlags(TriMeshFlags::empty());
    let loaded = rapier3d_meshloader::load_from_path(resolved, &converter, scale)
        .map_err(|e| mesh_error(file, link, uri, resolved, format!("cannot parse: {e}")))?;
    let mut out = Vec::new();
    for (k, item) in loaded.into_iter().enumerate() {
        let shape = item.map_err(|e| {
            mesh_error(
                file,
                link,
                uri,
                resolved,
                format!("sub-mesh {k} is not a usable triangle mesh: {e}"),
            )
        })?;
        let iso = to_iso(&shape.pose);
        out.push((shape.shape, iso));
    }
    if out.is_empty() {
        return Err(mesh_error(
            file,
            link,
            uri,
            resolved,
            "the file holds no triangles".into(),
        ));
    }
    Ok(out)
}
