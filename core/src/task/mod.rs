//! The drawer task of the authors' Isaac Lab `franka_cabinet` environment:
//! the observation, the action mapping, the reward terms and the episode
//! statistics. Each is a pure function of the scene's state and the task
//! config, so the nodes, the evaluation and the trainer all share them.

mod action;
mod history;
mod observation;
mod observation_model;
mod reward;
mod stats;
mod version;

pub use action::{apply_action, apply_residual, ActionInterface, ResidualAction, ACTION_DIM};
pub use history::{
    policy_input_dim, ObservationHistory, FRAME_DIM, HISTORY_LAYOUT, MAX_HISTORY_FRAMES,
};
pub use observation::{build_observation, ObservationTerm, TaskFrames, OBS_DIM, OBS_TERMS};
pub use observation_model::ObservationModel;
pub use reward::{compute_reward, is_grasping, RewardTerms};
pub use stats::EpisodeStats;
pub use version::{fnv1a64, task_version, task_version_of_file, TASK_VERSION_PREFIX};
