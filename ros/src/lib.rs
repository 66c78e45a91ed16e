//! ftc's ROS 2 adapter on ros2-client 0.12 (pure-Rust DDS, no ROS install):
//! what every ftc node and the recorder need from ROS, and nothing of the
//! robot (no physics, no policy runtime).
//!
//! - [`RosNode`]: context and node from the environment (`ROS_DOMAIN_ID`,
//!   `--ros-args` remaps), the spinner on its own thread, typed publishers,
//!   subscriptions, servers and clients with ROS's QoS, a clean shutdown.
//! - [`qos`]: ROS's default profiles (ros2-client's differ).
//! - [`ParamTable`] / [`Params`]: parameters that `ros2 param` sees, with
//!   validation that refuses bad values with a reason.
//! - [`DiagnosticsBuilder`]: `/diagnostics` messages updated in place.
//! - [`SimClock`] / [`ClockPublisher`]: simulation time on `/clock`.
//! - [`names`]: the system's topic and service names.
//! - [`RosArgs`] / [`env`]: the ROS arguments and environment a node reads.
//! - [`ShutdownFlag`]: Ctrl-C and SIGTERM as a flag the loops poll.
//! - [`init_logging`]: records to stderr and `/rosout`.
//! - [`TypeCache`]: the types a node uses, which its `~/get_type_description`
//!   service (started with the spinner) describes.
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
pub mod diagnostics;
pub mod env;
mod error;
pub mod logging;
pub mod names;
mod node;
pub mod params;
pub mod qos;
pub mod shared;
pub mod shutdown;
pub mod type_description;

pub use clock::{ClockPublisher, SimClock};
pub use diagnostics::{DiagnosticsBuilder, Level};
pub use env::{ParamsFile, Remap, RosArgs};
pub use error::RosError;
pub use logging::init_logging;
pub use node::{bound_message, bound_text, send_response, BoundedResponse, MAX_RESPONSE_MESSAGE};
pub use node::{
    message_type, node_name, resolve_name, serve_pending, service_type, RosNode, RosPublisher,
};
pub use params::{ParamSpec, ParamTable, Params};
pub use shared::{Shared, SharedBuffer};
pub use shutdown::ShutdownFlag;
pub use type_description::TypeCache;

/// Re-export of the message types.
pub use ftc_msgs as msgs;
/// Re-export of ros2-client, so every crate uses the same version.
pub use ros2_client;
