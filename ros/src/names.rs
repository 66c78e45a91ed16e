//! Topic and service names of the ftc system, in one place.
//!
//! Standard names follow ros2_control's conventions (docs/facts.md §6); the
//! simulator's own endpoints live under its node name.

/// `sensor_msgs/JointState`, measured state of the 9 Panda joints.
pub const JOINT_STATES: &str = "/joint_states";
/// `diagnostic_msgs/DiagnosticArray`, health of every joint driver.
pub const DIAGNOSTICS: &str = "/diagnostics";
/// `rosgraph_msgs/Clock`, simulation time.
pub const CLOCK: &str = crate::clock::CLOCK_TOPIC;
/// `tf2_msgs/TFMessage`: the moving frames (arm, fingers, drawer), every step.
pub const TF: &str = "/tf";
/// `tf2_msgs/TFMessage`, latched: the fixed frames.
pub const TF_STATIC: &str = "/tf_static";
/// `std_msgs/String`, latched: the scene's URDF.
pub const ROBOT_DESCRIPTION: &str = "/robot_description";

/// Endpoints of the `/panda_sim` node.
pub mod panda_sim {
    /// Node name.
    pub const NODE: &str = "panda_sim";
    /// `std_msgs/Float64MultiArray` in: 9 joint position targets (rad, m
    /// for the fingers), in `/joint_states` order, as a forward command
    /// controller takes them.
    pub const COMMANDS: &str = "/panda_sim/commands";
    /// `ftc_interfaces/EpisodeStatus` out, every policy step.
    pub const EPISODE_STATUS: &str = "/panda_sim/episode_status";
    /// `sensor_msgs/JointState` out, every policy step: the drawer's
    /// prismatic joint (`drawer_top_joint`, m and m/s; no effort).
    pub const DRAWER_STATE: &str = "/panda_sim/drawer_state";
    /// `ftc_interfaces/srv/InjectFault`.
    pub const INJECT_FAULT: &str = "/panda_sim/inject_fault";
    /// `std_srvs/srv/Trigger`: clear every fault.
    pub const CLEAR_FAULTS: &str = "/panda_sim/clear_faults";
    /// `ftc_interfaces/srv/ResetEpisode`.
    pub const RESET_EPISODE: &str = "/panda_sim/reset_episode";
    /// `ftc_interfaces/srv/LoadScenario`.
    pub const LOAD_SCENARIO: &str = "/panda_sim/load_scenario";
}

/// Endpoints of the `/ppo_policy` node (the learned fault-tolerant controller).
pub mod ppo_policy {
    /// Node name.
    pub const NODE: &str = "ppo_policy";
    /// `ftc_interfaces/ActivePolicy` out, latched.
    pub const ACTIVE_POLICY: &str = "/ppo_policy/active_policy";
    /// `ftc_interfaces/srv/SwapPolicy`.
    pub const SWAP_POLICY: &str = "/ppo_policy/swap_policy";
}

/// Endpoints of the `/ik_baseline` node (the paper's IK controller).
pub mod ik_baseline {
    /// Node name.
    pub const NODE: &str = "ik_baseline";
}

/// `ftc_interfaces/TrainingProgress`, from a training run.
pub const TRAINING_PROGRESS: &str = "/training/progress";
