#!/usr/bin/env bash
# Trains the shipped default policy from scratch in one PPO run, bounded by
# env steps (not wall clock) and seeded, then evaluates it:
#
#     training/train_default.sh                 # from a clean commit
#     SEED=2 training/train_default.sh          # another seed
#     STEPS=200000 ALLOW_DIRTY=1 training/train_default.sh   # a short try on a dirty tree
#
# The policy is a residual one (docs/policy.md): each control step the
# fault-blind-at-start, self-detecting QP IK controller `ik-qp-fault-aware`
# (the yardstick's mode with its own fault detector, never told the fault)
# proposes the joint targets, and the network corrects them by at most
# 0.05 rad per arm joint and 5 mm per finger, through a low-pass of factor
# 0.5 per step (the `:0.5` of the interface): passed straight on, the mean
# action's step-to-step jitter while the hand pressed the bar made the arm's
# measured acceleration overshoot panda_joint2's limit (7.5 rad/s²) in 4 of
# 40 fault-free episodes; low-passed, in none. The actor has a memory: its
# last 4 frames of observation and previous action (--history-frames 4,
# 67 ms; ftc_core::task::ObservationHistory). It trains with a fault drawn
# per episode over all 7 arm joints, the four fault models and every
# schedule (the paper's four, first_half and onset) or none; the actor never
# sees the fault, the critic does. Exploration on the arm starts small
# (--init-log-std -4: 0.9 mrad of noise on its targets), since a few
# millimetres of hand jitter while holding the bar already push it past the
# Panda's 40 N collision threshold; on the fingers it is larger (-1.5: 1 mm),
# which costs no episode. With so small a spread a KL of 0.008 per update
# (the default target) moves the mean by ~0.1 sigma and the learning rate
# collapsed to 3e-5 in a first try, so the KL target here is 0.03.
#
# Writes training/runs/default_s$SEED/. `training/ship_policy.py RUN --which
# best` copies its best.onnx (the one evaluated below) to policies/default.onnx
# with the metadata JSON (refused from a dirty tree). On the QP base the best
# iterate comes early: later ones lose episodes to cartesian reflexes
# (docs/policy.md), so the last iterate is not the one shipped. In both runs
# of the 3,276,800-step recipe before the smoothing, the best iterate came at
# 110,592 steps; this one runs 1,638,400.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
SEED=${SEED:-1}
STEPS=${STEPS:-1638400}
RUNS=training/runs

if [[ -n "$(git status --porcelain)" && "${ALLOW_DIRTY:-0}" != 1 ]]; then
  echo "train_default.sh: the tree has uncommitted changes; a shipped policy comes from a clean commit" >&2
  echo "  (ALLOW_DIRTY=1 trains anyway; ship_policy.py will refuse the result)" >&2
  exit 2
fi

"$PY" training/ppo.py --exp-name "default_s$SEED" --seed "$SEED" \
  --faults all --reward grasp --action-interface residual:ik-qp-fault-aware:0.05:0.005:0.5 --history-frames 4 \
  --init-log-std -4 --init-log-std-fingers -1.5 --kl-target 0.03 --total-timesteps "$STEPS" --max-minutes 0 --no-progress-bar
cargo build --release --workspace --bins   # the workspace build (shared with the tests), not -p: its features differ
target/release/ftc eval --controller "$RUNS/default_s$SEED/best.onnx" --scenarios all --episodes 100 --seed 0
