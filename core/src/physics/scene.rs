//! [`PandaScene`]: the world holding the arm, the cabinet and its drawer, and
//! the per-substep application of the joint drivers' [`Actuation`]s.

use nalgebra::{Isometry3, Point3, SVector, Vector3};
use rapier3d::prelude::*;

use super::builder::{build_urdf, BuildOptions, CollisionClass, LinkBody};
use super::collision::{self, FLOOR_GROUP};
use super::convert::{from_pose, from_vec, to_vec};
use super::snapshot::WorldSnapshot;
use crate::config::TaskConfig;
use crate::driver::{Actuation, JointLimits};
use crate::error::{CoreError, Result};
use crate::kinematics::ArmKinematics;
use crate::urdf;

/// Actuated joints of the Panda: 7 arm joints, then the 2 fingers.
pub const NUM_JOINTS: usize = 9;

const ARM_GROUP: Group = Group::GROUP_1;
const CABINET_GROUP: Group = Group::GROUP_2;
const DRAWER_GROUP: Group = Group::GROUP_3;

/// rapier's contact impulse acts on the first collider against the manifold
/// normal (the normal points from the first collider to the second).
const CONTACT_FORCE_SIGN: f32 = -1.0;

/// One moving joint of the scene.
#[derive(Clone, Copy, Debug)]
struct JointSlot {
    handle: MultibodyJointHandle,
    /// Index of its link in the multibody.
    link_id: usize,
    /// Index of its degree of freedom in the multibody's generalized coordinates.
    dof: usize,
    revolute: bool,
    limits: JointLimits,
}

impl JointSlot {
    fn axis(&self) -> JointAxis {
        if self.revolute {
            JointAxis::AngX
        } else {
            JointAxis::LinX
        }
    }
}

/// The measured state of the scene's joints.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneState {
    /// Joint positions: 7 arm (rad), 2 fingers (m).
    pub position: [f64; NUM_JOINTS],
    /// Joint velocities: rad/s, m/s.
    pub velocity: [f64; NUM_JOINTS],
    /// Drive efforts of the last substep: N·m, N.
    pub effort: [f64; NUM_JOINTS],
    /// Drawer opening in m (0 = closed).
    pub drawer_position: f64,
    /// Drawer speed in m/s (positive = opening).
    pub drawer_velocity: f64,
}

/// What the hand touches, from the solver's contact impulses of the last
/// physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// The left finger's pad touches the handle bar (a contact within
    /// `robot.grasp_contact_distance_m`) with at least `robot.grasp_min_pad_force_n`.
    pub left_on_handle: bool,
    /// The right finger's pad touches the handle bar likewise.
    pub right_on_handle: bool,
    /// Normal force of the left pad's touching contacts with the bar, N.
    pub left_pad_force_n: f64,
    /// Normal force of the right pad's touching contacts with the bar, N.
    pub right_pad_force_n: f64,
    /// Net force of the world (not the arm itself) on the hand and fingers, N, world frame.
    pub hand_force_n: [f64; 3],
}

/// Two robot links allowed to collide (`scene.self_collision`) that lie
/// close together.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfContact {
    /// One link's URDF name.
    pub link1: String,
    /// The other link's URDF name.
    pub link2: String,
    /// Distance between their colliders, m (negative: penetration depth).
    pub distance: f64,
}

/// The arm, the cabinet and the drawer in one rapier world.
pub struct PandaScene {
    world: PhysicsWorld,
    /// The world as built (arm at the default pose): every reset starts from it.
    pristine: WorldSnapshot,
    joints: [JointSlot; NUM_JOINTS],
    drawer: JointSlot,
    hand: LinkBody,
    tcp: LinkBody,
    /// Every robot collider with its URDF link's name, in handle order.
    link_colliders: Vec<(ColliderHandle, String)>,
    floor_collider: ColliderHandle,
    left_finger: LinkBody,
    right_finger: LinkBody,
    drawer_link: LinkBody,
    left_colliders: Vec<ColliderHandle>,
    right_colliders: Vec<ColliderHandle>,
    handle_colliders: Vec<ColliderHandle>,
    /// The hand's and the fingers' colliders (external force on the hand).
    hand_colliders: Vec<ColliderHandle>,
    /// Every collider of the arm, sorted (to tell self-contact from the world).
    arm_colliders: Vec<ColliderHandle>,
    grasp_contact_distance: f64,
    grasp_min_pad_force: f64,
    kinematics: ArmKinematics,
    gravity_base: Vector3<f64>,
    brake_stiffness: f64,
    brake_damping: f64,
    brake_effort_factor: f64,
    effort: [f64; NUM_JOINTS],
    non_finite: bool,
}

