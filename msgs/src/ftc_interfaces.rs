//! `ftc_interfaces`: the project's own messages and services.
//!
//! Their ROS definitions are the files in `msgs/ftc_interfaces/msg` and
//! `msgs/ftc_interfaces/srv`; the test `msg_files_match_structs` checks that
//! each struct has the fields of its file, in the same order, with matching
//! types, and the same constants.

use serde::{Deserialize, Serialize};

use crate::{builtin_interfaces::Time, ros_message, ros_service, std_msgs::Header};

/// `ftc_interfaces/FaultStatus`: one fault configured on a joint driver.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultStatus {
    /// Joint name, e.g. `"panda_joint3"`.
    pub joint: String,
    /// Fault model, one of [`InjectFaultRequest::MODELS`].
    pub model: String,
    /// Model parameter: target in rad (m for a finger) for `stuck_at`, effort
    /// factor in [0, 1] for `weak`; unused otherwise.
    pub value: f64,
    /// Schedule, one of [`InjectFaultRequest::SCHEDULES`].
    pub schedule: String,
    /// Switch step of `first_half` / `second_half`, first step of `window`,
    /// earliest onset step of `onset`; 0 where unused.
    pub start_step: u32,
    /// Last step (exclusive) of `window`, latest onset step of `onset`; 0
    /// otherwise.
    pub end_step: u32,
    /// Whether the fault acts on the joint at the current step.
    pub active: bool,
}
ros_message!(FaultStatus, "ftc_interfaces", "FaultStatus");

/// `ftc_interfaces/EpisodeStatus`: state of the current episode, published by
/// `/panda_sim` every policy step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStatus {
    /// Stamp: simulation time of this step; `frame_id` empty.
    pub header: Header,
    /// Episode counter since the node started (0 for the first).
    pub episode: u32,
    /// Policy steps taken in this episode.
    pub step: u32,
    /// Simulated time since the episode began, in s.
    pub time_s: f64,
    /// Drawer joint position (how far it is open), in m.
    pub drawer_opening_m: f64,
    /// Drawer joint velocity, in m/s.
    pub drawer_velocity_mps: f64,
    /// Whether the drawer has passed the success threshold in this episode.
    pub success: bool,
    /// Simulated time at which success was reached, in s; negative
    /// ([`EpisodeStatus::NOT_COMPLETED`]) until then.
    pub completion_time_s: f64,
    /// Name of the loaded scenario.
    pub scenario: String,
    /// Seed the episode was reset with.
    pub seed: u64,
    /// [`EpisodeStatus::REALTIME`] or [`EpisodeStatus::LOCKSTEP`].
    pub stepping_mode: String,
    /// Whether the command watchdog holds the arm where it is (every joint
    /// at its current position; no fresh command in time).
    pub held_by_watchdog: bool,
    /// Every configured fault, with whether it acts at this step.
    pub faults: Vec<FaultStatus>,
    /// The reflex that stopped the arm and ended the episode as failed
    /// (e.g. `reflex: joint_velocity_violation panda_joint5 at 0.42 s (…)`);
    /// empty while there is none.
    pub reflex: String,
}
ros_message!(EpisodeStatus, "ftc_interfaces", "EpisodeStatus");

impl EpisodeStatus {
    /// `completion_time_s` of an episode that has not succeeded (yet).
    pub const NOT_COMPLETED: f64 = -1.0;
    /// `stepping_mode`: the simulation steps on its own (wall) clock.
    pub const REALTIME: &'static str = "realtime";
    /// `stepping_mode`: the simulation takes one step per command.
    pub const LOCKSTEP: &'static str = "lockstep";
    /// Every valid `stepping_mode`.
    pub const STEPPING_MODES: [&'static str; 2] = [Self::REALTIME, Self::LOCKSTEP];
}

/// `ftc_interfaces/ActivePolicy`: the policy the controller runs now.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActivePolicy {
    /// Path of the loaded policy file (ONNX).
    pub path: String,
    /// Hash of the file's content (`"sha256:<hex>"`).
    pub content_hash: String,
    /// Version of the observation/action contract in the policy's metadata.
    pub contract_version: String,
    /// When this policy became active.
    pub since: Time,
    /// Which controller runs: `"policy"` or a fallback such as `"ik"`.
    pub controller: String,
}
ros_message!(ActivePolicy, "ftc_interfaces", "ActivePolicy");

/// `ftc_interfaces/TrainingProgress`: progress of a training run, once per
/// iteration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingProgress {
    /// PPO iteration (update) number, from 0.
    pub iteration: u32,
    /// Environment steps collected so far, over all environments.
    pub env_steps: u64,
    /// Mean undiscounted return of the episodes finished in this iteration.
    pub mean_return: f64,
    /// Fraction of those episodes that succeeded, in [0, 1].
    pub success_rate: f64,
    /// Wall-clock time since training began, in s.
    pub wall_time_s: f64,
}
ros_message!(TrainingProgress, "ftc_interfaces", "TrainingProgress");

/// Request of `ftc_interfaces/InjectFault`: configure a fault on one joint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InjectFaultRequest {
    /// Joint name, e.g. `"panda_joint3"`.
    pub joint: String,
    /// Fault model, one of [`Self::MODELS`].
    pub model: String,
    /// Model parameter: target in rad (m for a finger) for `stuck_at`, effort
    /// factor in [0, 1] for `weak`; ignored by `locked` and `limp`.
    pub value: f64,
    /// When the fault acts, one of [`Self::SCHEDULES`].
    pub schedule: String,
    /// `first_half` / `second_half`: the switch step (0: the authors' 255);
    /// `window`: the first step (inclusive); `onset`: the earliest onset
    /// step. Ignored by the other schedules.
    pub start_step: u32,
    /// `window`: the last step (exclusive), > `start_step`; `onset`: the
    /// latest onset step (inclusive), ≥ `start_step` (both 0: 10 and 150).
    pub end_step: u32,
    /// `intermittent_dwell`: fewest steps the fault stays on (≥ 1).
    pub min_on_steps: u32,
    /// `intermittent_dwell`: most steps the fault stays on (≥ `min_on_steps`).
    pub max_on_steps: u32,
    /// `intermittent_dwell`: fewest steps the fault stays off (≥ 1).
    pub min_off_steps: u32,
    /// `intermittent_dwell`: most steps the fault stays off (≥ `min_off_steps`).
    pub max_off_steps: u32,
}

