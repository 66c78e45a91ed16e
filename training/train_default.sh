#!/usr/bin/env bash
# Trains the shipped default policy from scratch, as policies/default.json
# records it: three PPO stages, each starting from the previous stage's
# checkpoint (paper reward to learn to reach and open; then the grasp reward
# variant, first without and then with its drawer-speed terms), then exports
# and evaluates the result.
#
#     training/train_default.sh            # ~37 min of wall clock on the 2-core dev box
#     SEED=2 training/train_default.sh     # another seed
#
# Writes training/runs/{paper,grasp3_ft,grasp4_ft}_s$SEED/; the policy is
# training/runs/grasp4_ft_s$SEED/policy.onnx. Stage 2 of the shipped run was
# stopped by SIGTERM after 933 s; --max-minutes 16 here stands for that.
# Time-limited stages (--max-minutes) repeat exactly only on a machine of
# the same speed; --total-timesteps bounds make them repeat anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
SEED=${SEED:-1}
RUNS=training/runs

"$PY" training/ppo.py --exp-name "paper_s$SEED" --faults paper --reward paper --seed "$SEED" \
  --total-timesteps 614400 --max-minutes 0 --no-progress-bar
"$PY" training/ppo.py --exp-name "grasp3_ft_s$SEED" --faults paper --reward grasp --seed "$SEED" \
  --init-from "$RUNS/paper_s$SEED/checkpoints/best.pt" --torch-threads 1 --max-minutes 16 --no-progress-bar \
  --task assets/task_grasp_no_pull_terms.yaml
"$PY" training/ppo.py --exp-name "grasp4_ft_s$SEED" --faults paper --reward grasp --seed "$SEED" \
  --init-from "$RUNS/grasp3_ft_s$SEED/checkpoints/latest.pt" --torch-threads 1 --max-minutes 17 --no-progress-bar
cargo build --release -p ftc-cli --bin ftc
target/release/ftc eval --controller "$RUNS/grasp4_ft_s$SEED/policy.onnx" --scenarios paper --episodes 100 --seed 0