fn slot_of(
    world: &PhysicsWorld,
    handle: MultibodyJointHandle,
    revolute: bool,
    limits: JointLimits,
) -> JointSlot {
    let (mb, link_id) = world
        .multibody_joints
        .get(handle)
        .expect("joint just inserted");
    let dof = (0..link_id)
        .map(|id| mb.link(id).map_or(0, |l| l.joint.ndofs()))
        .sum();
    JointSlot {
        handle,
        link_id,
        dof,
        revolute,
        limits,
    }
}

impl PandaScene {
    /// Builds the scene of `cfg`: both URDFs, the drives' armature, the
    /// drawer's spring, damping and friction.
    pub fn new(cfg: &TaskConfig) -> Result<Self> {
        let robot_path = cfg.robot_urdf_path();
        let cabinet_path = cfg.cabinet_urdf_path();
        let mut robot_urdf = urdf::load(&robot_path)?;
        let cabinet_urdf = urdf::load(&cabinet_path)?;
        // A perturbed world (crate::perturb): the drives' model and the
        // physics may carry other masses than the URDF's.
        let changes = cfg.world_changes;
        let kinematics = if changes.model_mass == 1.0 {
            ArmKinematics::from_urdf(&robot_urdf, &cfg.robot.base_link, &cfg.robot.tcp_link)?
        } else {
            let mut model = robot_urdf.clone();
            scale_masses(&mut model, changes.model_mass);
            ArmKinematics::from_urdf(&model, &cfg.robot.base_link, &cfg.robot.tcp_link)?
        };
        if changes.link_mass != 1.0 {
            scale_masses(&mut robot_urdf, changes.link_mass);
        }

        let mut world = PhysicsWorld::new();
        let s = &cfg.scene;
        world.gravity = to_vec(&Vector3::from(s.gravity));
        world.integration_parameters.dt = cfg.timing.physics_dt_s as f32;
        world.integration_parameters.num_solver_iterations = s.solver_iterations.max(1);
        world.integration_parameters.num_internal_pgs_iterations = s.solver_pgs_iterations.max(1);
        world.integration_parameters.multibody_dynamics_update =
            s.multibody_dynamics_update.to_rapier();
        // Contact warm start (rapier's default) on: without it friction is
        // rebuilt from zero every step and a 40 N pinch creeps along the bar
        // under a 6 N pull. Resets stay exact because they restore the
        // contact graph, warm-start impulses included, from the snapshot.
        world.integration_parameters.warmstart_coefficient = 1.0;
        world.integration_parameters.warmstart_joints = false;
        // rapier 0.36 recycles a pair's contacts while it moved less than
        // 5 cm, keeping their distances from the last full update: a pad
        // that closed on the bar would still read as apart. Off, so every
        // step's contacts are this step's geometry.
        world.integration_parameters.contact_recycling = false;
        world.integration_parameters.normalized_prediction_distance =
            (s.contact_prediction_m / f64::from(world.integration_parameters.length_unit)) as f32;
        world.integration_parameters.normalized_allowed_linear_error =
            (s.contact_allowed_penetration_m / f64::from(world.integration_parameters.length_unit))
                as f32;

        let base = s.robot_base.isometry();
        let arm_opts = BuildOptions {
            class: CollisionClass {
                memberships: ARM_GROUP,
                filter: CABINET_GROUP | DRAWER_GROUP | FLOOR_GROUP,
            },
            friction: s.friction as f32,
            restitution: s.restitution as f32,
        };
        let arm = build_urdf(&mut world, &robot_urdf, &base, &arm_opts, &robot_path)?;
        // Self-collision: each link also carries its class bit and collides
        // with its partner classes (the multibody's own joints already keep
        // adjacent links apart).
        let self_groups =
            collision::self_collision_groups(&robot_urdf, &s.self_collision, &robot_path)?;
        let mut link_colliders: Vec<(ColliderHandle, String)> = arm
            .link_colliders
            .iter()
            .flat_map(|(name, hs)| hs.iter().map(move |&h| (h, name.clone())))
            .collect();
        link_colliders.sort_by_key(|(h, _)| h.into_raw_parts());
        for (h, name) in &link_colliders {
            if let Some(g) = self_groups.get(name) {
                world.colliders[*h].set_collision_groups(InteractionGroups::new(
                    ARM_GROUP | g.own,
                    arm_opts.class.filter | g.partners,
                    InteractionTestMode::And,
                ));
            }
        }
        let floor_collider = collision::insert_floor(
            &mut world,
            &s.floor,
            InteractionGroups::new(FLOOR_GROUP, ARM_GROUP, InteractionTestMode::And),
            arm_opts.friction,
            arm_opts.restitution,
        );
        let cabinet_opts = BuildOptions {
            class: CollisionClass {
                memberships: CABINET_GROUP,
                filter: ARM_GROUP,
            },
            ..arm_opts
        };
        let cabinet = build_urdf(
            &mut world,
            &cabinet_urdf,
            &s.cabinet_base.isometry(),
            &cabinet_opts,
            &cabinet_path,
        )?;
        // The drawer's own colliders: a separate group, so they never touch the carcass.
        let drawer_lb = cabinet.link(&cfg.drawer.link, &cabinet_path)?;
        for (_, c) in world.colliders.iter_mut() {
            if c.parent() == Some(drawer_lb.body) {
                c.set_collision_groups(InteractionGroups::new(
                    DRAWER_GROUP,
                    ARM_GROUP,
                    InteractionTestMode::And,
                ));
            }
        }

        // Until its first forward kinematics a fixed-root multibody counts its
        // root as 6 free dofs; settle that before reading dof indices.
        for j in arm.joints.iter().chain(&cabinet.joints) {
            let (mb, _) = world.multibody_joints.get_mut(j.handle).expect("joint");
            mb.forward_kinematics(&world.bodies, true);
        }

        let names = cfg.joint_names();
        let mut joints = Vec::with_capacity(NUM_JOINTS);
        for (i, name) in names.iter().enumerate() {
            let j = arm.joint(name, &robot_path)?;
            let (effort_cfg, speed_cfg) = if i < 7 {
                (cfg.actuators.arm.effort[i], None)
            } else {
                (
                    cfg.actuators.fingers.effort,
                    cfg.actuators.fingers.max_speed,
                )
            };
            let limits = JointLimits {
                lower: j.limit.lower,
                upper: j.limit.upper,
                max_velocity: speed_cfg.map_or(j.limit.velocity, |v| j.limit.velocity.min(v)),
                max_effort: j.limit.effort.min(effort_cfg),
            };
            joints.push(slot_of(&world, j.handle, j.revolute, limits));
        }
        let joints: [JointSlot; NUM_JOINTS] = joints.try_into().expect("nine joints");

        let dj = cabinet.joint(&cfg.drawer.joint, &cabinet_path)?;
        let drawer = slot_of(
            &world,
            dj.handle,
            dj.revolute,
            JointLimits {
                lower: dj.limit.lower,
                upper: dj.limit.upper,
                max_velocity: dj.limit.velocity,
                max_effort: dj.limit.effort,
            },
        );
        let (runner_damping, runner_friction) = (
            dj.dynamics.0 * changes.drawer_damping,
            dj.dynamics.1 * changes.drawer_friction,
        );

        // Drive armature, no artificial joint damping on the arm (the PD damps it).
        {
            let (mb, _) = world
                .multibody_joints
                .get_mut(joints[0].handle)
                .expect("arm");
            for (i, slot) in joints.iter().enumerate() {
                mb.armature_mut()[slot.dof] = if i < 7 {
                    cfg.actuators.arm_armature
                } else {
                    cfg.actuators.finger_armature
                } as f32;
                mb.damping_mut()[slot.dof] = 0.0;
            }
        }
        {
            let (mb, link_id) = world
                .multibody_joints
                .get_mut(drawer.handle)
                .expect("drawer");
            mb.damping_mut()[drawer.dof] = (runner_damping + cfg.drawer.closing_damping) as f32;
            mb.frictions_mut()[drawer.dof] = runner_friction as f32;
            if let Some(link) = mb.link_mut(link_id) {
                link.joint
                    .set_spring(0, cfg.drawer.closing_stiffness as f32, 0.0);
            }
        }
        for slot in joints.iter().chain(std::iter::once(&drawer)) {
            let (mb, _) = world.multibody_joints.get_mut(slot.handle).expect("joint");
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }

        let colliders = |lb: &super::builder::BuiltRobot, name: &str, path: &std::path::Path| {
            lb.link_colliders
                .get(name)
                .cloned()
                .ok_or_else(|| CoreError::Urdf {
                    path: path.to_path_buf(),
                    message: format!("link {name:?} has no collision geometry"),
                })
        };
        let r = &cfg.robot;
        let gravity_base = base.rotation.inverse() * Vector3::from(s.gravity);
        let left_colliders = colliders(&arm, &r.left_finger_link, &robot_path)?;
        let right_colliders = colliders(&arm, &r.right_finger_link, &robot_path)?;
        let mut hand_colliders = arm
            .link_colliders
            .get(&r.hand_link)
            .cloned()
            .unwrap_or_default();
        hand_colliders.extend(&left_colliders);
        hand_colliders.extend(&right_colliders);
        let mut arm_colliders: Vec<ColliderHandle> =
            arm.link_colliders.values().flatten().copied().collect();
        arm_colliders.sort_unstable_by_key(|h| h.into_raw_parts());
        let mut scene = Self {
            left_colliders,
            right_colliders,
            hand_colliders,
            arm_colliders,
            grasp_contact_distance: r.grasp_contact_distance_m,
            grasp_min_pad_force: r.grasp_min_pad_force_n,
            handle_colliders: colliders(&cabinet, &cfg.drawer.handle_link, &cabinet_path)?,
            hand: arm.link(&r.hand_link, &robot_path)?,
            tcp: arm.link(&r.tcp_link, &robot_path)?,
            left_finger: arm.link(&r.left_finger_link, &robot_path)?,
            right_finger: arm.link(&r.right_finger_link, &robot_path)?,
            drawer_link: drawer_lb,
            link_colliders,
            floor_collider,
            pristine: WorldSnapshot::take(&world),
            world,
            joints,
            drawer,
            kinematics,
            gravity_base,
            brake_stiffness: cfg.actuators.brake_stiffness,
            brake_damping: cfg.actuators.brake_damping,
            brake_effort_factor: cfg.actuators.brake_effort_factor,
            effort: [0.0; NUM_JOINTS],
            non_finite: false,
        };
        scene.reset(&r.default_pose, 0.0);
        Ok(scene)
    }

