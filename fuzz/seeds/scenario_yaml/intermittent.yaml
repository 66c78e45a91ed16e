name: intermittent
description: >-
  panda_joint3 stuck at 0 rad intermittently, the authors' pattern: each step t
  draws r1 in [0, 99], r2 in [200, 299], r3 in [400, 449]; broken when
  r1 <= t <= r2 or t >= r3
faults:
  - joint: panda_joint3
    model: { stuck_at: 0.0 }
    schedule: intermittent
