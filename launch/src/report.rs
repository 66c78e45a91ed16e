//! How a launch ended: each episode's outcome, the children's exits, and
//! the errors that stop a launch.

use std::{path::PathBuf, process::ExitStatus, time::Duration};

use ftc_msgs::ftc_interfaces::EpisodeStatus;
use ftc_ros::RosError;

use crate::{EpisodeSpec, EXIT_INTERRUPTED};

/// How one episode of a launch ended.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    /// Its scenario and seed.
    pub spec: EpisodeSpec,
    /// How it ended.
    pub outcome: Outcome,
    /// Its last status seen.
    pub last_status: Option<EpisodeStatus>,
}

/// How a launched episode ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// The drawer passed the success threshold.
    Opened {
        /// Simulated time of success, s.
        completion_time_s: f64,
    },
    /// The episode ran out of steps (or the simulator moved on to another
    /// episode) without success.
    NotOpened,
    /// Stopped by the caller (Ctrl-C) before the episode ended.
    Interrupted,
}

impl Outcome {
    /// The exit status of `ftc launch`: 0 opened, 1 not opened,
    /// [`EXIT_INTERRUPTED`] interrupted (errors are [`EXIT_ERROR`]).
    pub fn exit_code(self) -> i32 {
        match self {
            Outcome::Opened { .. } => 0,
            Outcome::NotOpened => 1,
            Outcome::Interrupted => EXIT_INTERRUPTED,
        }
    }
}

/// One child process, as it ended.
#[derive(Clone, Debug)]
pub struct ChildReport {
    /// Binary name (`panda_sim`, `ik_baseline`).
    pub name: String,
    /// Its process id.
    pub pid: u32,
    /// How it exited.
    pub exit: Option<ExitStatus>,
    /// Whether it had to be killed after the grace period.
    pub killed: bool,
    /// Its stderr log.
    pub stderr_log: PathBuf,
}

/// What a launch did.
#[derive(Clone, Debug)]
pub struct LaunchReport {
    /// How the (last) episode ended.
    pub outcome: Outcome,
    /// Every episode that ended, in order: the first, then
    /// [`LaunchOptions::next_episodes`].
    pub episodes: Vec<EpisodeResult>,
    /// The DDS domain the graph ran on.
    pub domain_id: u16,
    /// The last episode status received.
    pub last_status: Option<EpisodeStatus>,
    /// Episode statuses received.
    pub statuses_received: u64,
    /// Wall time from the first step of the episode seen (the first status
    /// past step 0) to its end.
    pub episode_wall: Duration,
    /// Steps taken in [`episode_wall`](Self::episode_wall).
    pub timed_steps: u32,
    /// The children, as they exited.
    pub children: Vec<ChildReport>,
    /// Where the children's logs are (gone if it was a temporary directory
    /// and the run was clean).
    pub log_dir: PathBuf,
}

impl LaunchReport {
    /// Control steps per wall-clock second over the episode (the graph's
    /// throughput in lockstep).
    pub fn steps_per_s(&self) -> Option<f64> {
        let secs = self.episode_wall.as_secs_f64();
        (secs > 0.0 && self.timed_steps > 0).then(|| f64::from(self.timed_steps) / secs)
    }
}

/// Why a launch failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A node binary is not where it should be.
    #[error("node binary {} not found ({hint})", path.display())]
    MissingBinary {
        /// Where it was looked for.
        path: PathBuf,
        /// How to get it.
        hint: &'static str,
    },
    /// An option value that cannot work.
    #[error("{option} {value:?}: {reason}")]
    BadOption {
        /// The option.
        option: &'static str,
        /// Its value.
        value: String,
        /// Why.
        reason: String,
    },
    /// No DDS domain could be used.
    #[error("no DDS domain available: {reason}")]
    Domain {
        /// Why.
        reason: String,
    },
    /// A child could not be started.
    #[error("could not start {}: {reason}", program.display())]
    Spawn {
        /// The binary.
        program: PathBuf,
        /// The OS error.
        reason: String,
    },
    /// A child exited while the episode ran.
    #[error("{name} (pid {pid}) exited during the episode ({status}); its stderr ends with:\n{stderr_tail}")]
    ChildExited {
        /// Binary name.
        name: String,
        /// Its pid.
        pid: u32,
        /// How it exited.
        status: String,
        /// The end of its stderr.
        stderr_tail: String,
    },
    /// No episode status came in time.
    #[error("no episode status on {topic} within {waited_s:.0} s (domain {domain_id}); logs in {}", log_dir.display())]
    NoStatus {
        /// The topic.
        topic: &'static str,
        /// How long it waited, s.
        waited_s: f64,
        /// The domain.
        domain_id: u16,
        /// The children's logs.
        log_dir: PathBuf,
    },
    /// The episode stopped advancing.
    #[error("the episode stalled at step {step} (no new step for {waited_s:.0} s); logs in {}", log_dir.display())]
    Stalled {
        /// Last step seen.
        step: u32,
        /// How long it waited, s.
        waited_s: f64,
        /// The children's logs.
        log_dir: PathBuf,
    },
    /// The simulator refused (or did not answer) the reset into the next episode.
    #[error("could not start the next episode (scenario {scenario:?}, seed {seed}): {reason}")]
    Reset {
        /// The next episode's scenario.
        scenario: String,
        /// Its seed.
        seed: u64,
        /// Why.
        reason: String,
    },
    /// The launcher's own ROS node failed.
    #[error(transparent)]
    Ros(#[from] RosError),
    /// A file or directory could not be used.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_map_to_exit_codes() {
        assert_eq!(
            Outcome::Opened {
                completion_time_s: 1.0
            }
            .exit_code(),
            0
        );
        assert_eq!(Outcome::NotOpened.exit_code(), 1);
        assert_eq!(Outcome::Interrupted.exit_code(), 130);
    }
}