    /// The joints' limits (URDF position and speed; effort = the lower of URDF and actuator).
    pub fn joint_limits(&self) -> [JointLimits; NUM_JOINTS] {
        self.joints.map(|s| s.limits)
    }

    /// The arm's kinematic model (from the same URDF).
    pub fn kinematics(&self) -> &ArmKinematics {
        &self.kinematics
    }

    /// Teleports the arm to `q` (7 rad + 2 m) and the drawer to `drawer` (m),
    /// all at rest, in the world as it was built: the state rapier keeps
    /// between steps (contact graph, BVH, islands) is restored from a
    /// snapshot, so what follows equals a new scene's run bit for bit. In
    /// place: no URDF parsing, no world rebuild.
    pub fn reset(&mut self, q: &[f64; NUM_JOINTS], drawer: f64) {
        self.pristine.restore(&mut self.world);
        let targets = q
            .iter()
            .copied()
            .zip(self.joints.iter())
            .chain(std::iter::once((drawer, &self.drawer)));
        for (value, slot) in targets {
            let (mb, link_id) = self
                .world
                .multibody_joints
                .get_mut(slot.handle)
                .expect("joint");
            let value = value.clamp(slot.limits.lower, slot.limits.upper);
            if let Some(link) = mb.link_mut(link_id) {
                // Displacements are added in f32: a second pass makes the
                // coordinate exactly `value` whatever it was before, so a
                // reset does not depend on the previous episode.
                let target = value as f32;
                for _ in 0..2 {
                    let current = coordinate(&link.joint, slot.revolute) as f32;
                    link.joint.apply_displacement(&[target - current]);
                }
            }
        }
        for handle in [self.joints[0].handle, self.drawer.handle] {
            let (mb, _) = self
                .world
                .multibody_joints
                .get_mut(handle)
                .expect("multibody");
            mb.generalized_velocity_mut().fill(0.0);
            mb.forward_kinematics(&self.world.bodies, false);
            mb.update_rigid_bodies(&mut self.world.bodies, false);
        }
        for (_, body) in self.world.bodies.iter_mut() {
            body.set_linvel(Vector::ZERO, false);
            body.set_angvel(AngVector::ZERO, false);
        }
        self.effort = [0.0; NUM_JOINTS];
        self.non_finite = false;
    }

