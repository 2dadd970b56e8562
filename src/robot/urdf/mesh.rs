//! Mesh loading (STL, OBJ, DAE) as triangle-mesh shapes, with errors that
//! name the URDF, the link and the mesh file; collision meshes as the convex
//! hulls of their connected pieces ([`convex_pieces`]).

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

/// A collision mesh as the convex hulls of its connected pieces (triangles
/// sharing a vertex, vertices welded at a micrometre). Contact and distance
/// queries then run GJK on a few hulls instead of on thousands of
/// triangles: with `robots/panda_mesh` (1,000-3,000 triangles a link) as
/// triangle meshes, a demo episode took 1 min 43 s against about 2 s for
/// the primitive arm. A hull contains its piece, so the collider only grows
/// (by the piece's concavities; a convex piece is kept exactly). A mesh
/// with a flat piece, which has no hull, stays a triangle mesh.
pub(super) fn convex_pieces(shape: &SharedShape) -> Vec<SharedShape> {
    let Some(mesh) = shape.as_trimesh() else {
        return vec![shape.clone()];
    };
    let vertices = mesh.vertices();
    // Weld coincident vertices, then join the vertices of each triangle.
    let mut welded = std::collections::HashMap::new();
    let id: Vec<usize> = vertices
        .iter()
        .map(|v| {
            let key = [v.x, v.y, v.z].map(|c| (c as f64 * 1e6).round() as i64);
            let next = welded.len();
            *welded.entry(key).or_insert(next)
        })
        .collect();
    let mut parent: Vec<usize> = (0..welded.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in mesh.indices() {
        let a = root(&mut parent, id[t[0] as usize]);
        for &k in &t[1..] {
            let b = root(&mut parent, id[k as usize]);
            parent[b] = a;
        }
    }
    let mut pieces: std::collections::BTreeMap<usize, Vec<Vector>> = Default::default();
    for (v, &i) in vertices.iter().zip(&id) {
        let r = root(&mut parent, i);
        pieces.entry(r).or_default().push(*v);
    }
    let hulls: Option<Vec<SharedShape>> = pieces
        .values()
        .map(|points| SharedShape::convex_hull(points))
        .collect();
    hulls.unwrap_or_else(|| vec![shape.clone()])
}
