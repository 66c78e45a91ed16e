# State of the current drawer-opening episode, published by /panda_sim every policy step.

# Stamp: simulation time of this step (the /clock value); frame_id is empty.
std_msgs/Header header
# Episode counter since the node started (0 for the first episode).
uint32 episode
# Policy steps taken in this episode.
uint32 step
# Simulated time since the episode began, in s.
float64 time_s
# Drawer joint position (how far it is open), in m.
float64 drawer_opening_m
# Drawer joint velocity, in m/s.
float64 drawer_velocity_mps
# Whether the drawer has passed the success threshold in this episode.
bool success
# Simulated time at which success was reached, in s; negative (-1.0) until then.
float64 completion_time_s
# Name of the loaded scenario.
string scenario
# Seed the episode was reset with.
uint64 seed
# "realtime" (the sim steps on its own clock) or "lockstep" (one step per command).
string stepping_mode
# Whether the command watchdog holds the arm where it is, every joint at its current position (no
# fresh command within watchdog_timeout_s; stream commands, e.g. ros2 topic pub -r 60).
bool held_by_watchdog
# Every configured fault, with whether it acts at this step.
FaultStatus[] faults
# The reflex that stopped the arm and ended the episode as failed, named as libfranka
# names it (e.g. "reflex: joint_velocity_violation panda_joint5 at 0.42 s (...)"); empty while none.
string reflex