    /// Advances the world by one physics step (`timing.physics_dt_s`) with
    /// each joint driven as its driver asked. Nothing writes the state after
    /// the step: the joints move as the dynamics, the drives' effort limits
    /// and the contacts let them (the limits are checked by
    /// [`crate::motion::MotionMonitor`] from what moved).
    pub fn substep(&mut self, actuation: &[Actuation; NUM_JOINTS]) {
        self.substep_tracking(actuation, &[0.0; NUM_JOINTS], &[0.0; NUM_JOINTS]);
    }

    /// [`PandaScene::substep`] with a velocity feed-forward for each joint's
    /// drive (rad/s or m/s): the drive's damping acts on the error to
    /// `velocity` instead of on the speed, as a joint controller tracking a
    /// commanded trajectory does; and `acceleration` (rad/s², arm joints)
    /// as an inertial feed-forward torque M(q)·q̈ from the arm's model, as the
    /// Franka's joint controller adds its model's. Ignored for a brake or a
    /// limp joint.
    pub fn substep_tracking(
        &mut self,
        actuation: &[Actuation; NUM_JOINTS],
        velocity: &[f64; NUM_JOINTS],
        acceleration: &[f64; NUM_JOINTS],
    ) {
        let state = self.state();
        let mut q_arm = SVector::<f64, 7>::zeros();
        q_arm.copy_from_slice(&state.position[..7]);
        let tau_g = self
            .kinematics
            .gravity_compensation(&q_arm, &self.gravity_base);
        let tau_inertia = if acceleration[..7].iter().any(|&a| a != 0.0) {
            let mut a_arm = SVector::<f64, 7>::zeros();
            a_arm.copy_from_slice(&acceleration[..7]);
            self.kinematics.mass_matrix(&q_arm) * a_arm
        } else {
            SVector::<f64, 7>::zeros()
        };

        let (mb, _) = self
            .world
            .multibody_joints
            .get_mut(self.joints[0].handle)
            .expect("arm");
        for (i, (slot, act)) in self.joints.iter().zip(actuation).enumerate() {
            let (q, v) = (state.position[i], state.velocity[i]);
            let (g, inertial) = if i < 7 {
                (tau_g[i], tau_inertia[i])
            } else {
                (0.0, 0.0)
            };
            let mut target_velocity = 0.0;
            let (target, k, d, max, effort) = match *act {
                Actuation::Drive {
                    target,
                    gains,
                    max_effort,
                    gravity_compensation,
                } => {
                    let ff = if gravity_compensation { g } else { 0.0 } + inertial;
                    let k = gains.stiffness;
                    // A force-based PD drive adds the feed-forward torque as a target offset.
                    let t = if k > 0.0 { target + ff / k } else { target };
                    target_velocity = velocity[i];
                    let effort = (k * (target - q) + gains.damping * (target_velocity - v) + ff)
                        .clamp(-max_effort, max_effort);
                    (t, k, gains.damping, max_effort, effort)
                }
                Actuation::Brake { position } => {
                    let max = self.brake_effort_factor * slot.limits.max_effort;
                    let effort = (self.brake_stiffness * (position - q) - self.brake_damping * v)
                        .clamp(-max, max);
                    (
                        position,
                        self.brake_stiffness,
                        self.brake_damping,
                        max,
                        effort,
                    )
                }
                Actuation::Limp => (q, 0.0, 0.0, 0.0, 0.0),
            };
            self.effort[i] = effort;
            if let Some(link) = mb.link_mut(slot.link_id) {
                let axis = slot.axis();
                link.joint
                    .data
                    .set_motor(
                        axis,
                        target as f32,
                        target_velocity as f32,
                        k as f32,
                        d as f32,
                    )
                    .set_motor_max_force(axis, max as f32);
            }
        }

        self.world.step();

        let (mb, _) = self
            .world
            .multibody_joints
            .get(self.joints[0].handle)
            .expect("arm");
        if !mb.generalized_velocity().iter().all(|x| x.is_finite()) {
            self.non_finite = true;
        }
    }

