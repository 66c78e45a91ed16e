//! [`Reflex`]: why the simulated Franka stopped, named as libfranka names
//! the robot's errors (`franka::Errors`).

use std::fmt;

use serde::{Deserialize, Serialize};

/// The kinds of reflex the simulator raises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReflexKind {
    /// A measured joint speed beyond its limit.
    JointVelocityViolation,
    /// An external force on the hand beyond the collision threshold.
    CartesianReflex,
    /// A commanded position outside the joint's range.
    JointMotionGeneratorPositionLimitsViolation,
    /// A commanded velocity beyond the joint's limit.
    JointMotionGeneratorVelocityLimitsViolation,
    /// A commanded acceleration beyond the joint's limit (libfranka's name).
    JointMotionGeneratorVelocityDiscontinuity,
    /// A commanded jerk beyond the joint's limit (libfranka's name).
    JointMotionGeneratorAccelerationDiscontinuity,
}

impl ReflexKind {
    /// Every kind, in a stable order.
    pub const ALL: [ReflexKind; 6] = [
        ReflexKind::JointVelocityViolation,
        ReflexKind::CartesianReflex,
        ReflexKind::JointMotionGeneratorPositionLimitsViolation,
        ReflexKind::JointMotionGeneratorVelocityLimitsViolation,
        ReflexKind::JointMotionGeneratorVelocityDiscontinuity,
        ReflexKind::JointMotionGeneratorAccelerationDiscontinuity,
    ];

    /// libfranka's name of the error.
    pub const fn name(self) -> &'static str {
        match self {
            ReflexKind::JointVelocityViolation => "joint_velocity_violation",
            ReflexKind::CartesianReflex => "cartesian_reflex",
            ReflexKind::JointMotionGeneratorPositionLimitsViolation => {
                "joint_motion_generator_position_limits_violation"
            }
            ReflexKind::JointMotionGeneratorVelocityLimitsViolation => {
                "joint_motion_generator_velocity_limits_violation"
            }
            ReflexKind::JointMotionGeneratorVelocityDiscontinuity => {
                "joint_motion_generator_velocity_discontinuity"
            }
            ReflexKind::JointMotionGeneratorAccelerationDiscontinuity => {
                "joint_motion_generator_acceleration_discontinuity"
            }
        }
    }

    /// The unit of the checked quantity.
    const fn unit(self) -> &'static str {
        match self {
            ReflexKind::JointVelocityViolation
            | ReflexKind::JointMotionGeneratorVelocityLimitsViolation => "rad/s",
            ReflexKind::CartesianReflex => "N",
            ReflexKind::JointMotionGeneratorPositionLimitsViolation => "rad",
            ReflexKind::JointMotionGeneratorVelocityDiscontinuity => "rad/s²",
            ReflexKind::JointMotionGeneratorAccelerationDiscontinuity => "rad/s³",
        }
    }
}

impl fmt::Display for ReflexKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A reflex: what was violated, where and when. On a reflex the arm brakes
/// and holds, and the episode ends as failed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reflex {
    /// What was violated.
    pub kind: ReflexKind,
    /// The arm joint (0..7), or `None` for a Cartesian reflex.
    pub joint: Option<usize>,
    /// Simulated time since the episode's reset, s.
    pub time_s: f64,
    /// The measured or commanded value (the unit of [`ReflexKind`]; for a
    /// Cartesian reflex the force component, N).
    pub value: f64,
    /// The limit it broke, same unit.
    pub limit: f64,
}

impl Reflex {
    /// `reflex: joint_velocity_violation panda_joint5 at 0.42 s (2.710 rad/s, limit 2.610 rad/s)`,
    /// with the joint named from `joint_names` (the arm's, in order).
    pub fn describe(&self, joint_names: &[&str]) -> String {
        self.display(joint_names).to_string()
    }

    /// [`Reflex::describe`] without allocating (for `/diagnostics`).
    pub fn display<'a>(&'a self, joint_names: &'a [&'a str]) -> impl fmt::Display + 'a {
        Described {
            reflex: self,
            joint_names,
        }
    }
}

struct Described<'a> {
    reflex: &'a Reflex,
    joint_names: &'a [&'a str],
}

impl fmt::Display for Described<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.reflex;
        write!(f, "reflex: {}", r.kind)?;
        match r.joint {
            Some(j) => write!(
                f,
                " {}",
                self.joint_names
                    .get(j)
                    .copied()
                    .unwrap_or("an unknown joint")
            )?,
            None => f.write_str(" on the hand")?,
        }
        write!(
            f,
            " at {:.2} s ({:.3} {u}, limit {:.3} {u})",
            r.time_s,
            r.value,
            r.limit,
            u = r.kind.unit()
        )
    }
}
