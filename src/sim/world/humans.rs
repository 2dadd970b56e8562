//! The humans in the world: a kinematic capsule body per segment, placed
//! from the replay every step (a capsule's shape is rebuilt when its length
//! changes).

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::dynamics::{RigidBodyBuilder, RigidBodyHandle};
use rapier3d::geometry::{ColliderBuilder, ColliderHandle, InteractionGroups, SharedShape};
use rapier3d::pipeline::PhysicsWorld;

use super::{Owner, World};
use crate::motion::body::{Capsule, SEGMENTS};
use crate::robot::pose::to_pose;
use crate::sim::human::HumanReplay;

/// One human's bodies, colliders and current capsules.
pub(super) struct HumanBodies {
    replay: HumanReplay,
    bodies: Vec<RigidBodyHandle>,
    colliders: Vec<ColliderHandle>,
    half_lengths: Vec<f64>,
    capsules: [Capsule; 15],
}

/// Pose (capsule axis along y, as parry's `capsule_y`) and half length of
/// a capsule.
fn capsule_pose(c: &Capsule) -> (Isometry3<f64>, f64) {
    let mid = nalgebra::center(&c.a, &c.b);
    let d = c.b - c.a;
    let len = d.norm();
    let rot = if len > 1e-9 {
        UnitQuaternion::rotation_between(&Vector3::y(), &(d / len)).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        })
    } else {
        UnitQuaternion::identity()
    };
    (
        Isometry3::from_parts(Translation3::from(mid.coords), rot),
        len / 2.0,
    )
}

/// Adds every human's segment bodies at the replay's time 0: solid
/// colliders, or sensors when `solid` is false.
pub(super) fn add_humans(
    phys: &mut PhysicsWorld,
    owners: &mut HashMap<ColliderHandle, Owner>,
    humans: Vec<HumanReplay>,
    human_groups: InteractionGroups,
    solid: bool,
) -> Vec<HumanBodies> {
    let mut human_bodies = Vec::new();
    for (hi, replay) in humans.into_iter().enumerate() {
        let caps = replay.capsules_at(0.0);
        let mut bodies = Vec::new();
        let mut cols = Vec::new();
        let mut halves = Vec::new();
        for (si, c) in caps.iter().enumerate() {
            let (pose, half) = capsule_pose(c);
            let body = phys.bodies.insert(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(to_pose(&pose))
                    .build(),
            );
            let col = ColliderBuilder::capsule_y(half as f32, c.radius as f32)
                .sensor(!solid)
                .collision_groups(human_groups)
                .build();
            let handle = phys
                .colliders
                .insert_with_parent(col, body, &mut phys.bodies);
            owners.insert(handle, Owner::Human(hi, si));
            bodies.push(body);
            cols.push(handle);
            halves.push(half);
        }
        human_bodies.push(HumanBodies {
            replay,
            bodies,
            colliders: cols,
            half_lengths: halves,
            capsules: caps,
        });
    }
    human_bodies
}

impl World {
    /// Moves every human to its replay's capsules at time `t`.
    pub(super) fn update_humans(&mut self, t: f64) {
        for h in &mut self.humans {
            h.capsules = h.replay.capsules_at(t);
            for (si, c) in h.capsules.iter().enumerate() {
                let (pose, half) = capsule_pose(c);
                if (half - h.half_lengths[si]).abs() > 5e-4 {
                    h.half_lengths[si] = half;
                    if let Some(col) = self.phys.colliders.get_mut(h.colliders[si]) {
                        col.set_shape(SharedShape::capsule_y(half as f32, c.radius as f32));
                    }
                }
                self.phys.bodies[h.bodies[si]].set_next_kinematic_position(to_pose(&pose));
            }
        }
    }

    /// Number of humans.
    pub fn human_count(&self) -> usize {
        self.humans.len()
    }

    /// The capsules of human `i` at the current time.
    pub fn human_capsules(&self, i: usize) -> &[Capsule; 15] {
        &self.humans[i].capsules
    }

    /// The replay of human `i`.
    pub fn human_replay(&self, i: usize) -> &HumanReplay {
        &self.humans[i].replay
    }

    /// Names of the human segments, in capsule order.
    pub fn segment_names() -> [&'static str; 15] {
        std::array::from_fn(|k| SEGMENTS[k].name)
    }
}
