//! ROS-free core of ftc: the Franka Panda and its drawer simulated in rapier3d,
//! simulated joint drivers with fault models, kinematics, and the drawer task.
//!
//! One implementation, shared by the ROS 2 nodes, the evaluation and the
//! Python trainer: the dynamics, the observation, the action mapping, the
//! reward and the fault logic exist only here.
#![warn(missing_docs)]

pub mod assets;
pub mod batch;
pub mod campaign;
pub mod config;
pub mod controller;
pub mod driver;
pub mod env;
pub mod error;
pub mod eval;
pub mod fault;
pub mod frames;
pub mod kinematics;
pub mod motion;
pub mod perturb;
pub mod physics;
pub mod report;
pub mod task;
pub mod urdf;

pub use error::CoreError;
