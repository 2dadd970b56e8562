//! Colliders and collision groups: the arm's colliders on its link bodies,
//! the static objects (fixed bodies at their neutral pose), and which pairs
//! Rapier computes (see the module docs of [`super`]).

use std::collections::HashMap;

use nalgebra::Isometry3;
use rapier3d::dynamics::{RigidBodyBuilder, RigidBodyHandle};
use rapier3d::geometry::{
    ColliderBuilder, ColliderHandle, Group, InteractionGroups, InteractionTestMode, SharedShape,
};
use rapier3d::math::Pose;
use rapier3d::pipeline::PhysicsWorld;

use super::{EnvObject, Owner, PartCollider, World};
use crate::robot::Kinematics;
use crate::robot::pose::to_pose;
use crate::robot::urdf::RobotModel;

const ARM_GROUP: Group = Group::GROUP_1;
const ENV_GROUP: Group = Group::GROUP_2;
const HUMAN_GROUP: Group = Group::GROUP_3;

/// Collision groups of the arm, the environment and the humans (see the
/// module docs for which pairs Rapier computes).
pub(super) fn collision_groups(solid_humans: bool) -> [InteractionGroups; 3] {
    let groups = |member, filter| InteractionGroups::new(member, filter, InteractionTestMode::And);
    let human_filter = if solid_humans { ARM_GROUP } else { Group::NONE };
    let arm_filter = if solid_humans {
        ENV_GROUP | HUMAN_GROUP
    } else {
        ENV_GROUP
    };
    [
        groups(ARM_GROUP, arm_filter),
        groups(ENV_GROUP, ARM_GROUP),
        groups(HUMAN_GROUP, human_filter),
    ]
}

/// Adds the colliders of every arm link that has a body (massless: the
/// link's mass comes from the URDF's inertials).
pub(super) fn add_arm_colliders(
    phys: &mut PhysicsWorld,
    owners: &mut HashMap<ColliderHandle, Owner>,
    model: &RobotModel,
    link_bodies: &[Option<RigidBodyHandle>],
    arm_groups: InteractionGroups,
) -> Vec<PartCollider> {
    let mut arm_colliders = Vec::new();
    for (li, link) in model.links.iter().enumerate() {
        let Some(body) = link_bodies[li] else {
            continue;
        };
        for (ci, c) in link.colliders.iter().enumerate() {
            let col = ColliderBuilder::new(c.shape.clone())
                .position(to_pose(&c.local))
                .density(0.0)
                .collision_groups(arm_groups)
                .build();
            let handle = phys
                .colliders
                .insert_with_parent(col, body, &mut phys.bodies);
            owners.insert(handle, Owner::Arm(li, ci));
            arm_colliders.push(PartCollider {
                link: li,
                index: ci,
                handle,
            });
        }
    }
    arm_colliders
}

/// Adds every static object: a fixed body per link with colliders, at the
/// object's neutral configuration.
pub(super) fn add_env_objects(
    phys: &mut PhysicsWorld,
    owners: &mut HashMap<ColliderHandle, Owner>,
    env: Vec<(RobotModel, Isometry3<f64>)>,
    env_groups: InteractionGroups,
) -> Vec<EnvObject> {
    let mut env_objects = Vec::new();
    for (oi, (m, pose)) in env.into_iter().enumerate() {
        let k = Kinematics::new(&m, pose);
        let poses = k.forward(&m.neutral()).links;
        let mut cols = Vec::new();
        for (li, link) in m.links.iter().enumerate() {
            if link.colliders.is_empty() {
                continue;
            }
            let body = phys
                .bodies
                .insert(RigidBodyBuilder::fixed().pose(to_pose(&poses[li])).build());
            for (ci, c) in link.colliders.iter().enumerate() {
                let col = ColliderBuilder::new(c.shape.clone())
                    .position(to_pose(&c.local))
                    .collision_groups(env_groups)
                    .build();
                let handle = phys
                    .colliders
                    .insert_with_parent(col, body, &mut phys.bodies);
                owners.insert(handle, Owner::Env(oi, li));
                cols.push(PartCollider {
                    link: li,
                    index: ci,
                    handle,
                });
            }
        }
        env_objects.push(EnvObject {
            model: m,
            pose,
            colliders: cols,
            link_poses: poses,
        });
    }
    env_objects
}

impl World {
    /// The arm's colliders.
    pub fn arm_colliders(&self) -> &[PartCollider] {
        &self.arm_colliders
    }

    /// The static objects.
    pub fn env(&self) -> &[EnvObject] {
        &self.env
    }

    /// World pose and shape of a collider.
    pub fn collider(&self, h: ColliderHandle) -> (Pose, &SharedShape) {
        let c = &self.phys.colliders[h];
        (*c.position(), c.shared_shape())
    }

    /// What a collider belongs to.
    pub fn owner(&self, h: ColliderHandle) -> Option<Owner> {
        self.collider_owner.get(&h).copied()
    }
}
