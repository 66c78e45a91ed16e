//! Builds rapier bodies, colliders and multibody joints from a URDF.
//!
//! Links joined by fixed joints are merged into one rigid body (their
//! colliders and inertias are combined), so the multibody has one link per
//! moving joint. Each URDF link remembers its body and its pose in that body.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Rotation3, Unit, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use super::convert::{to_pose, to_vec};
use crate::error::{CoreError, Result};
use crate::urdf::{axis_to_unit, pose_to_isometry};

/// Where a URDF link lives in the rapier world.
#[derive(Clone, Copy, Debug)]
pub struct LinkBody {
    /// The rigid body carrying the link.
    pub body: RigidBodyHandle,
    /// The link's frame in the body's frame.
    pub offset: Isometry3<f64>,
}

/// A moving URDF joint turned into a multibody joint.
#[derive(Clone, Debug)]
pub struct BuiltJoint {
    /// URDF joint name.
    pub name: String,
    /// The multibody joint.
    pub handle: MultibodyJointHandle,
    /// Revolute (`true`) or prismatic.
    pub revolute: bool,
    /// URDF limits (lower, upper, velocity, effort).
    pub limit: urdf_rs::JointLimit,
    /// URDF `<dynamics>` damping and friction.
    pub dynamics: (f64, f64),
}

/// What [`build_urdf`] inserted.
#[derive(Clone, Debug, Default)]
pub struct BuiltRobot {
    /// Every URDF link by name.
    pub links: HashMap<String, LinkBody>,
    /// Moving joints in URDF order.
    pub joints: Vec<BuiltJoint>,
    /// The colliders of every URDF link by name.
    pub link_colliders: HashMap<String, Vec<ColliderHandle>>,
}

impl BuiltRobot {
    /// The body and offset of link `name`.
    pub fn link(&self, name: &str, path: &Path) -> Result<LinkBody> {
        self.links
            .get(name)
            .copied()
            .ok_or_else(|| CoreError::Urdf {
                path: path.to_path_buf(),
                message: format!("no link named {name:?}"),
            })
    }

    /// The built joint named `name`.
    pub fn joint(&self, name: &str, path: &Path) -> Result<&BuiltJoint> {
        self.joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| CoreError::Urdf {
                path: path.to_path_buf(),
                message: format!("no moving joint named {name:?}"),
            })
    }
}

/// Collision filtering of the scene's three kinds of bodies.
#[derive(Clone, Copy, Debug)]
pub struct CollisionClass {
    /// Groups the colliders belong to.
    pub memberships: Group,
    /// Groups they collide with.
    pub filter: Group,
}

/// Collision and material settings for one URDF's colliders.
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    /// Collision filtering.
    pub class: CollisionClass,
    /// Contact friction coefficient.
    pub friction: f32,
    /// Contact restitution.
    pub restitution: f32,
}

/// Inserts the URDF `robot` into `world` with its root link fixed at `base` (world frame).
pub fn build_urdf(
    world: &mut PhysicsWorld,
    robot: &urdf_rs::Robot,
    base: &Isometry3<f64>,
    opts: &BuildOptions,
    path: &Path,
) -> Result<BuiltRobot> {
    let root = root_link(robot, path)?;
    let mut built = BuiltRobot::default();
    // Mass properties are accumulated per body, then set once.
    let mut mprops: HashMap<RigidBodyHandle, MassProperties> = HashMap::new();

    let root_body = world.insert_body(RigidBodyBuilder::fixed().pose(to_pose(base)));
    add_link(
        world,
        robot,
        root,
        root_body,
        &Isometry3::identity(),
        opts,
        &mut built,
        &mut mprops,
        path,
    )?;

    // Breadth-first over joints so parents exist before children.
    let mut frontier = vec![root.to_string()];
    while let Some(parent) = frontier.pop() {
        for joint in robot.joints.iter().filter(|j| j.parent.link == parent) {
            let parent_lb = built.link(&parent, path)?;
            let origin = pose_to_isometry(&joint.origin);
            let child = &joint.child.link;
            match joint.joint_type {
                urdf_rs::JointType::Fixed => {
                    let offset = parent_lb.offset * origin;
                    add_link(
                        world,
                        robot,
                        child,
                        parent_lb.body,
                        &offset,
                        opts,
                        &mut built,
                        &mut mprops,
                        path,
                    )?;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
                    let revolute = joint.joint_type == urdf_rs::JointType::Revolute;
                    // Initial world pose of the child at q = 0, so bodies start consistent.
                    let parent_world = world.bodies[parent_lb.body].position();
                    let child_world =
                        super::convert::from_pose(parent_world) * parent_lb.offset * origin;
                    let body = world.insert_body(
                        RigidBodyBuilder::dynamic()
                            .pose(to_pose(&child_world))
                            .can_sleep(false),
                    );
                    add_link(
                        world,
                        robot,
                        child,
                        body,
                        &Isometry3::identity(),
                        opts,
                        &mut built,
                        &mut mprops,
                        path,
                    )?;
                    // The joint's free axis is local X; align it with the URDF axis.
                    let axis = axis_to_unit(&joint.axis);
                    let align = UnitQuaternion::rotation_between(&Vector3::x(), &axis)
                        .unwrap_or_else(|| {
                            UnitQuaternion::from_axis_angle(
                                &Vector3::z_axis(),
                                std::f64::consts::PI,
                            )
                        });
                    let align = Isometry3::from_parts(Default::default(), align);
                    let frame1 = parent_lb.offset * origin * align;
                    let frame2 = align;
                    let (mask, axis_id) = if revolute {
                        (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
                    } else {
                        (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
                    };
                    let lim = &joint.limit;
                    let generic = GenericJointBuilder::new(mask)
                        .local_frame1(to_pose(&frame1))
                        .local_frame2(to_pose(&frame2))
                        .limits(axis_id, [lim.lower as f32, lim.upper as f32])
                        .motor_model(axis_id, MotorModel::ForceBased)
                        .contacts_enabled(false)
                        .build();
                    let handle = world
                        .insert_multibody_joint(parent_lb.body, body, generic)
                        .ok_or_else(|| CoreError::Urdf {
                            path: path.to_path_buf(),
                            message: format!("joint {:?} would close a kinematic loop", joint.name),
                        })?;
                    let dynamics = joint
                        .dynamics
                        .as_ref()
                        .map(|d| (d.damping, d.friction))
                        .unwrap_or((0.0, 0.0));
                    built.joints.push(BuiltJoint {
                        name: joint.name.clone(),
                        handle,
                        revolute,
                        limit: lim.clone(),
                        dynamics,
                    });
                }
                ref other => {
                    return Err(CoreError::Urdf {
                        path: path.to_path_buf(),
                        message: format!("joint {:?}: type {other:?} is not supported", joint.name),
                    })
                }
            }
            frontier.push(child.clone());
        }
    }

    for (body, props) in mprops {
        world.bodies[body].set_additional_mass_properties(props, true);
    }
    Ok(built)
}

fn root_link<'a>(robot: &'a urdf_rs::Robot, path: &Path) -> Result<&'a str> {
    robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .find(|name| !robot.joints.iter().any(|j| j.child.link == *name))
        .ok_or_else(|| CoreError::Urdf {
            path: path.to_path_buf(),
            message: "no root link (every link is some joint's child)".into(),
        })
}

