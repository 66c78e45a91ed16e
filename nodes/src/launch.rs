//! Starting the ftc graph as separate node processes and following its
//! episode: what `ftc launch` and `ftc demo` run.
//!
//! [`launch`] starts the simulator (`panda_sim`) and a controller node (for
//! the IK modes `ik_baseline`, for a policy file `ppo_policy`) from a directory of node binaries, each with
//! `--ros-args -p ...`, on one DDS domain; subscribes an in-process node of
//! its own to `/panda_sim/episode_status`; shows a live one-line status on a
//! terminal; and stops every child (SIGINT, then SIGKILL after a grace
//! period) when the episode ends, when a child dies, on a stall, or when the
//! caller's [`ShutdownFlag`] is raised (Ctrl-C). The [`LaunchReport`] says
//! how it went; [`Outcome::exit_code`] maps it to the command's exit status.
//!
//! The children run in process groups of their own, so a terminal's Ctrl-C
//! reaches only the launcher, which stops them in order; on Linux they also
//! get SIGTERM should the launcher die without stopping them.

use std::{
    fmt::Write as _,
    fs::File,
    io::{IsTerminal as _, Write as _},
    net::UdpSocket,
    path::{Path, PathBuf},
    process::{Child, Command, ExitStatus, Stdio},
    time::{Duration, Instant},
};

use ftc_msgs::ftc_interfaces::{
    EpisodeStatus, FaultStatus, InjectFaultRequest, ResetEpisode, ResetEpisodeRequest,
    ResetEpisodeResponse,
};
use ros2_client::NodeOptions;

use crate::{env, names, qos, sim::JointCommand, RosError, RosNode, ShutdownFlag};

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
/// Wait between the end of an episode and the reset into the next one.
const SETTLE_BEFORE_RESET: Duration = Duration::from_millis(20);
/// Domains probed when none is given (the test harness uses 10 and up; the
/// launcher starts higher to keep out of its way).
const AUTO_DOMAINS: std::ops::RangeInclusive<u16> = 40..=env::DOMAIN_ID_MAX;

/// The IK modes the `ik_baseline` node runs: the names of
/// [`ftc_core::controller::IkMode::ALL`] (`ik_modes_are_the_cores`), as
/// its `mode` parameter accepts them.
pub const IK_MODES: [&str; 7] = [
    "ik",
    "ik-closed-loop",
    "ik-fault-aware",
    "ik-fault-aware-oracle",
    "ik-qp",
    "ik-qp-fault-aware",
    "ik-qp-fault-aware-oracle",
];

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
    /// `ik_baseline` in one of [`IK_MODES`].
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
        if IK_MODES.contains(&name) {
            return Ok(ControllerChoice::Ik(name.to_owned()));
        }
        Err(LaunchError::BadOption {
            option: "--controller",
            value: name.to_owned(),
            reason: format!("expected one of {IK_MODES:?} or a policy file (*.onnx)"),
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
        }
    }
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

/// Where node binaries are looked up: `FTC_BIN_DIR` if set, else the
/// directory of the running executable (`target/release/` for `ftc`).
pub fn default_bin_dir() -> Result<PathBuf, LaunchError> {
    if let Some(dir) = std::env::var_os(BIN_DIR_VAR).filter(|d| !d.is_empty()) {
        return Ok(PathBuf::from(dir));
    }
    let exe = std::env::current_exe().map_err(|e| LaunchError::Io {
        path: PathBuf::from("/proc/self/exe"),
        reason: e.to_string(),
    })?;
    Ok(exe
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".")))
}

/// The binaries a launch of `controller` needs, in `bin_dir`.
pub fn required_binaries(
    bin_dir: &Path,
    controller: &ControllerChoice,
) -> Result<Vec<PathBuf>, LaunchError> {
    let controller_bin = match controller {
        ControllerChoice::Ik(_) => IK_BINARY,
        ControllerChoice::Policy(_) => POLICY_BINARY,
    };
    Ok(vec![bin_dir.join(controller_bin), bin_dir.join(SIM_BINARY)])
}

/// Fails with [`LaunchError::MissingBinary`] on the first binary of
/// `controller`'s graph missing from `bin_dir`, and with
/// [`LaunchError::BadOption`] on a policy file that is not there.
pub fn check_binaries(bin_dir: &Path, controller: &ControllerChoice) -> Result<(), LaunchError> {
    if let ControllerChoice::Policy(p) = controller {
        if !p.is_file() {
            return Err(LaunchError::BadOption {
                option: "--controller",
                value: p.display().to_string(),
                reason: "no such policy file".into(),
            });
        }
    }
    for path in required_binaries(bin_dir, controller)? {
        if !path.is_file() {
            return Err(LaunchError::MissingBinary {
                path,
                hint: BUILD_HINT,
            });
        }
    }
    Ok(())
}

