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
# declared failed and its Jacobian column removed.
detect_threshold_rad: 0.15
detect_window_steps: 15
