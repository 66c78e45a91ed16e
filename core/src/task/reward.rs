//! The reward, term by term (the paper's section "Reward Function" with the
//! authors' weights), plus the terms of the `grasp` variant.

use crate::config::{RewardVariant, TaskConfig};
use crate::physics::{ContactReport, SceneState};

use super::observation::TaskFrames;

/// Each reward term of one step, unweighted, and the weighted total.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// `1/(1+d²)`, squared, doubled within the bonus radius (d: grasp points' distance).
    pub dist: f64,
    /// `0.5(sgn(dot1)·dot1² + sgn(dot2)·dot2²)`: gripper forward vs drawer inward, gripper up vs drawer up.
    pub rot: f64,
    /// 0.5 when the left finger is above the handle and the right one below.
    pub handle: f64,
    /// `q_drawer · r_handle + q_drawer` (m).
    pub open: f64,
    /// Opening bonuses.
    pub bonus: f64,
    /// `grasp` variant: 1 while both fingers hold the handle bar from either side.
    pub grasp: f64,
    /// `grasp` variant: end-effector speed above the comfort speed, m/s.
    pub overspeed: f64,
    /// The weighted sum.
    pub total: f64,
}

/// Whether both finger pads touch the handle bar from either side (left above, right below).
pub fn is_grasping(frames: &TaskFrames, contacts: &ContactReport) -> bool {
    contacts.left_on_handle
        && contacts.right_on_handle
        && frames.left_finger.z > frames.drawer_grasp.z
        && frames.drawer_grasp.z > frames.right_finger.z
}

/// The reward of one step.
pub fn compute_reward(
    state: &SceneState,
    frames: &TaskFrames,
    contacts: &ContactReport,
    tcp_speed: f64,
    cfg: &TaskConfig,
) -> RewardTerms {
    let r = &cfg.reward;
    let d = (frames.drawer_grasp - frames.robot_grasp).norm();
    let mut dist = 1.0 / (1.0 + d * d);
    dist *= dist;
    if d <= r.dist_bonus_radius_m {
        dist *= 2.0;
    }

    let gripper_forward = frames.hand.rotation * nalgebra::Vector3::z();
    let drawer_inward = frames.drawer.rotation * -nalgebra::Vector3::x();
    let gripper_up = frames.hand.rotation * nalgebra::Vector3::y();
    let drawer_up = frames.drawer.rotation * nalgebra::Vector3::z();
    let dot1 = gripper_forward.dot(&drawer_inward);
    let dot2 = gripper_up.dot(&drawer_up);
    let rot = 0.5 * (dot1.signum() * dot1 * dot1 + dot2.signum() * dot2 * dot2);

    let handle = if frames.left_finger.z > frames.drawer_grasp.z
        && frames.drawer_grasp.z > frames.right_finger.z
    {
        0.5
    } else {
        0.0
    };
    let q = state.drawer_position;
    let open = q * handle + q;
    let mut bonus = 0.0;
    for b in [&r.open_bonus_1, &r.open_bonus_2, &r.open_bonus_3] {
        if q > b.above_m {
            bonus += b.value + b.handle_factor * handle;
        }
    }
    let mut total = r.dist_weight * dist + r.rot_weight * rot + r.open_weight * open + bonus;

    let (mut grasp, mut overspeed) = (0.0, 0.0);
    if r.variant == RewardVariant::Grasp {
        grasp = if is_grasping(frames, contacts) {
            1.0
        } else {
            0.0
        };
        overspeed = (tcp_speed - r.ee_speed_comfort_mps).max(0.0);
        total += r.grasp_weight * grasp - r.ee_speed_penalty * overspeed;
    }
    RewardTerms {
        dist,
        rot,
        handle,
        open,
        bonus,
        grasp,
        overspeed,
        total,
    }
}
