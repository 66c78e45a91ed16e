//! The simulated arm behind the `/panda_sim` node, apart from DDS.
//!
//! - [`PandaSim`]: the physics with the nine joint drivers
//!   ([`ftc_core::env::DrawerEnv`]), the command handling (validation, the
//!   watchdog, holding at the end of an episode), the services' logic and
//!   the published messages, filled in place.
//! - [`JointCommand`]: the `std_msgs/Float64MultiArray` command decoded into
//!   a fixed array.
//! - [`faults`]: faults between `InjectFault` / `FaultStatus` /
//!   `/diagnostics` text and `ftc_core::fault`.

mod command;
pub mod faults;
mod latency;
mod panda;

pub use command::{CommandError, InlineValues, JointCommand};
pub use latency::{LatencyHistogram, LatencyWindow};
pub use panda::{
    load_scenario, CommandOutcome, PandaSim, SimSettings, SteppingMode, REJECTION_WARN_HOLD,
};
