name: works_second_half
description: >-
  panda_joint3 stuck at 0 rad for steps 0-254, then works from step 255 on
  (the paper's "joint works second half"; fault active in the first half)
faults:
  - joint: panda_joint3
    model: { stuck_at: 0.0 }
    schedule: { first_half: { switch: 255 } }
