//! The action mapping: 9 values in [-1, 1] become increments of the joint
//! position targets, as in the authors' environment.

use crate::config::TaskConfig;
use crate::driver::JointLimits;
use crate::physics::NUM_JOINTS;

/// Length of the action: 7 arm joints, 2 fingers.
pub const ACTION_DIM: usize = NUM_JOINTS;

/// `targets += speed_scale · dt · clamp(a, ±clip) · action_scale`, then each
/// target clamped to its joint's limits. Returns how many action values were
/// non-finite (those are treated as 0: the joint's target holds).
pub fn apply_action(
    targets: &mut [f64; NUM_JOINTS],
    action: &[f32; ACTION_DIM],
    limits: &[JointLimits; NUM_JOINTS],
    cfg: &TaskConfig,
) -> usize {
    let a = &cfg.action;
    let dt = cfg.timing.control_dt_s();
    let mut non_finite = 0;
    for i in 0..NUM_JOINTS {
        let mut x = action[i] as f64;
        if !x.is_finite() {
            non_finite += 1;
            x = 0.0;
        }
        let speed = if i < 7 {
            a.arm_speed_scale
        } else {
            a.finger_speed_scale
        };
        let t = targets[i] + speed * dt * x.clamp(-a.clip, a.clip) * a.action_scale;
        targets[i] = t.clamp(limits[i].lower, limits[i].upper);
    }
    non_finite
}