    /// Joint positions, velocities and efforts, and the drawer's state.
    pub fn state(&self) -> SceneState {
        let mut s = SceneState {
            effort: self.effort,
            ..Default::default()
        };
        for (i, slot) in self.joints.iter().enumerate() {
            let (q, v) = self.read(slot);
            s.position[i] = q;
            s.velocity[i] = v;
        }
        let (q, v) = self.read(&self.drawer);
        s.drawer_position = q;
        s.drawer_velocity = v;
        s
    }

    fn read(&self, slot: &JointSlot) -> (f64, f64) {
        let (mb, _) = self.world.multibody_joints.get(slot.handle).expect("joint");
        let link = mb.link(slot.link_id).expect("link");
        let q = coordinate(&link.joint, slot.revolute);
        let v = mb.generalized_velocity()[slot.dof] as f64;
        (q, v)
    }

    fn link_pose(&self, lb: &LinkBody) -> Isometry3<f64> {
        from_pose(self.world.bodies[lb.body].position()) * lb.offset
    }

    /// World pose of the hand (`panda_hand`).
    pub fn hand_pose(&self) -> Isometry3<f64> {
        self.link_pose(&self.hand)
    }

    /// World pose of the tool centre point.
    pub fn tcp_pose(&self) -> Isometry3<f64> {
        self.link_pose(&self.tcp)
    }

