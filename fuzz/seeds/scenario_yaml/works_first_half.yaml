name: works_first_half
description: >-
  panda_joint3 works for steps 0-254, then is stuck at 0 rad from step 255 on
  (the paper's "joint works first half"; fault active in the second half)
faults:
  - joint: panda_joint3
    model: { stuck_at: 0.0 }
    schedule: { second_half: { switch: 255 } }
