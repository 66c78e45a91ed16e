name: bad_values
faults:
  - joint: panda_joint3
    model: { weak: .nan }
    schedule: { window: { start: 300, end: 10 } }
