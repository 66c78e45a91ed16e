name: unknown_joint
faults:
  - joint: panda_joint8
    model: locked
    schedule: always