/// One child to start: binary and arguments.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChildSpec {
    /// Binary name, also the node's name.
    pub name: &'static str,
    /// Path of the binary.
    pub program: PathBuf,
    /// Its arguments (`--ros-args -p NAME:=VALUE ...`).
    pub args: Vec<String>,
}

/// The children of a launch, in start order: the controller first, so it
/// listens when the simulator publishes its first state.
pub fn plan_children(opts: &LaunchOptions) -> Result<Vec<ChildSpec>, LaunchError> {
    let param = |name: &str, value: &str| ["-p".to_owned(), format!("{name}:={value}")];
    let mut controller_args = vec!["--ros-args".to_owned()];
    let controller_bin = match &opts.controller {
        ControllerChoice::Ik(mode) => {
            controller_args.extend(param("mode", mode));
            IK_BINARY
        }
        ControllerChoice::Policy(p) => {
            // Absolute, so the node finds it whatever its working directory.
            let path = std::path::absolute(p).map_err(|e| LaunchError::Io {
                path: p.clone(),
                reason: e.to_string(),
            })?;
            controller_args.extend(param(
                "policy_path",
                &quote_param(&path.display().to_string()),
            ));
            POLICY_BINARY
        }
    };
    let mut sim = vec!["--ros-args".to_owned()];
    sim.extend(param(
        crate::sim::params::STEPPING_MODE,
        opts.stepping.as_str(),
    ));
    sim.extend(param(
        crate::sim::params::SCENARIO,
        &quote_param(&opts.scenario),
    ));
    sim.extend(param(
        crate::sim::params::SEED,
        &crate::sim::params::seed_to_param(opts.seed).to_string(),
    ));
    let mut children = Vec::new();
    if let Some(bag) = &opts.record {
        // First, so that it hears the graph from its first message.
        let path = std::path::absolute(bag).map_err(|e| LaunchError::Io {
            path: bag.clone(),
            reason: e.to_string(),
        })?;
        let mut args = vec!["--ros-args".to_owned()];
        args.extend(param("output", &quote_param(&path.display().to_string())));
        children.push(ChildSpec {
            name: RECORDER_BINARY,
            program: opts.bin_dir.join(RECORDER_BINARY),
            args,
        });
    }
    children.extend([
        ChildSpec {
            name: controller_bin,
            program: opts.bin_dir.join(controller_bin),
            args: controller_args,
        },
        ChildSpec {
            name: SIM_BINARY,
            program: opts.bin_dir.join(SIM_BINARY),
            args: sim,
        },
    ]);
    Ok(children)
}

/// A string parameter value as `-p` reads it: quoted when it would
/// otherwise parse as a number or boolean.
fn quote_param(value: &str) -> String {
    match env::parse_param_value(value) {
        ros2_client::ParameterValue::String(s) if s == value => value.to_owned(),
        _ => format!("'{value}'"),
    }
}

/// A DDS domain held for the launch. An automatically chosen one is also
/// locked with the test harness's lock files, so concurrent launches and
/// tests keep to their own domains.
#[derive(Debug)]
pub struct DomainLease {
    /// The domain.
    pub domain_id: u16,
    _lock: Option<File>,
}

