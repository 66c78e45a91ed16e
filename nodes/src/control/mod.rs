//! What a controller node does between `/joint_states` and the command
//! topic, shared by `/ik_baseline` and `/ppo_policy`.
//!
//! - [`mirrors`]: the input messages decoded into fixed-size mirrors
//!   (nothing allocates; names checked, non-finite values refused).
//! - [`History`]: the last few samples, looked up by stamp.
//! - [`ControlLoop`]: the controller between the messages and the command,
//!   without DDS (stamp matching, episode resets, controller switches,
//!   holding the arm on non-finite input).
//! - [`runtime`]: the subscriptions, the biased wait for the next input, the
//!   command publisher and the lockstep resend rule.
//! - [`node_main`]: the command line of a node binary.
//! - [`LoopStatus`]: the node's `controller` status on `/diagnostics`.
//! - [`Switchable`]: the policy and the IK modes behind one [`Controller`],
//!   switched between two ticks; [`SwapWorker`]: loads, checks and warms up
//!   a new policy off the control thread, and drops the old one there too.
//!
//! [`Controller`]: ftc_core::controller::Controller

mod cli;
mod control_loop;
mod diagnostics;
mod history;
pub mod mirrors;
pub mod runtime;
pub mod swap;
mod switchable;

pub use cli::{node_main, process_main};
pub use control_loop::{ArmSample, ControlLoop, Decision, DrawerSample};
pub use diagnostics::LoopStatus;
pub use history::{History, HISTORY};
pub use mirrors::{StatusSample, JOINTS};
pub use runtime::{CommandOutput, ControllerInputs, Dispatch, Handled, Input};
pub use swap::{Prepared, SwapError, SwapWorker};
pub use switchable::{Active, Switchable, CONTROLLER_CHOICES};
