//! The ftc node components on the ROS adapter [`ftc_ros`], shared by the
//! node binaries (`panda_sim`, `ik_baseline`, `ppo_policy`, `ftc_composed`).
//!
//! - [`sim`]: what the `/panda_sim` node does (the hardware: physics,
//!   drivers and the episode; the command input with its watchdog; the
//!   state broadcaster; diagnostics; services), testable without DDS.
//! - [`control`]: what a controller node does (`/ik_baseline`,
//!   `/ppo_policy`), testable without DDS.
//! - [`composed`]: the simulator and a controller in one process.
//! - [`faults`]: `InjectFault` requests checked where they arrive and
//!   turned into ftc-core's fault types, and `FaultStatus` back.
//!
//! Run node binaries with `ROS_DISTRO=jazzy` set (ros2-client warns
//! otherwise).
#![warn(missing_docs)]

pub mod composed;
pub mod control;
pub mod faults;
pub mod sim;
pub mod task;

/// Re-export of the message types.
pub use ftc_msgs as msgs;
/// Re-export of the ROS adapter, so binaries use the same version.
pub use ftc_ros;
/// Re-export of ros2-client, so binaries use the same version.
pub use ros2_client;