    /// World poses of the left and right finger links.
    pub fn finger_poses(&self) -> (Isometry3<f64>, Isometry3<f64>) {
        (
            self.link_pose(&self.left_finger),
            self.link_pose(&self.right_finger),
        )
    }

    /// The pairs of robot links allowed to collide whose colliders are
    /// within `margin_m` (m) of each other at the bodies' current poses,
    /// computed from the geometry (so also right after a [`Self::reset`]).
    pub fn self_contacts(&self, margin_m: f64) -> Vec<SelfContact> {
        let placed = |h: ColliderHandle| {
            let c = &self.world.colliders[h];
            let body = c.parent().expect("robot colliders hang on bodies");
            let pose = *self.world.bodies[body].position()
                * *c.position_wrt_parent()
                    .expect("robot colliders hang on bodies");
            (c, body, pose)
        };
        let mut out = Vec::new();
        for (i, (h1, n1)) in self.link_colliders.iter().enumerate() {
            let (c1, b1, p1) = placed(*h1);
            for (h2, n2) in &self.link_colliders[i + 1..] {
                let (c2, b2, p2) = placed(*h2);
                if b1 == b2 || !c1.collision_groups().test(c2.collision_groups()) {
                    continue;
                }
                let hit = rapier3d::parry::query::contact(
                    &p1,
                    c1.shape(),
                    &p2,
                    c2.shape(),
                    margin_m as f32,
                );
                if let Ok(Some(hit)) = hit {
                    out.push(SelfContact {
                        link1: n1.clone(),
                        link2: n2.clone(),
                        distance: hit.dist as f64,
                    });
                }
            }
        }
        out
    }

