//! The 23-value observation. It holds no fault information: the fault is hidden.

use nalgebra::{Isometry3, Vector3};

use crate::config::TaskConfig;
use crate::driver::JointLimits;
use crate::physics::{SceneState, NUM_JOINTS};

/// Length of the observation: 9 scaled joint positions, 9 scaled joint
/// velocities, the 3-D vector from the robot grasp point to the drawer grasp
/// point, the drawer's opening and its speed.
pub const OBS_DIM: usize = 23;

/// The frames the observation and the reward are built from, in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskFrames {
    /// Robot grasp point (between the finger pads), m.
    pub robot_grasp: Vector3<f64>,
    /// Drawer grasp point (the handle bar's centre), m.
    pub drawer_grasp: Vector3<f64>,
    /// The hand's pose.
    pub hand: Isometry3<f64>,
    /// The drawer link's pose.
    pub drawer: Isometry3<f64>,
    /// Left finger link position, m.
    pub left_finger: Vector3<f64>,
    /// Right finger link position, m.
    pub right_finger: Vector3<f64>,
}

/// Writes the observation of `state` and `frames` into `out` (values clamped to ±clip).
pub fn build_observation(
    state: &SceneState,
    frames: &TaskFrames,
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
    out: &mut [f32; OBS_DIM],
) {
    let vs = cfg.observation.velocity_scale;
    for i in 0..NUM_JOINTS {
        let l = &limits[i];
        out[i] = (2.0 * (state.position[i] - l.lower) / (l.upper - l.lower) - 1.0) as f32;
        out[NUM_JOINTS + i] = (state.velocity[i] * vs) as f32;
    }
    let to_target = frames.drawer_grasp - frames.robot_grasp;
    for k in 0..3 {
        out[2 * NUM_JOINTS + k] = to_target[k] as f32;
    }
    out[21] = state.drawer_position as f32;
    out[22] = state.drawer_velocity as f32;
    let clip = cfg.observation.clip as f32;
    for v in out.iter_mut() {
        *v = v.clamp(-clip, clip);
    }
}
