//! The cell's fixed objects as the shield sees them: where an arm point
//! could pin a body part against the table (or any `[[environment]]`
//! object), the contact would be a clamping, judged on the quasi-static
//! limits.

use nalgebra::Point3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::query;
use rapier3d::parry::shape::Capsule as ParryCapsule;

use crate::sim::World;

/// The colliders of every fixed object, placed in the world.
#[derive(Clone, Default)]
pub struct FixedGeometry {
    shapes: Vec<(Pose, SharedShape)>,
}

impl std::fmt::Debug for FixedGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FixedGeometry({} colliders)", self.shapes.len())
    }
}

fn vec(p: &Point3<f64>) -> Vector {
    Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

impl FixedGeometry {
    /// The fixed objects of `world` (they never move, so this is read once).
    pub fn of_world(world: &World) -> Self {
        FixedGeometry {
            shapes: world
                .env()
                .iter()
                .flat_map(|o| &o.colliders)
                .map(|c| {
                    let (pose, shape) = world.collider(c.handle);
                    (pose, shape.clone())
                })
                .collect(),
        }
    }

    /// No fixed objects.
    pub fn none() -> Self {
        FixedGeometry::default()
    }

    /// The smallest distance from the capsule `(a, b, radius)` to a fixed
    /// object (infinite with none): a body part thinner than this cannot be
    /// pinned between them. The check computes it once per arm capsule and
    /// compares it with every body segment's thickness.
    pub fn clearance(&self, a: &Point3<f64>, b: &Point3<f64>, radius: f64) -> f64 {
        if self.shapes.is_empty() {
            return f64::INFINITY;
        }
        let capsule = ParryCapsule::new(vec(a), vec(b), radius as f32);
        self.shapes
            .iter()
            .filter_map(|(pose, shape)| {
                query::distance(&Pose::IDENTITY, &capsule, pose, shape.as_ref()).ok()
            })
            .fold(f64::INFINITY, |m, d| m.min(d.distance as f64))
    }
}
