//! The robot's whole link tree as the chain sees it: every link below the
//! base, attached rigidly to one chain frame, with its mass and centre of mass.
//!
//! Links on the chain sit at an identity offset on their own frame; links off
//! the chain (the flange, the hand, the fingers, a camera mount) sit on the
//! last chain frame above them, at the offset their joints give at the
//! positions set with [`crate::kinematics::ArmKinematics::set_off_chain_position`]
//! (0 m or 0 rad unless set).

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{CoreError, Result};
use crate::urdf::{axis_to_unit, pose_to_isometry};

use super::chain::DOF;

/// A link of the robot resolved once by name
/// ([`crate::kinematics::ArmKinematics::link_id`]), so that its pose can be
/// computed without a string lookup
/// ([`crate::kinematics::ArmKinematics::link_pose_by_id`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LinkId(pub(crate) usize);

/// How a URDF joint moves its child.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Motion {
    /// Fixed, or a joint type the kinematics treats as fixed at its origin
    /// (floating, planar, spherical; only allowed off the chain).
    Fixed,
    /// Rotation about the axis by the position (rad); revolute or continuous.
    Revolute,
    /// Translation along the axis by the position (m).
    Prismatic,
}

/// One link: name, mass (kg), centre of mass in the link frame (m) and
/// rotational inertia about the centre of mass in the link frame (kg·m²).
#[derive(Clone, Debug)]
pub(crate) struct TreeLink {
    pub name: String,
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

/// One joint of the URDF with its origin and axis converted.
#[derive(Clone, Debug)]
pub(crate) struct TreeJoint {
    pub name: String,
    pub urdf_type: urdf_rs::JointType,
    pub motion: Motion,
    pub parent: usize,
    pub child: usize,
    /// Child joint frame at position 0 in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Position limits, rad or m.
    pub lower: f64,
    /// Upper position limit, rad or m.
    pub upper: f64,
    /// Index 0..7 of the chain joint this is, or `None` off the chain.
    pub chain_index: Option<usize>,
    /// Position used when the joint is off the chain, rad or m.
    pub position: f64,
}

impl TreeJoint {
    /// The joint's transform (origin times motion) at `position` (rad or m).
    pub fn transform_at(&self, position: f64) -> Isometry3<f64> {
        match self.motion {
            Motion::Fixed => self.origin,
            Motion::Revolute => self.origin * UnitQuaternion::from_axis_angle(&self.axis, position),
            Motion::Prismatic => {
                self.origin * Translation3::from(self.axis.into_inner() * position)
            }
        }
    }
}

/// Where a link sits: on chain frame `frame` (0 = base, k = child link of
/// chain joint k) at `offset` (link frame in that chain frame).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Attachment {
    pub frame: usize,
    pub offset: Isometry3<f64>,
}

/// The link tree, its attachments to the chain frames and the masses lumped
/// per chain frame.
#[derive(Clone, Debug)]
pub(crate) struct LinkTree {
    /// Pseudo-path naming the robot in errors.
    pub source: PathBuf,
    pub links: Vec<TreeLink>,
    pub joints: Vec<TreeJoint>,
    /// Index of the joint whose child is each link (`None` for a root).
    pub parent_joint: Vec<Option<usize>>,
    /// Per link, where it is attached (`None` when not below the base).
    pub attach: Vec<Option<Attachment>>,
    /// Total mass (kg) rigidly attached to each chain frame 0..=7.
    pub frame_mass: [f64; DOF + 1],
    /// First moment of mass Σ mᵢ cᵢ (kg·m) of each chain frame's bodies,
    /// in that frame.
    pub frame_moment: [Vector3<f64>; DOF + 1],
    /// Rotational inertia (kg·m²) about each frame's origin, in that frame,
    /// of the links rigidly attached to it.
    pub frame_inertia: [Matrix3<f64>; DOF + 1],
    by_name: HashMap<String, usize>,
}

