//! Kinematics and statics of a 7-joint serial arm read from a URDF.
//!
//! [`ArmKinematics`] folds the chain's fixed transforms into precomputed
//! isometries once, so the hot functions (forward kinematics, the geometric
//! Jacobian, an inverse-kinematics step, gravity compensation) allocate
//! nothing and look up no strings.
//!
//! Units throughout: metres, radians, kilograms, newton-metres; every pose
//! and vector is expressed in the chain's base frame unless stated otherwise.
//!
//! One concept per file:
//! - [`chain`]: the chain itself, built from a URDF ([`ArmKinematics`]).
//! - [`tree`]: the links off the chain and where they are attached.
//! - [`forward`]: forward kinematics of the tip, of every chain frame and of
//!   any link.
//! - [`jacobian`]: the geometric Jacobian at the tip.
//! - [`rotation`]: the orientation error (rotation logarithm).
//! - [`ik`]: one damped least-squares step ([`IkParams`], [`TaskMask`]).
//! - [`solve`]: the iterative solver with restarts ([`IkSolution`]).
//! - [`gravity`]: gravity-compensation torques.

pub mod chain;
pub mod dynamics;
pub mod forward;
pub mod gravity;
pub mod ik;
pub mod jacobian;
pub mod rotation;
pub mod solve;
pub mod tree;

pub use chain::{ArmKinematics, Jacobian, JointVector, DOF};
pub use dynamics::JointMatrix;
pub use ik::{IkParams, TaskMask};
pub use rotation::{orientation_error, rotation_log};
pub use solve::IkSolution;
pub use tree::LinkId;

#[cfg(test)]
pub(crate) mod test_util;
