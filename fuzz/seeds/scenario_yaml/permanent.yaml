name: permanent
description: panda_joint3 stuck at 0 rad for the whole episode (the authors' fault)
faults:
  - joint: panda_joint3
    model: { stuck_at: 0.0 }
    schedule: always
