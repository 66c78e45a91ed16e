//! The reward, term by term (the paper's section "Reward Function" with the
//! authors' weights), plus the terms of the `grasp` variant.
//!
//! `paper`: `dist_w·dist + rot_w·rot + open_w·open + bonus` (docs/facts.md §2).
//!
//! `grasp`: opening the drawer pays only while both fingers hold the handle
//! bar, so hooking the bar and yanking earns nothing (docs/facts.md §8.4):
//!
//! ```text
//! dist_w·dist + rot_w·rot                                  reach, as the paper
//! + reach_w · k + straddle_w · straddle · k                 sharp reach, k = 1 − tanh(d / reach_scale)
//! + closure_w · straddle · [d ≤ pregrasp_radius] · closure  close the fingers around the bar
//! + open_fingers_w · [d > pregrasp_radius] · opening        keep them open on the way there
//! + grasp_w · g                                             hold it
//! + g · (open_w·open + bonus)                               open the drawer, only while holding
//! + q̇⁺ · (grasped_pull_w · g − ungrasped_pull_penalty · (1 − g))   pull while holding, never without
//! − ee_speed_penalty · max(0, |v_tcp| − ee_speed_comfort)
//! ```
//!
//! with `g` = [`is_grasping`], `straddle` = left finger above and right finger
//! below the bar's centre, `opening` = mean finger opening / `finger_open_m`
//! and `closure` = 1 − `opening` (both clamped to [0, 1]).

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
    /// `grasp` variant: the pre-grasp terms, weighted (sharp reach, straddle,
    /// finger closure near the handle, open fingers away from it).
    pub pregrasp: f64,
    /// `grasp` variant: the drawer-speed term, weighted (reward while grasping,
    /// penalty while not).
    pub pull: f64,
    /// The weighted sum.
    pub total: f64,
}

/// Whether both finger pads touch the handle bar from either side: along
/// the fingers' closing axis (the hand's y), the left finger on one side of
/// the bar's centre and the right on the other. Measured along the hand's
/// axis, not the world vertical, so a pinch rolled about the bar is still
/// one (`a_pinch_rolled_about_the_bar_is_a_grasp`). And along the approach
/// axis (the hand's z) the bar's centre lies within the pads' length of the
/// grasp point, not beyond the finger tips (a hook).
pub fn is_grasping(frames: &TaskFrames, contacts: &ContactReport) -> bool {
    let closing = frames.hand.rotation * nalgebra::Vector3::y();
    let approach = frames.hand.rotation * nalgebra::Vector3::z();
    contacts.left_on_handle
        && contacts.right_on_handle
        && (frames.left_finger - frames.drawer_grasp).dot(&closing) >= PAD_MIN_CLEARANCE_M
        && (frames.drawer_grasp - frames.right_finger).dot(&closing) >= PAD_MIN_CLEARANCE_M
        && (frames.drawer_grasp - frames.robot_grasp)
            .dot(&approach)
            .abs()
            <= PAD_HALF_LENGTH_M
}

/// Half the length of a finger pad along the approach axis, m (the finger
/// collision box of assets/panda.urdf is 0.05 m long).
pub const PAD_HALF_LENGTH_M: f64 = 0.025;

