//! ROS 2 adapters of ftc on ros2-client 0.12 (pure-Rust DDS, no ROS install),
//! shared by the node binaries.
//!
//! - [`RosNode`]: context and node from the environment (`ROS_DOMAIN_ID`,
//!   `--ros-args` remaps), the spinner on its own thread, typed publishers,
//!   subscriptions, servers and clients with ROS's QoS, a clean shutdown.
//! - [`qos`]: ROS's default profiles (ros2-client's differ).
//! - [`ParamTable`] / [`Params`]: parameters that `ros2 param` sees, with
//!   validation that refuses bad values with a reason.
//! - [`DiagnosticsBuilder`]: `/diagnostics` messages updated in place.
//! - [`SimClock`] / [`ClockPublisher`]: simulation time on `/clock`.
//! - [`faults`]: `InjectFault` requests checked where they arrive and
//!   turned into ftc-core's fault types, and `FaultStatus` back.
//! - [`names`]: the system's topic and service names.
//! - [`control`]: what a controller node does (`/ik_baseline`,
//!   `/ppo_policy`), testable without DDS.
//! - [`sim`]: what the `/panda_sim` node does (physics, drivers, commands,
//!   watchdog, services, messages, its parameters), testable without DDS.
//!
//! # Pitfalls of ros2-client 0.12 these adapters take care of
//! - `Context::new()` ignores `ROS_DOMAIN_ID` (always domain 0).
//! - `QosProfile::publisher_default()` is keep-last 1; ROS's default is 10.
//! - A reliable writer blocks up to 100 ms per publish once a reliable
//!   reader lags by `depth` samples ([`qos::realtime_topic`] fails fast).
//! - Services toward rmw_fastrtps need `ServiceMapping::Enhanced` and
//!   reliable QoS.
//! - Parameter services exist only while the spinner runs.
//! - A relative name in the root namespace becomes `rt//name`
//!   ([`resolve_name`] resolves names first).
//! - The spinner must stop before the node and context drop, or the node
//!   lingers in the graph.
//!
//! Run node binaries with `ROS_DISTRO=jazzy` set (ros2-client warns
//! otherwise).
#![warn(missing_docs)]

pub mod clock;
pub mod composed;
pub mod control;
pub mod diagnostics;
pub mod env;
mod error;
pub mod faults;
pub mod launch;
pub mod names;
mod node;
pub mod params;
pub mod qos;
pub mod shared;
pub mod shutdown;
pub mod sim;

pub use clock::{ClockPublisher, SimClock};
pub use diagnostics::{DiagnosticsBuilder, Level};
pub use env::RosArgs;
pub use error::RosError;
pub use node::{bound_message, bound_text, send_response, BoundedResponse, MAX_RESPONSE_MESSAGE};
pub use node::{
    message_type, node_name, resolve_name, serve_pending, service_type, RosNode, RosPublisher,
};
pub use params::{ParamSpec, ParamTable, Params};
pub use shared::{Shared, SharedBuffer};
pub use shutdown::ShutdownFlag;

/// Re-export of the message types.
pub use ftc_msgs as msgs;
/// Re-export of ros2-client, so binaries use the same version.
pub use ros2_client;