#[allow(clippy::too_many_arguments)]
fn add_link(
    world: &mut PhysicsWorld,
    robot: &urdf_rs::Robot,
    name: &str,
    body: RigidBodyHandle,
    offset: &Isometry3<f64>,
    opts: &BuildOptions,
    built: &mut BuiltRobot,
    mprops: &mut HashMap<RigidBodyHandle, MassProperties>,
    path: &Path,
) -> Result<()> {
    let link = robot
        .links
        .iter()
        .find(|l| l.name == name)
        .ok_or_else(|| CoreError::Urdf {
            path: path.to_path_buf(),
            message: format!("joint refers to missing link {name:?}"),
        })?;
    built.links.insert(
        name.to_string(),
        LinkBody {
            body,
            offset: *offset,
        },
    );

    let inertial = &link.inertial;
    if inertial.mass.value > 0.0 {
        let i = &inertial.inertia;
        let com_frame = offset * pose_to_isometry(&inertial.origin);
        // Inertia tensor in the COM frame, rotated into the body frame.
        let local = nalgebra::Matrix3::new(
            i.ixx, i.ixy, i.ixz, //
            i.ixy, i.iyy, i.iyz, //
            i.ixz, i.iyz, i.izz,
        );
        let r = com_frame.rotation.to_rotation_matrix();
        let in_body = r.matrix() * local * r.matrix().transpose();
        let c = com_frame.translation.vector;
        let m = |r: usize, c: usize| in_body[(r, c)] as f32;
        let mat = rapier3d::math::Matrix::from_cols(
            Vector::new(m(0, 0), m(1, 0), m(2, 0)),
            Vector::new(m(0, 1), m(1, 1), m(2, 1)),
            Vector::new(m(0, 2), m(1, 2), m(2, 2)),
        );
        let props =
            MassProperties::with_inertia_matrix(to_vec(&c), inertial.mass.value as f32, mat);
        mprops
            .entry(body)
            .and_modify(|e| *e += props)
            .or_insert(props);
    }

    for collision in &link.collision {
        let pose = offset * pose_to_isometry(&collision.origin);
        let builder = match &collision.geometry {
            urdf_rs::Geometry::Box { size } => {
                ColliderBuilder::cuboid(size[0] as f32 / 2.0, size[1] as f32 / 2.0, size[2] as f32 / 2.0)
                    .position(to_pose(&pose))
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                // URDF cylinders run along z, rapier's along y.
                let to_z = Isometry3::from_parts(
                    Default::default(),
                    UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(
                        &Unit::new_normalize(Vector3::x()),
                        std::f64::consts::FRAC_PI_2,
                    )),
                );
                ColliderBuilder::cylinder(*length as f32 / 2.0, *radius as f32).position(to_pose(&(pose * to_z)))
            }
            urdf_rs::Geometry::Sphere { radius } => {
                ColliderBuilder::ball(*radius as f32).position(to_pose(&pose))
            }
            other => {
                return Err(CoreError::Urdf {
                    path: path.to_path_buf(),
                    message: format!("link {name:?}: collision geometry {other:?} is not supported (use box, cylinder or sphere)"),
                })
            }
        };
        let collider = builder
            .density(0.0)
            .friction(opts.friction)
            .restitution(opts.restitution)
            .collision_groups(InteractionGroups::new(
                opts.class.memberships,
                opts.class.filter,
                InteractionTestMode::And,
            ))
            .build();
        let handle = world.insert_collider(collider, Some(body));
        built
            .link_colliders
            .entry(name.to_string())
            .or_default()
            .push(handle);
    }
    Ok(())
}