/// How far each pad's inner face must be from the bar's centre along the
/// closing axis, m: half the handle bar's 0.01 m radius (assets/cabinet.urdf).
/// Closed fingers pressing the bar with their tips have both faces at the
/// centre (`a_hook_with_closed_fingers_is_no_grasp`); a pinch has them a
/// radius away.
pub const PAD_MIN_CLEARANCE_M: f64 = 0.005;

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
    let (mut grasp, mut overspeed, mut pregrasp, mut pull) = (0.0, 0.0, 0.0, 0.0);
    let total = match r.variant {
        RewardVariant::Paper => {
            r.dist_weight * dist + r.rot_weight * rot + r.open_weight * open + bonus
        }
        RewardVariant::Grasp => {
            grasp = if is_grasping(frames, contacts) {
                1.0
            } else {
                0.0
            };
            overspeed = (tcp_speed - r.ee_speed_comfort_mps).max(0.0);
            let fingers = 0.5 * (state.position[7] + state.position[8]);
            let opening = (fingers / r.finger_open_m).clamp(0.0, 1.0);
            pregrasp = if d <= r.pregrasp_radius_m {
                if handle > 0.0 {
                    r.closure_weight * (1.0 - opening)
                } else {
                    0.0
                }
            } else {
                r.open_fingers_weight * opening
            };
            let reach = 1.0 - (d / r.reach_scale_m).tanh();
            let straddle = if handle > 0.0 { reach } else { 0.0 };
            pregrasp += r.reach_weight * reach + r.straddle_weight * straddle;
            let opening_speed = state.drawer_velocity.max(0.0);
            pull = opening_speed
                * (r.grasped_pull_weight * grasp - r.ungrasped_pull_penalty * (1.0 - grasp));
            r.dist_weight * dist
                + r.rot_weight * rot
                + pregrasp
                + pull
                + r.grasp_weight * grasp
                + grasp * (r.open_weight * open + bonus)
                - r.ee_speed_penalty * overspeed
        }
    };
    RewardTerms {
        dist,
        rot,
        handle,
        open,
        bonus,
        grasp,
        overspeed,
        pregrasp,
        pull,
        total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Vector3};

    fn setup(drawer: f64, fingers: f64) -> (SceneState, TaskFrames) {
        let mut state = SceneState {
            drawer_position: drawer,
            ..Default::default()
        };
        state.position[7] = fingers;
        state.position[8] = fingers;
        let bar = Vector3::new(0.35 + drawer, 0.0, 0.72);
        let frames = TaskFrames {
            robot_grasp: bar + Vector3::new(0.005, 0.0, 0.0),
            drawer_grasp: bar,
            // Gripper forward (z) along the world x, fingers closing along
            // the world vertical (its y).
            hand: Isometry3::from_parts(
                nalgebra::Translation3::from(bar),
                nalgebra::UnitQuaternion::from_rotation_matrix(
                    &nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(
                        &[Vector3::y(), Vector3::z(), Vector3::x()],
                    )),
                ),
            ),
            drawer: Isometry3::identity(),
            left_finger: bar + Vector3::new(0.0, 0.0, 0.02),
            right_finger: bar - Vector3::new(0.0, 0.0, 0.02),
        };
        (state, frames)
    }

    fn cfg(variant: RewardVariant) -> TaskConfig {
        let mut c = TaskConfig::shipped().expect("shipped task");
        c.reward.variant = variant;
        c
    }

    #[test]
    fn paper_total_ignores_contacts_and_speed() {
        let c = cfg(RewardVariant::Paper);
        let (s, f) = setup(0.25, 0.01);
        let held = ContactReport {
            left_on_handle: true,
            right_on_handle: true,
            ..Default::default()
        };
        let a = compute_reward(&s, &f, &held, 3.0, &c);
        let b = compute_reward(&s, &f, &ContactReport::default(), 0.0, &c);
        assert_eq!(a.total, b.total);
        let expected = c.reward.dist_weight * a.dist
            + c.reward.rot_weight * a.rot
            + c.reward.open_weight * a.open
            + a.bonus;
        assert_eq!(a.total, expected);
        assert_eq!(
            (a.grasp, a.overspeed, a.pregrasp, a.pull),
            (0.0, 0.0, 0.0, 0.0)
        );
    }

    /// A pinch rolled about the bar: the finger links' origins sit 0.045 m
    /// behind the bar along the approach axis, so a roll of 0.3 rad moves
    /// them ±13 mm vertically and the world-vertical test (left above the
    /// bar, right below) failed a pinch whose pads both press on the bar.
    #[test]
    fn a_pinch_rolled_about_the_bar_is_a_grasp() {
        let (_, upright) = setup(0.1, 0.01);
        let held = ContactReport {
            left_on_handle: true,
            right_on_handle: true,
            ..Default::default()
        };
        for roll in [-0.3, 0.0, 0.3] {
            // Roll about the bar's axis (the hand's x), about the bar.
            let r = nalgebra::UnitQuaternion::from_axis_angle(
                &(upright.hand.rotation * Vector3::x_axis()),
                roll,
            ) * upright.hand.rotation;
            let bar = upright.drawer_grasp;
            let (y, z) = (r * Vector3::y(), r * Vector3::z());
            let f = TaskFrames {
                hand: Isometry3::from_parts(nalgebra::Translation3::from(bar - z * 0.1), r),
                left_finger: bar - z * 0.045 + y * 0.01,
                right_finger: bar - z * 0.045 - y * 0.01,
                robot_grasp: bar,
                ..upright
            };
            assert!(is_grasping(&f, &held), "roll {roll}");
            // The same hand 4 cm short of the bar (the bar beyond the pads) is no grasp.
            let short = TaskFrames {
                robot_grasp: bar - z * 0.04,
                ..f
            };
            assert!(!is_grasping(&short, &held), "roll {roll}: short of the bar");
        }
    }

    #[test]
    fn grasp_variant_pays_opening_only_while_grasping() {
        let c = cfg(RewardVariant::Grasp);
        let r = &c.reward;
        let (s, f) = setup(0.25, 0.01);
        let held = ContactReport {
            left_on_handle: true,
            right_on_handle: true,
            ..Default::default()
        };
        let hooked = ContactReport {
            left_on_handle: true,
            right_on_handle: false,
            ..Default::default()
        };
        let g = compute_reward(&s, &f, &held, 0.0, &c);
        let h = compute_reward(&s, &f, &hooked, 0.0, &c);
        assert_eq!((g.grasp, h.grasp), (1.0, 0.0));
        let reach = r.dist_weight * h.dist + r.rot_weight * h.rot + h.pregrasp;
        assert!(h.pregrasp > r.reach_weight * 0.9 + r.straddle_weight * 0.9);
        assert!((h.total - reach).abs() < 1e-12, "hooking earns no opening");
        let open = r.grasp_weight + r.open_weight * g.open + g.bonus;
        assert!((g.total - reach - open).abs() < 1e-12);
        // Closing straddling fingers near the bar pays; far away open fingers pay.
        let (s_open, _) = setup(0.0, 0.04);
        let (s_closed, f0) = setup(0.0, 0.01);
        let none = ContactReport::default();
        let near_open = compute_reward(&s_open, &f0, &none, 0.0, &c);
        let near_closed = compute_reward(&s_closed, &f0, &none, 0.0, &c);
        assert!(near_closed.pregrasp > near_open.pregrasp);
        let mut far = f0;
        far.robot_grasp += Vector3::new(0.3, 0.0, 0.0);
        let far_open = compute_reward(&s_open, &far, &none, 0.0, &c);
        let far_closed = compute_reward(&s_closed, &far, &none, 0.0, &c);
        assert!(far_open.pregrasp > far_closed.pregrasp);
        // Moving the drawer pays while grasping and costs while not.
        let mut moving = s;
        moving.drawer_velocity = 0.5;
        let gm = compute_reward(&moving, &f, &held, 0.0, &c);
        let hm = compute_reward(&moving, &f, &hooked, 0.0, &c);
        assert!((gm.total - g.total - 0.5 * r.grasped_pull_weight).abs() < 1e-12);
        assert!((h.total - hm.total - 0.5 * r.ungrasped_pull_penalty).abs() < 1e-12);
        // Speed above the comfort speed costs.
        let fast = compute_reward(&s, &f, &held, r.ee_speed_comfort_mps + 1.0, &c);
        assert!((g.total - fast.total - r.ee_speed_penalty).abs() < 1e-9);
    }
}
