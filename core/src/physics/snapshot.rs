//! [`WorldSnapshot`]: a rapier world's simulation state, copied once and
//! restored in place, so a reset forgets every cache a step leaves behind.

use rapier3d::prelude::*;

/// The parts of a [`PhysicsWorld`] that carry state from one step to the
/// next: bodies, colliders, joints, islands, the broad phase's BVH (whose
/// incremental re-optimisation reorders collider pairs) and the narrow
/// phase's contact graph (whose pair order sets the solver's order). Moving
/// the joints back is not enough after an episode with contacts: the next
/// episode would differ from a fresh world's in the last bits of f32
/// (regression test `in_place_reset_after_a_contact_episode_is_a_new_environment`).
///
/// Gravity and the integration parameters are configuration, not state, and
/// are left as they are; the two pipelines are workspaces and restart empty.
#[derive(Clone)]
pub struct WorldSnapshot {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    islands: IslandManager,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    ccd_solver: CCDSolver,
}

impl WorldSnapshot {
    /// Copies the state of `world`.
    pub fn take(world: &PhysicsWorld) -> Self {
        Self {
            bodies: world.bodies.clone(),
            colliders: world.colliders.clone(),
            impulse_joints: world.impulse_joints.clone(),
            multibody_joints: world.multibody_joints.clone(),
            soft_bodies: world.soft_bodies.clone(),
            islands: world.islands.clone(),
            broad_phase: world.broad_phase.clone(),
            narrow_phase: world.narrow_phase.clone(),
            ccd_solver: world.ccd_solver.clone(),
        }
    }

    /// Puts `world` back in the state of the snapshot. Handles stay valid:
    /// the arenas are copied with their indices and generations. Allocates
    /// (a reset, not a control cycle).
    pub fn restore(&self, world: &mut PhysicsWorld) {
        world.bodies.clone_from(&self.bodies);
        world.colliders.clone_from(&self.colliders);
        world.impulse_joints.clone_from(&self.impulse_joints);
        world.multibody_joints.clone_from(&self.multibody_joints);
        world.soft_bodies.clone_from(&self.soft_bodies);
        world.islands.clone_from(&self.islands);
        world.broad_phase.clone_from(&self.broad_phase);
        world.narrow_phase.clone_from(&self.narrow_phase);
        world.ccd_solver.clone_from(&self.ccd_solver);
        world.physics_pipeline = PhysicsPipeline::new();
        world.collision_pipeline = CollisionPipeline::new();
    }
}
