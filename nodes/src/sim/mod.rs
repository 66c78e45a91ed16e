//! The simulated arm behind the `/panda_sim` node: what it does, apart
//! from DDS, and its DDS endpoints and parameters for the binaries that run
//! it. The parts are ros2_control's:
//!
//! - [`PandaSim`]: the node's logic, made of the parts below.
//! - [`hardware`]: the physics with the nine joint drivers
//!   ([`ftc_core::env::DrawerEnv`]) and the episode it runs.
//! - [`command_input`]: the targets, the refusals and the watchdog;
//!   [`JointCommand`] decodes the `std_msgs/Float64MultiArray` command into
//!   a fixed array.
//! - [`broadcaster`]: the published messages, filled in place.
//! - [`diagnostics`]: `/diagnostics`, keys by name; [`faults`]: faults of
//!   `ftc_core::fault` as its text.
//! - `services.rs`: the services' logic; [`endpoints`]: the node's
//!   publishers and services on DDS, for the binaries that run it.
//! - [`tf`]: robot_state_publisher's job: `/robot_description`, `/tf`,
//!   `/tf_static`.
//! - [`latency`]: the sense→act latency and missed cycles.
//! - [`params`]: the node's parameters: their table, the [`SimSettings`]
//!   they start the simulator with, and [`PandaSim::apply_parameters`].

pub mod broadcaster;
mod command;
pub mod command_input;
pub mod diagnostics;
pub mod endpoints;
pub mod faults;
pub mod hardware;
pub mod latency;
mod panda;
pub mod params;
mod services;
pub mod tf;

pub use command::{CommandError, InlineValues, JointCommand};
pub use command_input::{CommandInput, REJECTION_WARN_HOLD};
pub use hardware::{load_scenario, SimHardware};
pub use latency::{micros, CycleTiming, LatencyHistogram, LatencyReport, LatencyWindow};
pub use panda::{CommandOutcome, PandaSim, SimSettings, SteppingMode};
pub use params::ParamEffects;
