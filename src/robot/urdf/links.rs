//! The geometry stage of loading: every mesh path resolved (visual meshes
//! checked, collision meshes loaded), primitive collision shapes built, and
//! each link's mass and centre of mass.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};
use rapier3d::geometry::SharedShape;
use rapier3d_urdf::urdf_rs;

use super::LoadOptions;
use super::error::{UrdfError, check_finite, structure};
use super::joints::pose_to_iso;
use super::mesh::{check_mesh_file, convex_pieces, load_mesh};
use super::model::{ColliderInfo, GeometrySource, LinkInfo};
use super::packages::PackageSearch;

/// Every link's colliders, mass and centre of mass. Rewrites every mesh
/// path in `robot` to the absolute file it resolved to.
pub(super) fn load_links(
    file: &Path,
    robot: &mut urdf_rs::Robot,
    parent_joint: &[Option<usize>],
    options: &LoadOptions,
) -> Result<Vec<LinkInfo>, UrdfError> {
    // Meshes: resolve every path, load collision meshes.
    let urdf_dir = file
        .canonicalize()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."));
    let searcher = PackageSearch::new(&urdf_dir, options);
    let mut links = Vec::with_capacity(robot.links.len());
    for (li, l) in robot.links.iter_mut().enumerate() {
        let place = format!("link \"{}\"", l.name);
        let mut colliders = Vec::new();
        for v in l.visual.iter_mut() {
            if let urdf_rs::Geometry::Mesh { filename, scale } = &mut v.geometry {
                let resolved = searcher.resolve(file, &l.name, filename)?;
                check_mesh_file(file, &l.name, filename, &resolved, scale.map(|s| s.0))?;
                *filename = resolved.to_string_lossy().into_owned();
            }
            if v.material.is_some() {
                // Materials only colour the viewer; nothing to check.
            }
        }
        for c in l.collision.iter_mut() {
            check_finite(
                file,
                &place,
                "<collision><origin>",
                &[c.origin.xyz.0, c.origin.rpy.0].concat(),
            )?;
            let local = pose_to_iso(&c.origin);
            match &mut c.geometry {
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let resolved = searcher.resolve(file, &l.name, filename)?;
                    let shapes = load_mesh(file, &l.name, filename, &resolved, scale.map(|s| s.0))?;
                    for (mesh, pose) in shapes {
                        for shape in convex_pieces(&mesh) {
                            colliders.push(ColliderInfo {
                                shape,
                                local: local * pose,
                                source: GeometrySource::Mesh(resolved.clone()),
                            });
                        }
                    }
                    *filename = resolved.to_string_lossy().into_owned();
                }
                g => {
                    if let Some(c) = primitive_collider(file, &place, g, local)? {
                        colliders.push(c);
                    }
                }
            }
        }
        let inertial = &l.inertial;
        let mass = inertial.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(structure(
                file,
                &place,
                "<inertial><mass> must be a non-negative number",
            ));
        }
        let com = Vector3::from(inertial.origin.xyz.0);
        links.push(LinkInfo {
            name: l.name.clone(),
            parent_joint: parent_joint[li],
            mass,
            com,
            colliders,
            visuals: l.visual.len(),
        });
    }
    Ok(links)
}

/// The collider of a URDF primitive (`None` for an all-zero box).
fn primitive_collider(
    file: &Path,
    place: &str,
    g: &urdf_rs::Geometry,
    local: Isometry3<f64>,
) -> Result<Option<ColliderInfo>, UrdfError> {
    let positive = |what: &str, v: &[f64]| {
        if v.iter().all(|x| x.is_finite() && *x > 0.0) {
            Ok(())
        } else {
            Err(structure(
                file,
                place,
                format!("<{what}> sizes must be positive numbers"),
            ))
        }
    };
    let (shape, extra, name) = match g {
        urdf_rs::Geometry::Box { size } => {
            let [x, y, z] = size.0;
            if x == 0.0 && y == 0.0 && z == 0.0 {
                return Ok(None);
            }
            positive("box", &size.0)?;
            (
                SharedShape::cuboid(x as f32 / 2.0, y as f32 / 2.0, z as f32 / 2.0),
                Isometry3::identity(),
                "box",
            )
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            positive("cylinder", &[*radius, *length])?;
            // parry cylinders are along y; URDF cylinders along z.
            (
                SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
                Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2),
                "cylinder",
            )
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            positive("capsule", &[*radius])?;
            if !(length.is_finite() && *length >= 0.0) {
                return Err(structure(
                    file,
                    place,
                    "<capsule length> must be a non-negative number",
                ));
            }
            (
                SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
                Isometry3::identity(),
                "capsule",
            )
        }
        urdf_rs::Geometry::Sphere { radius } => {
            positive("sphere", &[*radius])?;
            (
                SharedShape::ball(*radius as f32),
                Isometry3::identity(),
                "sphere",
            )
        }
        urdf_rs::Geometry::Mesh { .. } => unreachable!("meshes are handled by the caller"),
    };
    Ok(Some(ColliderInfo {
        shape,
        local: local * extra,
        source: GeometrySource::Primitive(name),
    }))
}
