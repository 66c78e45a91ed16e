//! What to launch: the controller, the scenario and seed, how the
//! simulator steps, the domain, the episodes after the first, the timeouts.

use std::{path::PathBuf, time::Duration};

use ftc_core::controller::IkMode;
use ftc_msgs::ftc_interfaces::EpisodeStatus;

use crate::LaunchError;

/// How the simulator steps (its `stepping_mode` parameter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stepping {
    /// On the wall clock at the control rate, commands or not.
    Realtime,
    /// One step per command received: as fast as the graph goes, and the
    /// same episode as in-process for the same seed.
    Lockstep,
}

impl Stepping {
    /// The parameter value.
    pub fn as_str(self) -> &'static str {
        match self {
            Stepping::Realtime => EpisodeStatus::REALTIME,
            Stepping::Lockstep => EpisodeStatus::LOCKSTEP,
        }
    }
}

/// Which DDS domain the graph runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DomainChoice {
    /// `ROS_DOMAIN_ID` if set, else a free one.
    FromEnv,
    /// This one.
    Fixed(u16),
    /// A free one, searching from this domain up (then from the lowest
    /// automatic one), whatever `ROS_DOMAIN_ID` says.
    FreeFrom(u16),
}

/// Which controller node runs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ControllerChoice {
    /// `ik_baseline` in one of the [`IkMode::NAMES`].
    Ik(String),
    /// A trained policy file (`*.onnx`), run by `ppo_policy`.
    Policy(PathBuf),
}

impl ControllerChoice {
    /// `ik`, `ik-closed-loop`, ... or a policy file (`*.onnx`).
    pub fn parse(name: &str) -> Result<Self, LaunchError> {
        if name.ends_with(".onnx") {
            return Ok(ControllerChoice::Policy(PathBuf::from(name)));
        }
        if IkMode::NAMES.contains(&name) {
            return Ok(ControllerChoice::Ik(name.to_owned()));
        }
        Err(LaunchError::BadOption {
            option: "--controller",
            value: name.to_owned(),
            reason: format!(
                "expected one of {:?} or a policy file (*.onnx)",
                IkMode::NAMES
            ),
        })
    }

    /// The name shown to users.
    pub fn label(&self) -> String {
        match self {
            ControllerChoice::Ik(mode) => mode.clone(),
            ControllerChoice::Policy(p) => p.display().to_string(),
        }
    }
}

/// One more episode of a launch: started with `reset_episode` once the
/// previous one has ended, on the same running nodes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EpisodeSpec {
    /// Scenario: a built-in name or a scenario file.
    pub scenario: String,
    /// Reset seed.
    pub seed: u64,
}

/// What to launch and how to follow it.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// Directory holding the node binaries (see [`default_bin_dir`]).
    pub bin_dir: PathBuf,
    /// The controller node.
    pub controller: ControllerChoice,
    /// Scenario for the simulator: a built-in name or a scenario file.
    pub scenario: String,
    /// Seed of the episode.
    pub seed: u64,
    /// How the simulator steps.
    pub stepping: Stepping,
    /// The DDS domain.
    pub domain: DomainChoice,
    /// Control steps of a full episode (the task's `timing.episode_steps`):
    /// the episode has failed once a status reports this many.
    pub episode_steps: u32,
    /// How long to wait for the first episode status, wall clock.
    pub startup_timeout: Duration,
    /// How long the episode may go without a new step before it counts as
    /// stalled, wall clock.
    pub stall_timeout: Duration,
    /// How long children get to exit after SIGINT before SIGKILL.
    pub stop_grace: Duration,
    /// Where the children's stdout/stderr go; `None`: a directory in the
    /// temp dir, removed after a clean run.
    pub log_dir: Option<PathBuf>,
    /// Whether to draw the live status line (only ever on a terminal).
    pub live_status: bool,
    /// Episodes to run after the first (`scenario`, `seed`), one after the
    /// other on the same nodes, each started by `reset_episode` (resets are
    /// exact, so each is the in-process episode of its scenario and seed).
    pub next_episodes: Vec<EpisodeSpec>,
    /// Record the run into this rosbag2 bag directory (the `ftc_recorder`
    /// node, started first); `None`: no recording.
    pub record: Option<PathBuf>,
    /// The task file every node runs (their `task` parameter); `None`: the
    /// shipped one.
    pub task: Option<PathBuf>,
    /// Keep the graph up after the episodes (until the caller's shutdown
    /// flag, Ctrl-C), following every further episode that someone starts
    /// with `reset_episode` (`ros2 service call`, rclpy); no stall limit
    /// while none runs.
    pub keep_running: bool,
}

impl LaunchOptions {
    /// Options with the defaults: realtime, domain from the environment,
    /// 500-step episodes, 30 s to start, 10 s stall limit, 5 s grace.
    pub fn new(bin_dir: PathBuf, controller: ControllerChoice, scenario: &str, seed: u64) -> Self {
        Self {
            bin_dir,
            controller,
            scenario: scenario.to_owned(),
            seed,
            stepping: Stepping::Realtime,
            domain: DomainChoice::FromEnv,
            episode_steps: 500,
            startup_timeout: Duration::from_secs(30),
            stall_timeout: Duration::from_secs(10),
            stop_grace: Duration::from_secs(5),
            log_dir: None,
            live_status: true,
            next_episodes: Vec::new(),
            record: None,
            task: None,
            keep_running: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_binaries;

    #[test]
    fn unknown_controllers_and_missing_binaries_are_named() {
        let err = ControllerChoice::parse("ik-magic").unwrap_err().to_string();
        assert!(
            err.contains("ik-magic") && err.contains("ik-closed-loop"),
            "{err}"
        );
        let dir = std::env::temp_dir().join("ftc-launch-test-no-binaries");
        let err = check_binaries(&dir, &ControllerChoice::Ik("ik".into()))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ik_baseline") && err.contains("cargo build --release --bins"),
            "{err}"
        );
        let policy = ControllerChoice::parse("policies/best.onnx").unwrap();
        let err = check_binaries(&dir, &policy).unwrap_err().to_string();
        assert!(
            err.contains("policies/best.onnx") && err.contains("no such policy file"),
            "{err}"
        );
        let shipped = ftc_core::assets::assets_dir().join("../policies/default.onnx");
        let policy = ControllerChoice::Policy(shipped);
        let err = check_binaries(&dir, &policy).unwrap_err().to_string();
        assert!(err.contains("ppo_policy"), "{err}");
    }
}
