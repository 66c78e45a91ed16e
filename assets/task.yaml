# The drawer task, declared as data. Values follow the authors' Isaac Lab
# `franka_cabinet` environment (docs/facts.md §2) unless a comment says otherwise.
# Units: metres, radians, seconds, kilograms, newtons.

scene:
  robot_urdf: panda.urdf
  cabinet_urdf: cabinet.urdf
  # The robot stands 1 m in front of the cabinet, turned 180° to face it.
  robot_base: { xyz: [1.0, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793] }
  cabinet_base: { xyz: [0.0, 0.0, 0.4], rpy: [0.0, 0.0, 0.0] }
  gravity: [0.0, 0.0, -9.81]
  # Constraint sweeps per solver iteration: with one, a contact pressing a
  # finger outward beats its joint limit (rapier solves joints first).
  solver_pgs_iterations: 3
  # The floor: a static box under the world origin, its top face the
  # ground (the cabinet stands on it; the arm's links collide with it).
  floor: { top_z_m: 0.0, size_m: [6.0, 6.0, 0.1] }
  # Robot links that may collide with each other; a link named in no pair
  # moves with its parent and shares its pairs (the hand and fingers count
  # as panda_link7). Over 20 000 random configurations within the limits,
  # link7 (with the hand) met links 0, 1, 2, 4 and 5, link6 and link5 met
  # links 0 and 1; link7-link3, link6-link2/3 and link5-link2 never met
  # but are kept (they can, in franka_description's self-collision model).
  # Adjacent links meet only at their joint; the rest never meet.
  self_collision:
    - [panda_link7, panda_link0]
    - [panda_link7, panda_link1]
    - [panda_link7, panda_link2]
    - [panda_link7, panda_link3]
    - [panda_link7, panda_link4]
    - [panda_link7, panda_link5]
    - [panda_link6, panda_link0]
    - [panda_link6, panda_link1]
    - [panda_link6, panda_link2]
    - [panda_link6, panda_link3]
    - [panda_link5, panda_link0]
    - [panda_link5, panda_link1]
    - [panda_link5, panda_link2]
  friction: 1.0
  restitution: 0.0
  # Substeps per physics step (rapier's solver iterations). 3, with the
  # contacts below, refuses what 4 with rapier's contact defaults refused,
  # with more margin, and scores as an 8-substep scene does; 2 passed the
  # refusal checks too but ended 4-5 % more episodes in reflexes than 8:
  # docs/benchmarks.md (session 20) gives the checks, the trajectories
  # against 8 substeps, and the cost.
  solver_iterations: 3
  # The arm's and the drawer's mass matrices once per physics step, not
  # at each of its substeps, as MuJoCo builds its mass matrix once
  # per time step: docs/benchmarks.md (session 18) gives the cost and
  # the accuracy (and why the accelerations stay per substep).
  multibody_dynamics_update: mass_matrix_once_per_step
  # rapier's default, 0.02 m: contacts that far apart reach the solver, so
  # a link closing fast on another (or on the floor) meets it within the
  # step instead of a step late. A grasp counts only touching contacts
  # (robot.grasp_contact_distance_m).
  contact_prediction_m: 0.02
  # rapier's default lets a contact sink 5 mm before the solver pushes it
  # apart; 1 mm keeps links, pads and the floor within the refusal bounds.
  contact_allowed_penetration_m: 0.001

timing:
  physics_dt_s: 0.008333333333333333   # 1/120 s
  decimation: 2                        # physics steps per control step: 60 Hz control
  episode_steps: 500                   # 8.33 s

robot:
  arm_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  finger_joints: [panda_finger_joint1, panda_finger_joint2]
  base_link: panda_link0
  hand_link: panda_hand
  tcp_link: panda_hand_tcp
  left_finger_link: panda_leftfinger
  right_finger_link: panda_rightfinger
  # Robot grasp point: the midpoint of the two finger links moved along the
  # hand's z axis to the centre of the finger pads (= the TCP when the fingers
  # are symmetric). The authors' (0, 0.04, 0) offset in their USD's link-7
  # frame names the same physical point.
  grasp_offset_in_hand: [0.0, 0.0, 0.045]
  default_pose: [1.157, -1.066, -0.155, -2.239, -1.841, 1.003, 0.469, 0.035, 0.035]
  reset_noise_rad: 0.125
  # A grasp: both finger pads touch the handle bar (contact points within
  # grasp_contact_distance_m, m), each with a normal force of at least
  # grasp_min_pad_force_n (N, from the solver's contact impulses), and the bar
  # lies between them. 5 N is about what pulling the drawer open needs
  # (closing spring 10 N/m × 0.4 m + dry friction 2 N + damping).
  grasp_min_pad_force_n: 5.0
  grasp_contact_distance_m: 0.001