impl LinkTree {
    /// Converts the URDF's links and joints; refuses joints that name a
    /// link the robot lacks, duplicate names, and links with two parents.
    pub fn new(robot: &urdf_rs::Robot) -> Result<Self> {
        let source = PathBuf::from(format!("<robot {}>", robot.name));
        let urdf_err = |message: String| CoreError::Urdf {
            path: source.clone(),
            message,
        };
        let mut by_name = HashMap::with_capacity(robot.links.len());
        let mut links = Vec::with_capacity(robot.links.len());
        for link in &robot.links {
            if by_name.insert(link.name.clone(), links.len()).is_some() {
                return Err(urdf_err(format!("link {:?} is defined twice", link.name)));
            }
            let mass = link.inertial.mass.value;
            if !(mass.is_finite() && mass >= 0.0) {
                return Err(CoreError::InvalidValue {
                    field: format!("link {} inertial mass", link.name),
                    value: mass.to_string(),
                    reason: "a mass must be finite and ≥ 0 kg".into(),
                });
            }
            let com = Vector3::from(link.inertial.origin.xyz.0);
            let i = &link.inertial.inertia;
            let principal = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            let r = crate::urdf::pose_to_isometry(&link.inertial.origin).rotation;
            let r = r.to_rotation_matrix().into_inner();
            links.push(TreeLink {
                name: link.name.clone(),
                mass,
                com,
                inertia: r * principal * r.transpose(),
            });
        }
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut parent_joint = vec![None; links.len()];
        for joint in &robot.joints {
            let find = |role: &str, name: &str| {
                by_name.get(name).copied().ok_or_else(|| {
                    urdf_err(format!(
                        "joint {:?} names {role} link {name:?}, which does not exist",
                        joint.name
                    ))
                })
            };
            let parent = find("parent", &joint.parent.link)?;
            let child = find("child", &joint.child.link)?;
            if let Some(other) = parent_joint[child] {
                let other: &TreeJoint = &joints[other];
                return Err(urdf_err(format!(
                    "link {:?} is the child of both joint {:?} and joint {:?}",
                    joint.child.link, other.name, joint.name
                )));
            }
            parent_joint[child] = Some(joints.len());
            let motion = match joint.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Revolute,
                urdf_rs::JointType::Prismatic => Motion::Prismatic,
                _ => Motion::Fixed,
            };
            let (lower, upper) = match joint.joint_type {
                urdf_rs::JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                _ => (joint.limit.lower, joint.limit.upper),
            };
            let axis = if motion == Motion::Fixed {
                Vector3::z_axis()
            } else {
                let v = axis_to_unit(&joint.axis);
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(CoreError::InvalidValue {
                        field: format!("joint {} axis", joint.name),
                        value: format!("{:?}", joint.axis.xyz.0),
                        reason: "the axis must be a non-zero vector".into(),
                    });
                }
                Unit::new_unchecked(v)
            };
            joints.push(TreeJoint {
                name: joint.name.clone(),
                urdf_type: joint.joint_type.clone(),
                motion,
                parent,
                child,
                origin: pose_to_isometry(&joint.origin),
                axis,
                lower,
                upper,
                chain_index: None,
                position: 0.0,
            });
        }
        Ok(Self {
            source,
            attach: vec![None; links.len()],
            links,
            joints,
            parent_joint,
            frame_mass: [0.0; DOF + 1],
            frame_moment: [Vector3::zeros(); DOF + 1],
            frame_inertia: [Matrix3::zeros(); DOF + 1],
            by_name,
        })
    }

    /// Index of the link `name`, or an error naming `role` ("base", "tip",
    /// "link") and the unknown name.
    pub fn link_index(&self, role: &str, name: &str) -> Result<usize> {
        self.by_name
            .get(name)
            .copied()
            .ok_or_else(|| CoreError::InvalidValue {
                field: format!("{role} link"),
                value: name.to_string(),
                reason: format!(
                    "robot {} has no such link (links: {})",
                    self.source.display(),
                    self.links
                        .iter()
                        .map(|l| l.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// The joints from link `base` down to link `tip`, in that order; the
    /// error names the link where the walk up from `tip` stopped.
    pub fn path(&self, base: usize, tip: usize) -> Result<Vec<usize>> {
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            match self.parent_joint[link] {
                Some(j) => {
                    path.push(j);
                    link = self.joints[j].parent;
                }
                None => {
                    return Err(CoreError::Urdf {
                        path: self.source.clone(),
                        message: format!(
                            "tip link {:?} is not below base link {:?}: no joint has \
                             link {:?} as its child (a joint is missing)",
                            self.links[tip].name, self.links[base].name, self.links[link].name
                        ),
                    })
                }
            }
        }
        path.reverse();
        Ok(path)
    }

    /// Recomputes every link's attachment below `base` and the masses
    /// lumped per chain frame, from the chain indices and off-chain positions.
    pub fn attach_all(&mut self, base: usize) {
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.links.len()];
        for (j, joint) in self.joints.iter().enumerate() {
            children[joint.parent].push(j);
        }
        self.attach = vec![None; self.links.len()];
        self.attach[base] = Some(Attachment {
            frame: 0,
            offset: Isometry3::identity(),
        });
        let mut stack = vec![base];
        while let Some(link) = stack.pop() {
            let here = self.attach[link].expect("visited links are attached");
            for &j in &children[link] {
                let joint = &self.joints[j];
                let attachment = match joint.chain_index {
                    Some(k) => Attachment {
                        frame: k + 1,
                        offset: Isometry3::identity(),
                    },
                    None => Attachment {
                        frame: here.frame,
                        offset: here.offset * joint.transform_at(joint.position),
                    },
                };
                self.attach[joint.child] = Some(attachment);
                stack.push(joint.child);
            }
        }
        self.frame_mass = [0.0; DOF + 1];
        self.frame_moment = [Vector3::zeros(); DOF + 1];
        self.frame_inertia = [Matrix3::zeros(); DOF + 1];
        for (link, attachment) in self.links.iter().zip(&self.attach) {
            if let Some(a) = attachment {
                let com = a.offset * nalgebra::Point3::from(link.com);
                self.frame_mass[a.frame] += link.mass;
                self.frame_moment[a.frame] += com.coords * link.mass;
                // Parallel-axis theorem: about the frame's origin.
                let r = a.offset.rotation.to_rotation_matrix().into_inner();
                let c = com.coords;
                self.frame_inertia[a.frame] += r * link.inertia * r.transpose()
                    + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * link.mass;
            }
        }
    }

    /// The names of all joints, comma-separated (for error messages).
    pub fn joint_list(&self) -> String {
        self.joints
            .iter()
            .map(|j| j.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }
}
