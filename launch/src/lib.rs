//! Starting the ftc graph as separate node processes and following its
//! episodes: what `ftc launch`, `ftc demo` and `ftc eval --graph` run.
//!
//! [`launch`] starts the simulator (`panda_sim`) and a controller node (for
//! the IK modes `ik_baseline`, for a policy file `ppo_policy`) from a
//! directory of node binaries, each with `--ros-args -p ...`, on one DDS
//! domain; subscribes an in-process node of its own to
//! `/panda_sim/episode_status`; shows a live one-line status on a terminal;
//! and stops every child (SIGINT, then SIGKILL after a grace period) when the
//! episodes end, when a child dies, on a stall, or when the caller's
//! [`ShutdownFlag`](ftc_ros::ShutdownFlag) is raised (Ctrl-C). The
//! [`LaunchReport`] says how it went; [`Outcome::exit_code`] maps it to the
//! command's exit status.
//!
//! The children run in process groups of their own, so a terminal's Ctrl-C
//! reaches only the launcher, which stops them in order; on Linux they also
//! get SIGTERM should the launcher die without stopping them.
//!
//! One concern a module:
//! - [`options`]: what to launch ([`LaunchOptions`], [`ControllerChoice`]);
//! - [`plan`]: which binaries start, with which ROS arguments;
//! - [`lease`]: the DDS domain held for the launch;
//! - [`children`]: the child processes, started and stopped;
//! - [`watch`]: an episode followed from its statuses, and the status line;
//! - [`live`]: the terminal's live line;
//! - [`report`]: how a launch ended ([`LaunchReport`], [`LaunchError`]);
//! - [`run`]: the launch itself.
#![warn(missing_docs)]

pub mod children;
pub mod lease;
pub mod live;
pub mod options;
pub mod plan;
pub mod report;
pub mod run;
#[cfg(unix)]
mod sys;
pub mod watch;

pub use lease::{choose_domain, choose_domain_locked_in, DomainLease};
pub use options::{ControllerChoice, DomainChoice, EpisodeSpec, LaunchOptions, Stepping};
pub use plan::{check_binaries, default_bin_dir, plan_children, required_binaries, ChildSpec};
pub use report::{ChildReport, EpisodeResult, LaunchError, LaunchReport, Outcome};
pub use run::launch;
pub use watch::{describe_faults, millimetres, status_line, EpisodeWatch};

/// File name of the simulator node's binary.
pub const SIM_BINARY: &str = "panda_sim";
/// File name of the IK baseline node's binary.
pub const IK_BINARY: &str = "ik_baseline";
/// File name of the policy node's binary.
pub const POLICY_BINARY: &str = "ppo_policy";
/// File name of the recorder node's binary (crate ftc-record).
pub const RECORDER_BINARY: &str = "ftc_recorder";
/// Name of the launcher's own node.
pub const LAUNCH_NODE: &str = "ftc_launch";
/// Environment variable that overrides where node binaries are looked up.
pub const BIN_DIR_VAR: &str = "FTC_BIN_DIR";
/// What to tell a user whose node binaries are missing.
pub const BUILD_HINT: &str = "build them with `cargo build --release --bins`";
/// Exit status of a launch stopped by Ctrl-C (128 + SIGINT, as shells do).
pub const EXIT_INTERRUPTED: i32 = 130;
/// Exit status of a launch that failed (a child died, no status came, ...).
pub const EXIT_ERROR: i32 = 2;