actuators:
  # Arm drives: PD with velocity feed-forward of the filtered command and
  # model-based gravity compensation. 400 N·m/rad, 40 N·m·s/rad (the
  # authors' 80 / 4 left joint 2 underdamped, ζ ≈ 0.2, and 10 % off its
  # command; franka_ros's joint impedance example uses 600 / 50).
  arm: { stiffness: 400.0, damping: 40.0, effort: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0] }
  # The Franka Hand as it is (docs/franka_limits.md, "Franka Hand"; the
  # Franka Emika Panda datasheet): grasping force 70 N continuous, 140 N
  # maximum; travel 80 mm (40 mm per finger); 50 mm/s per finger. effort =
  # the continuous 70 N per finger (stiffness 4000 N/m squeezes 40 N on the 2 cm bar, as a grasp at a set force does): a parallel gripper's grasping force is
  # the squeeze each jaw exerts on the object (libfranka's `grasp(force)`
  # has the same meaning), and the drawer is held for seconds, so the
  # continuous figure. max_speed caps each finger at 50 mm/s (the URDF's
  # 0.2 m/s is franka_description's). The authors' Isaac Lab values were
  # effort 200 N (the URDF's 100 N limited it to 100 N) and no speed cap.
  fingers: { stiffness: 4000.0, damping: 200.0, effort: 70.0, max_speed: 0.05 }
  # Reflected rotor inertia per joint (kg·m² / kg), which real drives have;
  # it keeps the 15 g fingers stable at 120 Hz. A finger's (a geared
  # spindle drive's, of that order) also makes the finger, not the arm
  # behind it, the heavy side of a contact, so its limit holds when the hand
  # is pressed onto the bar; the finger damping (N·s/m) keeps its drive
  # overdamped (ζ ≈ 1.6) with that inertia.
  arm_armature: 0.1
  finger_armature: 2.0
  # Holding torque of a joint's brake as a multiple of its effort limit.
  brake_effort_factor: 10.0
  brake_stiffness: 10000.0
  brake_damping: 400.0

motion:
  # The Franka's limits as the FCI enforces them (assets/franka_limits.yaml).
  limits: franka_limits.yaml
  # limit_rate: the 60 Hz position target goes through libfranka's limitRate
  # at the physics rate; none: it is sent as is, and a command beyond a
  # motion generator's limits is a reflex, as on the robot.
  command_filter: limit_rate
  # linear: the filter's input moves from the last 60 Hz target to the new
  # one in equal parts over the control step's two physics steps, as a
  # 1 kHz motion generator follows a slower command stream; hold: the new
  # target at once. Held, the filter's command went in a 60 Hz staircase
  # (0.6 then 0.2 mrad a physics step while pulling) and the hand on the bar
  # shook by ±6 N at 60 Hz (docs/benchmarks.md, session 21).
  command_interpolation: linear
  # The filter commands 85 % of each velocity and acceleration limit: the
  # simulated joint controller (PD with velocity and inertial M(q)·q̈
  # feed-forward) overshoots its command by up to ~15 % in acceleration, and
  # what moves must stay within the limits (measured ≤ 0.985× by
  # core/tests/motion_limits.rs).
  command_limit_share: 0.85

drawer:
  joint: drawer_top_joint
  link: drawer_top
  handle_link: drawer_handle_top
  # Drawer grasp point in the drawer link's frame (the handle bar's centre).
  grasp_offset: [0.3, 0.01, 0.0]
  # The authors' weak closing drive, toward 0 m (N/m, N·s/m).
  closing_stiffness: 10.0
  closing_damping: 1.0

observation:
  velocity_scale: 0.1
  clip: 5.0

action:
  clip: 1.0
  # target += speed_scale · dt · a · action_scale
  action_scale: 7.5
  arm_speed_scale: 1.0
  finger_speed_scale: 0.1

reward:
  variant: paper
  dist_weight: 2.0
  rot_weight: 0.5
  open_weight: 7.5
  # Isaac Lab 1.0 doubles the (squared) distance reward within this distance.
  dist_bonus_radius_m: 0.02
  open_bonus_1: { above_m: 0.01, value: 0.5 }
  open_bonus_2: { above_m: 0.2, handle_factor: 1.0 }
  open_bonus_3: { above_m: 0.39, handle_factor: 2.0 }
  # Only used by the `grasp` variant (core/src/task/reward.rs), where opening
  # pays only while grasping: the open term and the bonuses count only while
  # both finger pads hold the handle bar (so hooking it earns nothing), plus a
  # bonus per step while holding, pre-grasp finger shaping (fingers open while
  # the grasp points are farther apart than pregrasp_radius_m; within it, and
  # with the left finger above and the right one below the bar, reward for
  # closing them) and a penalty on end-effector speed above a comfort speed.
  grasp_weight: 2.0
  ee_speed_comfort_mps: 0.8
  ee_speed_penalty: 2.0
  # Sharp reach 1 − tanh(d / reach_scale_m) (the paper's 1/(1+d²) is flat at
  # the centimetre scale of a grasp), and the same again while the fingers
  # straddle the bar.
  reach_weight: 2.0
  reach_scale_m: 0.05
  straddle_weight: 2.0
  pregrasp_radius_m: 0.03
  # Per m/s of drawer opening speed: a reward while grasping (equal to the
  # speed penalty, so pulling faster than the comfort speed gains nothing) and
  # a penalty while not (hooking the bar and yanking costs).
  grasped_pull_weight: 2.0
  ungrasped_pull_penalty: 10.0
  closure_weight: 1.0
  open_fingers_weight: 0.25
  finger_open_m: 0.04

success:
  drawer_open_m: 0.37
