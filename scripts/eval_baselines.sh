#!/usr/bin/env bash
# The IK baselines over the paper's five scenarios, 100 seeded episodes each,
# in-process. Writes results/eval_<controller>.{md,csv,json,log}.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p ftc-cli
mkdir -p results
for c in ik ik-closed-loop ik-fault-aware ik-fault-aware-oracle ik-qp ik-qp-fault-aware ik-qp-fault-aware-oracle; do
  ./target/release/ftc eval --controller "$c" --scenarios paper --episodes "${EPISODES:-100}" --seed 0 \
    --json "results/eval_$c.json" --md "results/eval_$c.md" --csv "results/eval_$c.csv" | tee "results/eval_$c.log"
done
