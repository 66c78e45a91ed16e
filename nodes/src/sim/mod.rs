//! The simulated arm behind the `/panda_sim` node: what it does, apart
//! from DDS, and its DDS endpoints and parameters for the binaries that run
//! it.
//!
//! - [`PandaSim`]: the physics with the nine joint drivers
//!   ([`ftc_core::env::DrawerEnv`]), the command handling (validation, the
//!   watchdog, holding at the end of an episode), the services' logic and
//!   the published messages, filled in place.
//! - [`JointCommand`]: the `std_msgs/Float64MultiArray` command decoded into
//!   a fixed array.
//! - [`faults`]: faults of `ftc_core::fault` as `/diagnostics` text.
//! - [`endpoints`]: the node's publishers and services on DDS, for the
//!   binaries that run it.
//! - [`params`]: the node's parameters: their table, the [`SimSettings`]
//!   they start the simulator with, and [`PandaSim::apply_parameters`].

mod command;
pub mod endpoints;
pub mod faults;
mod latency;
mod panda;
pub mod params;

pub use command::{CommandError, InlineValues, JointCommand};
pub use latency::{micros, LatencyHistogram, LatencyReport, LatencyWindow};
pub use panda::{
    load_scenario, CommandOutcome, PandaSim, SimSettings, SteppingMode, REJECTION_WARN_HOLD,
};
pub use params::ParamEffects;