    /// Whether some robot collider touches the floor now (after the last substep).
    pub fn touches_floor(&self) -> bool {
        self.link_colliders.iter().any(|&(h, _)| {
            self.world
                .narrow_phase
                .contact_pair(h, self.floor_collider)
                .is_some_and(|p| p.has_any_active_contact())
        })
    }

    /// World pose of the drawer link.
    pub fn drawer_pose(&self) -> Isometry3<f64> {
        self.link_pose(&self.drawer_link)
    }

    /// Linear velocity of the tool centre point in the world, m/s.
    pub fn tcp_velocity(&self) -> Vector3<f64> {
        let p: Point3<f64> = self.tcp_pose().translation.vector.into();
        from_vec(self.world.bodies[self.tcp.body].velocity_at_point(to_vec(&p.coords)))
    }

    /// What the hand touched in the last physics step: each pad's normal
    /// force on the handle bar from its touching contacts only (a predictive
    /// contact, still apart by more than `robot.grasp_contact_distance_m`,
    /// never counts), and the world's net force on the hand and fingers.
    pub fn contacts(&self) -> ContactReport {
        let dt = f64::from(self.world.integration_parameters.dt);
        let tolerance = self.grasp_contact_distance as f32;
        let pad_force = |fingers: &[ColliderHandle]| -> f64 {
            let mut impulse = 0.0_f32;
            for &f in fingers {
                for &h in &self.handle_colliders {
                    let Some(pair) = self.world.narrow_phase.contact_pair(f, h) else {
                        continue;
                    };
                    for m in pair.solver_manifolds() {
                        for p in m.points.iter().filter(|p| p.dist <= tolerance) {
                            impulse += p.data.impulse.max(0.0);
                        }
                    }
                }
            }
            f64::from(impulse) / dt
        };
        let (left, right) = (
            pad_force(&self.left_colliders),
            pad_force(&self.right_colliders),
        );
        let min = self.grasp_min_pad_force;
        ContactReport {
            left_on_handle: left >= min && left > 0.0,
            right_on_handle: right >= min && right > 0.0,
            left_pad_force_n: left,
            right_pad_force_n: right,
            hand_force_n: self.hand_force(dt),
        }
    }

    /// Net force of everything but the arm on the hand and fingers, N (world
    /// frame), from the last step's contact impulses.
    fn hand_force(&self, dt: f64) -> [f64; 3] {
        let mut total = Vector::ZERO;
        for &c in &self.hand_colliders {
            for pair in self.world.narrow_phase.contact_pairs_with(c) {
                let (other, sign) = if pair.collider1 == c {
                    (pair.collider2, 1.0)
                } else {
                    (pair.collider1, -1.0)
                };
                if self
                    .arm_colliders
                    .binary_search_by_key(&other.into_raw_parts(), |h| h.into_raw_parts())
                    .is_ok()
                {
                    continue;
                }
                for m in pair.solver_manifolds() {
                    let impulse: f32 = m.points.iter().map(|p| p.data.impulse).sum();
                    total += m.data.normal * (CONTACT_FORCE_SIGN * sign * impulse);
                }
            }
        }
        let f = from_vec(total) / dt;
        [f.x, f.y, f.z]
    }

    /// Whether the physics produced a non-finite velocity since the last reset.
    pub fn went_non_finite(&self) -> bool {
        self.non_finite
    }
}

/// Every link's mass and inertia × `k` (a perturbed world's robot).
fn scale_masses(robot: &mut urdf_rs::Robot, k: f64) {
    for link in &mut robot.links {
        let i = &mut link.inertial;
        i.mass.value *= k;
        for x in [
            &mut i.inertia.ixx,
            &mut i.inertia.ixy,
            &mut i.inertia.ixz,
            &mut i.inertia.iyy,
            &mut i.inertia.iyz,
            &mut i.inertia.izz,
        ] {
            *x *= k;
        }
    }
}

fn coordinate(joint: &MultibodyJoint, revolute: bool) -> f64 {
    let c = joint.coords();
    (if revolute { c[3] } else { c[0] }) as f64
}
