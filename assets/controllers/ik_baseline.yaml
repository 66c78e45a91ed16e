# The Jacobian pseudo-inverse IK baseline (paper section "Inverse Kinematics"),
# with the paper's three poses adapted to our scene:
#   p_i: the TCP pose at the reset (the arm's start),
#   p_d: the handle bar, gripper facing the cabinet, fingers closing vertically,
#        reached through a pre-grasp point `pregrasp_back_m` in front of it,
#   p_p: p_d pulled `pull_m` straight out along the drawer's axis.
# Times in s, distances in m, angles in rad.
pregrasp_back_m: 0.10
pull_m: 0.39
to_pregrasp_s: 1.5
approach_s: 0.8
close_s: 0.5
pull_s: 2.5
finger_open_m: 0.04
finger_closed_m: 0.0
# The paper's IK for planning: dθ = step · J⁺ e until the error < tolerance.
plan_step: 0.01
plan_tolerance: 1.0e-4
plan_max_iterations: 5000
# Closed loop: damping of the per-cycle damped least-squares step.
closed_loop_damping: 0.05
# Fault detection: a joint whose measured angle stays farther than
# `threshold_rad` from its command for `window_steps` control steps is
# declared failed and its Jacobian column removed; at most `max_failed`
# joints in an episode (the task's faults strike one joint; when one fails,
# the healthy joints it jerks lag for a moment too). With one fault at most,
# 0.12 rad finds a locked joint sooner than 0.15 rad did while its command
# moved slowly away from it (docs/ik_qp.md, rule 6).
detect_threshold_rad: 0.12
detect_window_steps: 15
detect_max_failed: 1
# A joint that stays put while its command moves is declared failed at once:
# over the last `window_steps` control steps its command moved at least
# `min_command_rad` and the joint less than `max_motion_share` of that, each
# end of the window the mean of `average_steps` samples. It names a wrist
# locked mid-pull before the bar pushes the hand past 40 N. Over single samples
# (average_steps 1, window 6) 0.005 rad of observation noise tripped it on
# healthy joints (no_fault 100 -> 78 %); two averaged over 8 steps do not
# (docs/ik_qp.md, rule 7).
detect_frozen: { window_steps: 8, min_command_rad: 0.02, max_motion_share: 0.2, average_steps: 2 }
# The QP differential IK modes (ik-qp, ik-qp-fault-aware, ik-qp-fault-aware-oracle;
# core/src/controller/differential_ik_qp.rs): one Clarabel QP per control
# cycle over the joints' displacement, the Franka's limits as constraints.
ik_qp:
  # The handle bar is 0.2 m long with standoffs at ±0.09 m (assets/cabinet.urdf)
  # and a finger pad is about 0.02 m wide: the hand's centre may sit anywhere
  # within ±0.05 m of the bar's centre and still pinch only the bar.
  bar_slack_m: 0.05
  # Roll about the bar: the bar is a cylinder, so any roll keeps it between the
  # pads; 0.3 rad keeps the open fingers clear of the front panel on approach.
  bar_rotation_tolerance_rad: 0.3
  position_weight: 1.0
  orientation_weight: 0.3
  free_axis_weight: 0.05
  task_gain: 1.0
  posture_weight: 0.01
  posture_gain: 0.05
  damping: 0.001
  # Shares of the limits in assets/franka_limits.yaml the QP commands: the
  # command filter (limitRate, jerk-limited) and the joint controller's
  # tracking need the rest.
  velocity_share: 0.6
  acceleration_share: 0.5
  cartesian_share: 0.6
  position_margin_rad: 0.05