impl InjectFaultRequest {
    /// The switch step of `first_half` / `second_half` when `start_step` is
    /// 0: the authors' (their `half_time` mode breaks the joint from 255 on).
    pub const DEFAULT_SWITCH_STEP: u32 = 255;

    /// Model: frozen at the angle it had when the fault began.
    pub const MODEL_LOCKED: &'static str = "locked";
    /// Model: driven to `value` whatever the command.
    pub const MODEL_STUCK_AT: &'static str = "stuck_at";
    /// Model: no torque at all.
    pub const MODEL_LIMP: &'static str = "limp";
    /// Model: effort limit scaled by `value`.
    pub const MODEL_WEAK: &'static str = "weak";
    /// Every valid `model`.
    pub const MODELS: [&'static str; 4] = [
        Self::MODEL_LOCKED,
        Self::MODEL_STUCK_AT,
        Self::MODEL_LIMP,
        Self::MODEL_WEAK,
    ];

    /// Schedule: every step.
    pub const SCHEDULE_ALWAYS: &'static str = "always";
    /// Schedule: from the reset until the switch step.
    pub const SCHEDULE_FIRST_HALF: &'static str = "first_half";
    /// Schedule: from the switch step on (the authors' `half_time`).
    pub const SCHEDULE_SECOND_HALF: &'static str = "second_half";
    /// Schedule: the authors' `random` mode (on in two random step ranges).
    pub const SCHEDULE_INTERMITTENT: &'static str = "intermittent";
    /// Schedule: on and off at random, each state held for a random number
    /// of steps within the `*_on_steps` / `*_off_steps` bounds.
    pub const SCHEDULE_INTERMITTENT_DWELL: &'static str = "intermittent_dwell";
    /// Schedule: steps `start_step..end_step`.
    pub const SCHEDULE_WINDOW: &'static str = "window";
    /// Schedule: from a step drawn uniformly from `start_step..=end_step` at
    /// each reset on (both 0: steps 10 to 150), a fault during the motion.
    pub const SCHEDULE_ONSET: &'static str = "onset";
    /// Every valid `schedule`.
    pub const SCHEDULES: [&'static str; 7] = [
        Self::SCHEDULE_ALWAYS,
        Self::SCHEDULE_FIRST_HALF,
        Self::SCHEDULE_SECOND_HALF,
        Self::SCHEDULE_INTERMITTENT,
        Self::SCHEDULE_INTERMITTENT_DWELL,
        Self::SCHEDULE_WINDOW,
        Self::SCHEDULE_ONSET,
    ];
}

/// Response of `ftc_interfaces/InjectFault`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct InjectFaultResponse {
    /// Whether the fault was accepted.
    pub success: bool,
    /// Why not, or what was configured.
    pub message: String,
}

ros_service!(
    /// `ftc_interfaces/InjectFault`: configure a fault on one joint driver.
    InjectFault, InjectFaultRequest, InjectFaultResponse, "ftc_interfaces", "InjectFault"
);

/// Request of `ftc_interfaces/ResetEpisode`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResetEpisodeRequest {
    /// Seed of the new episode.
    pub seed: u64,
    /// Scenario to switch to first; empty keeps the current one.
    pub scenario: String,
}

/// Response of `ftc_interfaces/ResetEpisode`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResetEpisodeResponse {
    /// Whether the episode was reset.
    pub success: bool,
    /// Why not, or what was reset.
    pub message: String,
}

ros_service!(
    /// `ftc_interfaces/ResetEpisode`: start a new episode.
    ResetEpisode, ResetEpisodeRequest, ResetEpisodeResponse, "ftc_interfaces", "ResetEpisode"
);

/// Request of `ftc_interfaces/LoadScenario`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoadScenarioRequest {
    /// A built-in scenario name or the path of a scenario YAML file.
    pub scenario: String,
}

/// Response of `ftc_interfaces/LoadScenario`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoadScenarioResponse {
    /// Whether the scenario was loaded.
    pub success: bool,
    /// Why not, or what was loaded.
    pub message: String,
}

ros_service!(
    /// `ftc_interfaces/LoadScenario`: load a scenario and reset into it.
    LoadScenario, LoadScenarioRequest, LoadScenarioResponse, "ftc_interfaces", "LoadScenario"
);

/// Request of `ftc_interfaces/SwapPolicy`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SwapPolicyRequest {
    /// Path of the policy file (ONNX, with its metadata beside it).
    pub path: String,
}

/// Response of `ftc_interfaces/SwapPolicy`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SwapPolicyResponse {
    /// Whether the new policy runs now.
    pub success: bool,
    /// Why not, or what was loaded.
    pub message: String,
    /// Hash of the loaded file's content (`"sha256:<hex>"`); empty on failure.
    pub content_hash: String,
}

ros_service!(
    /// `ftc_interfaces/SwapPolicy`: replace the running policy between two
    /// control steps.
    SwapPolicy, SwapPolicyRequest, SwapPolicyResponse, "ftc_interfaces", "SwapPolicy"
);