/// The domain to run on. A free one is the first of 40..=101 (from the
/// given start) that no launch or test has locked and on which no DDS
/// participant of this host holds the first participant port.
/// Lock files live in `FTC_TEST_LOCK_DIR` (default: the temp dir), as the
/// test harness's do.
pub fn choose_domain(choice: DomainChoice) -> Result<DomainLease, LaunchError> {
    let lock_dir = std::env::var_os("FTC_TEST_LOCK_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    choose_domain_locked_in(choice, &lock_dir)
}

/// [`choose_domain`] with the lock files in `lock_dir`.
pub fn choose_domain_locked_in(
    choice: DomainChoice,
    lock_dir: &Path,
) -> Result<DomainLease, LaunchError> {
    let (fixed, start) = match choice {
        DomainChoice::Fixed(d) => (Some(d), *AUTO_DOMAINS.start()),
        DomainChoice::FromEnv => match std::env::var(env::DOMAIN_ID_VAR) {
            Ok(v) if !v.trim().is_empty() => {
                (Some(env::parse_domain_id(Some(&v))?), *AUTO_DOMAINS.start())
            }
            _ => (None, *AUTO_DOMAINS.start()),
        },
        DomainChoice::FreeFrom(d) => (None, d),
    };
    if let Some(domain_id) = fixed {
        if domain_id > env::DOMAIN_ID_MAX {
            return Err(LaunchError::BadOption {
                option: "--domain-id",
                value: domain_id.to_string(),
                reason: format!("out of range; use 0..={}", env::DOMAIN_ID_MAX),
            });
        }
        return Ok(DomainLease {
            domain_id,
            _lock: None,
        });
    }
    let (lo, hi) = (*AUTO_DOMAINS.start(), *AUTO_DOMAINS.end());
    let start = start.clamp(lo, hi);
    for domain_id in (start..=hi).chain(lo..start) {
        let Some(lock) = sys::try_lock(&lock_dir.join(format!("ftc-ros-domain-{domain_id}.lock")))
        else {
            continue;
        };
        if domain_looks_free(domain_id) {
            return Ok(DomainLease {
                domain_id,
                _lock: Some(lock),
            });
        }
    }
    Err(LaunchError::Domain {
        reason: format!(
            "every domain in {}..={} is locked or in use; give one with --domain-id",
            AUTO_DOMAINS.start(),
            AUTO_DOMAINS.end()
        ),
    })
}

/// Whether no DDS participant on this host uses `domain_id`: the first
/// participant's unicast discovery port (RTPS: 7400 + 250·d + 10) is free.
fn domain_looks_free(domain_id: u16) -> bool {
    let port = 7400 + 250 * domain_id + 10;
    UdpSocket::bind(("0.0.0.0", port)).is_ok()
}

/// Follows the episode from its statuses (pure logic, no DDS).
#[derive(Clone, Debug)]
pub struct EpisodeWatch {
    episode_steps: u32,
    first_episode: u32,
    episode: Option<u32>,
    last: Option<EpisodeStatus>,
}

impl EpisodeWatch {
    /// A watch of episodes `episode_steps` long.
    pub fn new(episode_steps: u32) -> Self {
        Self::from_episode(episode_steps, 0)
    }

    /// A watch that ignores the episodes before `first_episode` (those
    /// before a reset the launcher asked for).
    pub fn from_episode(episode_steps: u32, first_episode: u32) -> Self {
        Self {
            episode_steps,
            first_episode,
            episode: None,
            last: None,
        }
    }

    /// Takes the next status; `Some` once the episode has ended. The first
    /// status (of an episode from `first_episode` on) names the episode
    /// followed; a status of another episode means the simulator has moved
    /// on, and the followed one ended as its last status said.
    pub fn feed(&mut self, status: EpisodeStatus) -> Option<Outcome> {
        if status.episode < self.first_episode {
            return None;
        }
        let episode = *self.episode.get_or_insert(status.episode);
        if status.episode != episode {
            return Some(self.outcome_of_last().unwrap_or(Outcome::NotOpened));
        }
        self.last = Some(status);
        self.outcome_of_last()
    }

    fn outcome_of_last(&self) -> Option<Outcome> {
        let s = self.last.as_ref()?;
        if s.success {
            Some(Outcome::Opened {
                completion_time_s: if s.completion_time_s >= 0.0 {
                    s.completion_time_s
                } else {
                    s.time_s
                },
            })
        } else if s.step >= self.episode_steps || !s.reflex.is_empty() {
            // Out of time, or stopped by a reflex (the arm is held).
            Some(Outcome::NotOpened)
        } else {
            None
        }
    }

    /// The episode followed, once a status of it came.
    pub fn episode(&self) -> Option<u32> {
        self.episode
    }

    /// The last status of the followed episode.
    pub fn last(&self) -> Option<&EpisodeStatus> {
        self.last.as_ref()
    }
}

/// The live status line: `t = 1.23 s  step 74/500  drawer 0.112 m  faults: ...`.
pub fn status_line(out: &mut String, s: &EpisodeStatus, episode_steps: u32) {
    out.clear();
    let _ = write!(
        out,
        "t = {:5.2} s  step {:3}/{episode_steps}  drawer {:.3} m",
        s.time_s,
        s.step,
        millimetres(s.drawer_opening_m)
    );
    if s.success {
        let _ = write!(out, " OPEN at {:.2} s", s.completion_time_s);
    }
    out.push_str("  faults: ");
    describe_faults(out, &s.faults);
    if s.held_by_watchdog {
        out.push_str("  [held by watchdog]");
    }
    if !s.reflex.is_empty() {
        let _ = write!(out, "  [{}]", s.reflex);
    }
}

/// `x` rounded to 0.1 mm, without the `-0.000` of a closed drawer resting a
/// hair inside its stop.
pub fn millimetres(x: f64) -> f64 {
    let r = (x * 1e4).round() / 1e4;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// `panda_joint3 stuck_at 0.00 (active)`, comma-separated, or `none`.
pub fn describe_faults(out: &mut String, faults: &[FaultStatus]) {
    if faults.is_empty() {
        out.push_str("none");
    }
    for (i, f) in faults.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let _ = write!(out, "{} {}", f.joint, f.model);
        // The models with a value (a stuck angle, an effort scale).
        if f.model == InjectFaultRequest::MODEL_STUCK_AT
            || f.model == InjectFaultRequest::MODEL_WEAK
        {
            let _ = write!(out, " {:.2}", f.value);
        }
        out.push_str(if f.active { " (active)" } else { " (inactive)" });
    }
}

/// A started child, stopped on drop if still running.
struct Running {
    spec: ChildSpec,
    child: Child,
    stderr_log: PathBuf,
    report: Option<ChildReport>,
}

/// The children of one launch; dropping it stops those still running.
struct Children {
    running: Vec<Running>,
    grace: Duration,
}

impl Children {
    fn spawn(
        specs: Vec<ChildSpec>,
        domain_id: u16,
        log_dir: &Path,
        grace: Duration,
    ) -> Result<Self, LaunchError> {
        let mut children = Children {
            running: Vec::new(),
            grace,
        };
        for spec in specs {
            let log = |ext: &str| {
                let path = log_dir.join(format!("{}.{ext}", spec.name));
                File::create(&path)
                    .map(|f| (f, path.clone()))
                    .map_err(|e| LaunchError::Io {
                        path,
                        reason: e.to_string(),
                    })
            };
            let (out, _) = log("stdout")?;
            let (err, stderr_log) = log("stderr")?;
            let mut cmd = Command::new(&spec.program);
            cmd.args(&spec.args)
                .env(env::DOMAIN_ID_VAR, domain_id.to_string())
                .stdin(Stdio::null())
                .stdout(out)
                .stderr(err);
            if std::env::var_os("ROS_DISTRO").is_none() {
                cmd.env("ROS_DISTRO", "jazzy");
            }
            if std::env::var_os("RUST_LOG").is_none() {
                cmd.env("RUST_LOG", "warn");
            }
            sys::own_group_and_parent_death_signal(&mut cmd);
            let child = cmd.spawn().map_err(|e| LaunchError::Spawn {
                program: spec.program.clone(),
                reason: e.to_string(),
            })?;
            children.running.push(Running {
                spec,
                child,
                stderr_log,
                report: None,
            });
        }
        Ok(children)
    }

    /// The first child that has exited, as an error.
    fn check_alive(&mut self) -> Result<(), LaunchError> {
        for r in &mut self.running {
            if let Ok(Some(status)) = r.child.try_wait() {
                return Err(LaunchError::ChildExited {
                    name: r.spec.name.to_owned(),
                    pid: r.child.id(),
                    status: status.to_string(),
                    stderr_tail: tail(&r.stderr_log, 2000),
                });
            }
        }
        Ok(())
    }

    fn pids(&self) -> Vec<(&'static str, u32)> {
        self.running
            .iter()
            .map(|r| (r.spec.name, r.child.id()))
            .collect()
    }

    /// SIGINT to every child still running, then SIGKILL to those still
    /// there after the grace period; waits for all.
    fn stop(&mut self) -> Vec<ChildReport> {
        for r in &mut self.running {
            if r.report.is_none() && matches!(r.child.try_wait(), Ok(None)) {
                sys::interrupt(r.child.id());
            }
        }
        let deadline = Instant::now() + self.grace;
        loop {
            let mut waiting = false;
            for r in &mut self.running {
                if r.report.is_some() {
                    continue;
                }
                match r.child.try_wait() {
                    Ok(Some(status)) => r.report = Some(report(r, Some(status), false)),
                    Ok(None) if Instant::now() >= deadline => {
                        let _ = r.child.kill();
                        let status = r.child.wait().ok();
                        r.report = Some(report(r, status, true));
                    }
                    Ok(None) => waiting = true,
                    Err(_) => r.report = Some(report(r, None, false)),
                }
            }
            if !waiting {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        self.running
            .iter()
            .filter_map(|r| r.report.clone())
            .collect()
    }
}

fn report(r: &Running, exit: Option<ExitStatus>, killed: bool) -> ChildReport {
    ChildReport {
        name: r.spec.name.to_owned(),
        pid: r.child.id(),
        exit,
        killed,
        stderr_log: r.stderr_log.clone(),
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The last `max` bytes of a log file, or a note that it is empty.
fn tail(path: &Path, max: usize) -> String {
    let text = std::fs::read(path).unwrap_or_default();
    let start = text.len().saturating_sub(max);
    let s = String::from_utf8_lossy(&text[start..])
        .trim_end()
        .to_owned();
    if s.is_empty() {
        "(empty)".into()
    } else {
        s
    }
}

/// The terminal's live line (stderr), drawn at most every 50 ms.
struct LiveLine {
    enabled: bool,
    drawn: bool,
    last: Option<Instant>,
    text: String,
}

impl LiveLine {
    fn new(enabled: bool) -> Self {
        Self {
            enabled: enabled && std::io::stderr().is_terminal(),
            drawn: false,
            last: None,
            text: String::with_capacity(160),
        }
    }

    fn draw(&mut self, s: &EpisodeStatus, episode_steps: u32, force: bool) {
        if !self.enabled {
            return;
        }
        let now = Instant::now();
        if !force
            && self
                .last
                .is_some_and(|t| now - t < Duration::from_millis(50))
        {
            return;
        }
        self.last = Some(now);
        status_line(&mut self.text, s, episode_steps);
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r{}\x1b[K", self.text);
        let _ = err.flush();
        self.drawn = true;
    }

    fn finish(&mut self) {
        if self.drawn {
            let _ = writeln!(std::io::stderr());
            self.drawn = false;
        }
    }
}

/// Runs one episode of the graph described by `opts` and stops it. Raising
/// `shutdown` (the caller's Ctrl-C handler) stops it early with
/// [`Outcome::Interrupted`]. Prints the children's pids on stderr when they
/// start (`ftc launch: started panda_sim (pid N) ...`).
pub fn launch(opts: &LaunchOptions, shutdown: &ShutdownFlag) -> Result<LaunchReport, LaunchError> {
    check_binaries(&opts.bin_dir, &opts.controller)?;
    if let Some(bag) = &opts.record {
        let path = opts.bin_dir.join(RECORDER_BINARY);
        if !path.is_file() {
            return Err(LaunchError::MissingBinary {
                path,
                hint: BUILD_HINT,
            });
        }
        if bag.exists() {
            return Err(LaunchError::BadOption {
                option: "--record",
                value: bag.display().to_string(),
                reason: "exists already; a bag is never overwritten".into(),
            });
        }
    }
    let specs = plan_children(opts)?;
    let lease = choose_domain(opts.domain)?;
    let domain_id = lease.domain_id;
    let (log_dir, temporary_logs) = match &opts.log_dir {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!(
                "ftc-launch-{}-{domain_id}-{}",
                std::process::id(),
                opts.seed
            )),
            true,
        ),
    };
    std::fs::create_dir_all(&log_dir).map_err(|e| LaunchError::Io {
        path: log_dir.clone(),
        reason: e.to_string(),
    })?;

    // Our own node first, so that it listens before the simulator starts.
    // Best effort: a reliable reader shares the simulator's send window with
    // the controller, and an observer must never make the controller miss a
    // status. A missed status costs nothing here: the end of an episode
    // persists in every later status (the simulator holds until a reset).
    let mut node = RosNode::new(domain_id, "/", LAUNCH_NODE, NodeOptions::new())?;
    let statuses =
        node.subscription::<EpisodeStatus>(names::panda_sim::EPISODE_STATUS, &qos::sensor_data())?;
    // Realtime: the simulator steps from its start, commands or not. Once
    // the controller drives it, the episode is started again (same seed), so
    // that the one followed is the controller's from its first step.
    // (In lockstep nothing steps before the first command: no reset, and no
    // extra reader of the commands to slow the loop.)
    let mut reset_pending = opts.stepping == Stepping::Realtime;
    let commands = match reset_pending {
        true => Some(
            node.subscription::<JointCommand>(names::panda_sim::COMMANDS, &qos::sensor_data())?,
        ),
        false => None,
    };
    let reset = node.client::<ResetEpisode>(names::panda_sim::RESET_EPISODE)?;
    node.start_spinner()?;

    let mut children = Children::spawn(specs, domain_id, &log_dir, opts.stop_grace)?;
    {
        let mut line = String::from("ftc launch: domain ");
        let _ = write!(line, "{domain_id}");
        for (name, pid) in children.pids() {
            let _ = write!(line, ", started {name} (pid {pid})");
        }
        eprintln!("{line}; logs in {}", log_dir.display());
    }

    let mut watch = EpisodeWatch::new(opts.episode_steps);
    let mut spec = EpisodeSpec {
        scenario: opts.scenario.clone(),
        seed: opts.seed,
    };
    let mut results: Vec<EpisodeResult> = Vec::with_capacity(1 + opts.next_episodes.len());
    // Steps of the episodes ended before the one followed now.
    let mut steps_before = 0_u32;
    let mut live = LiveLine::new(opts.live_status);
    let started = Instant::now();
    let mut first_status: Option<Instant> = None;
    // When the first step past 0 of the followed episode was seen, and its step.
    let mut episode_start: Option<(Instant, u32)> = None;
    let mut latest_episode: Option<u32> = None;
    let mut last_progress = Instant::now();
    let mut last_step: Option<u32> = None;
    let mut received = 0_u64;
    let stream = statuses.async_stream();
    let mut stream = std::pin::pin!(stream);

    let result: Result<Outcome, LaunchError> = loop {
        if shutdown.requested() {
            break Ok(Outcome::Interrupted);
        }
        if let Err(e) = children.check_alive() {
            break Err(e);
        }
        let next = smol::block_on(smol::future::or(
            async { Some(smol::stream::StreamExt::next(&mut stream).await) },
            async {
                smol::Timer::after(Duration::from_millis(50)).await;
                None
            },
        ));
        match next {
            Some(Some(Ok((status, _info)))) => {
                received += 1;
                first_status.get_or_insert_with(Instant::now);
                latest_episode = Some(status.episode);
                if last_step != Some(status.step) {
                    last_step = Some(status.step);
                    last_progress = Instant::now();
                }
                live.draw(&status, opts.episode_steps, false);
                let step = status.step;
                let outcome = watch.feed(status);
                if watch.episode().is_some() && step > 0 {
                    episode_start.get_or_insert_with(|| (Instant::now(), step));
                }
                if let Some(outcome) = outcome {
                    let last = watch.last().cloned();
                    let ended = watch.episode().unwrap_or(0);
                    results.push(EpisodeResult {
                        spec: spec.clone(),
                        outcome,
                        last_status: last,
                    });
                    let Some(next) = opts.next_episodes.get(results.len() - 1) else {
                        break Ok(outcome);
                    };
                    steps_before += results
                        .last()
                        .and_then(|r| r.last_status.as_ref())
                        .map_or(0, |s| s.step);
                    // The controller's answer to the last state is on its
                    // way; let it land (the simulator ignores it: the
                    // episode is over) before the next episode starts.
                    std::thread::sleep(SETTLE_BEFORE_RESET);
                    if let Err(reason) = reset_episode(&node, &reset, next.seed, &next.scenario) {
                        break Err(LaunchError::Reset {
                            scenario: next.scenario.clone(),
                            seed: next.seed,
                            reason,
                        });
                    }
                    spec = next.clone();
                    watch = EpisodeWatch::from_episode(opts.episode_steps, ended + 1);
                    last_progress = Instant::now();
                }
            }
            Some(Some(Err(e))) => log::warn!("bad episode status: {e}"),
            Some(None) => {
                break Err(LaunchError::Ros(RosError::Create {
                    what: "episode status stream".into(),
                    reason: "ended".into(),
                }))
            }
            None => {}
        }
        let commanded = commands
            .as_ref()
            .is_some_and(|c| matches!(c.take(), Ok(Some(_))));
        if reset_pending && commanded {
            if let Some(current) = latest_episode {
                reset_pending = false;
                match reset_episode(&node, &reset, opts.seed, "") {
                    Ok(()) => {
                        watch = EpisodeWatch::from_episode(opts.episode_steps, current + 1);
                        episode_start = None;
                    }
                    Err(e) => log::warn!("could not restart the episode once the controller ran ({e}); following the running one"),
                }
            }
        }
        if first_status.is_none() && started.elapsed() > opts.startup_timeout {
            break Err(LaunchError::NoStatus {
                topic: names::panda_sim::EPISODE_STATUS,
                waited_s: started.elapsed().as_secs_f64(),
                domain_id,
                log_dir: log_dir.clone(),
            });
        }
        if first_status.is_some() && last_progress.elapsed() > opts.stall_timeout {
            break Err(LaunchError::Stalled {
                step: last_step.unwrap_or(0),
                waited_s: last_progress.elapsed().as_secs_f64(),
                log_dir: log_dir.clone(),
            });
        }
    };
    // Steps of all episodes followed: those before the one followed last,
    // plus its own (ended, or cut short by an error or Ctrl-C).
    let total_steps = steps_before + watch.last().map_or(0, |l| l.step);
    let (episode_wall, timed_steps) = match episode_start {
        Some((t, first)) if total_steps > 0 => (t.elapsed(), total_steps.saturating_sub(first)),
        _ => (Duration::ZERO, 0),
    };
    if let Some(s) = watch.last() {
        live.draw(s, opts.episode_steps, true);
    }
    live.finish();
    let child_reports = children.stop();
    drop(node);
    drop(lease);

    let outcome = result?;
    let clean = child_reports.iter().all(|c| !c.killed);
    if temporary_logs && clean {
        let _ = std::fs::remove_dir_all(&log_dir);
    }
    Ok(LaunchReport {
        outcome,
        episodes: results,
        domain_id,
        last_status: watch.last().cloned(),
        statuses_received: received,
        episode_wall,
        timed_steps,
        children: child_reports,
        log_dir,
    })
}

/// Asks the simulator for a new episode with `seed` in `scenario` (empty:
/// the same scenario).
fn reset_episode(
    node: &RosNode,
    client: &ros2_client::Client<ResetEpisodeRequest, ResetEpisodeResponse>,
    seed: u64,
    scenario: &str,
) -> Result<(), String> {
    let call = async {
        client.wait_for_service(node.node()).await;
        let req = ResetEpisodeRequest {
            seed,
            scenario: scenario.to_owned(),
        };
        match client.async_call_service(req).await {
            Ok(r) if r.success => Ok(()),
            Ok(r) => Err(r.message),
            Err(e) => Err(format!("{e:?}")),
        }
    };
    smol::block_on(smol::future::or(call, async {
        smol::Timer::after(Duration::from_secs(5)).await;
        Err("no answer from /panda_sim/reset_episode within 5 s".into())
    }))
}

/// The few POSIX calls the launcher needs, declared here rather than
/// pulling in a crate for them.
#[cfg(unix)]
mod sys {
    use std::{fs::File, os::unix::process::CommandExt as _, path::Path, process::Command};

    use rustix::process::{kill_process, Pid, Signal};

    /// Sends SIGINT to `pid` (a stale or invalid pid is ignored).
    pub fn interrupt(pid: u32) {
        if let Some(pid) = i32::try_from(pid).ok().and_then(Pid::from_raw) {
            let _ = kill_process(pid, Signal::INT);
        }
    }

    /// An exclusive lock on `path` (created if needed), or `None` if some
    /// other process holds it. The lock goes with the file.
    pub fn try_lock(path: &Path) -> Option<File> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(path)
            .ok()?;
        rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive).ok()?;
        Some(file)
    }

    /// Starts the child in a process group of its own (a terminal's Ctrl-C
    /// goes to the launcher only) and, on Linux, has it sent SIGTERM if the
    /// launcher dies first.
    pub fn own_group_and_parent_death_signal(cmd: &mut Command) {
        cmd.process_group(0);
        #[cfg(target_os = "linux")]
        // SAFETY: the closure makes one prctl(2) system call, which is
        // async-signal-safe, as pre_exec requires.
        unsafe {
            cmd.pre_exec(|| {
                rustix::process::set_parent_process_death_signal(Some(Signal::TERM))?;
                Ok(())
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ik_modes_are_the_cores() {
        let core: Vec<&str> = ftc_core::controller::IkMode::ALL
            .iter()
            .map(|m| m.name())
            .collect();
        assert_eq!(IK_MODES.to_vec(), core);
    }

    fn status(episode: u32, step: u32, success: bool) -> EpisodeStatus {
        EpisodeStatus {
            episode,
            step,
            time_s: f64::from(step) / 60.0,
            success,
            completion_time_s: if success {
                f64::from(step) / 60.0
            } else {
                EpisodeStatus::NOT_COMPLETED
            },
            ..EpisodeStatus::default()
        }
    }

    #[test]
    fn an_episode_ends_on_success_on_timeout_or_when_the_sim_moves_on() {
        let mut w = EpisodeWatch::new(500);
        assert_eq!(w.feed(status(3, 0, false)), None);
        assert_eq!(w.feed(status(3, 100, false)), None);
        assert_eq!(
            w.feed(status(3, 212, true)),
            Some(Outcome::Opened {
                completion_time_s: 212.0 / 60.0
            })
        );

        let mut w = EpisodeWatch::new(500);
        w.feed(status(0, 499, false));
        assert_eq!(w.feed(status(0, 500, false)), Some(Outcome::NotOpened));

        let mut w = EpisodeWatch::new(500);
        w.feed(status(0, 300, false));
        assert_eq!(w.feed(status(1, 0, false)), Some(Outcome::NotOpened));
        assert_eq!(w.last().unwrap().step, 300);

        // After a reset the launcher asked for, earlier episodes do not count.
        let mut w = EpisodeWatch::from_episode(500, 1);
        assert_eq!(w.feed(status(0, 600, false)), None);
        assert_eq!(w.episode(), None);
        assert_eq!(w.feed(status(1, 3, false)), None);
        assert_eq!(w.episode(), Some(1));
    }

    #[test]
    fn an_episode_stopped_by_a_reflex_ends_there_not_opened() {
        let mut w = EpisodeWatch::new(500);
        assert_eq!(w.feed(status(0, 19, false)), None);
        let mut s = status(0, 20, false);
        s.reflex = "reflex: joint_velocity_violation panda_joint4 at 0.33 s".into();
        assert_eq!(w.feed(s), Some(Outcome::NotOpened));
    }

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

    #[test]
    fn children_get_their_parameters_as_ros_args() {
        let mut opts = LaunchOptions::new(
            PathBuf::from("/opt/ftc/bin"),
            ControllerChoice::parse("ik-fault-aware").unwrap(),
            "permanent",
            7,
        );
        opts.stepping = Stepping::Lockstep;
        let specs = plan_children(&opts).unwrap();
        assert_eq!(specs[0].name, "ik_baseline");
        assert_eq!(specs[0].program, Path::new("/opt/ftc/bin/ik_baseline"));
        assert_eq!(specs[0].args, ["--ros-args", "-p", "mode:=ik-fault-aware"]);
        assert_eq!(specs[1].name, "panda_sim");
        assert_eq!(
            specs[1].args,
            [
                "--ros-args",
                "-p",
                "stepping_mode:=lockstep",
                "-p",
                "scenario:=permanent",
                "-p",
                "seed:=7"
            ]
        );
        // A policy runs in ppo_policy, its file given as an absolute path.
        opts.controller = ControllerChoice::parse("policies/default.onnx").unwrap();
        let specs_p = plan_children(&opts).unwrap();
        assert_eq!(specs_p[0].name, "ppo_policy");
        assert_eq!(specs_p[0].program, Path::new("/opt/ftc/bin/ppo_policy"));
        let arg = &specs_p[0].args[2];
        assert!(
            arg.starts_with("policy_path:=/") && arg.ends_with("policies/default.onnx"),
            "{arg}"
        );
        assert_eq!(specs_p[1], specs[1]);
        // The node's own parser reads them back.
        let (_, ros) = env::RosArgs::split(
            std::iter::once("panda_sim".to_owned()).chain(specs[1].args.iter().cloned()),
        )
        .unwrap();
        assert_eq!(ros.parameters.len(), 3);
    }

    #[test]
    fn a_scenario_that_looks_like_a_number_stays_a_string() {
        assert_eq!(quote_param("permanent"), "permanent");
        assert_eq!(quote_param("42"), "'42'");
        assert_eq!(quote_param("true"), "'true'");
        assert_eq!(quote_param("/tmp/s.yaml"), "/tmp/s.yaml");
        assert_eq!(
            env::parse_param_value(&quote_param("42")),
            ros2_client::ParameterValue::String("42".into())
        );
    }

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

    #[test]
    fn the_status_line_shows_time_opening_and_faults() {
        let mut s = status(0, 74, false);
        s.drawer_opening_m = 0.1123;
        s.faults.push(FaultStatus {
            joint: "panda_joint3".into(),
            model: "stuck_at".into(),
            value: 0.0,
            schedule: "always".into(),
            active: true,
            ..FaultStatus::default()
        });
        let mut line = String::new();
        status_line(&mut line, &s, 500);
        assert!(line.contains("t =  1.23 s"), "{line}");
        assert!(line.contains("step  74/500"), "{line}");
        assert!(line.contains("drawer 0.112 m"), "{line}");
        assert!(
            line.contains("panda_joint3 stuck_at 0.00 (active)"),
            "{line}"
        );
        let mut closed = status(0, 0, false);
        closed.drawer_opening_m = -1e-6;
        status_line(&mut line, &closed, 500);
        assert!(line.ends_with("faults: none"), "{line}");
        assert!(line.contains("drawer 0.000 m"), "{line}");
    }

    #[test]
    fn an_explicit_domain_is_taken_and_checked() {
        assert_eq!(
            choose_domain(DomainChoice::Fixed(42)).unwrap().domain_id,
            42
        );
        assert!(choose_domain(DomainChoice::Fixed(150)).is_err());
    }

    #[test]
    fn free_domains_are_distinct_while_held() {
        let dir = std::env::temp_dir().join(format!("ftc-launch-domains-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = choose_domain_locked_in(DomainChoice::FreeFrom(90), &dir).unwrap();
        let b = choose_domain_locked_in(DomainChoice::FreeFrom(90), &dir).unwrap();
        assert!(a.domain_id >= 90 && b.domain_id != a.domain_id);
        let c = choose_domain_locked_in(DomainChoice::FreeFrom(200), &dir).unwrap();
        assert!(AUTO_DOMAINS.contains(&c.domain_id));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_automatic_domain_is_locked_while_held() {
        let dir = std::env::temp_dir().join(format!("ftc-launch-locks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.lock");
        let held = sys::try_lock(&path).expect("first lock");
        assert!(sys::try_lock(&path).is_none(), "a second lock must fail");
        drop(held);
        assert!(sys::try_lock(&path).is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
