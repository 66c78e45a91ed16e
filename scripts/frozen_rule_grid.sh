#!/usr/bin/env bash
# docs/ik_qp.md rule 7's table: `ik-qp-fault-aware` with each variant of the
# frozen-joint rule (`detect_frozen` in assets/controllers/ik_baseline.yaml),
# in the world with observation noise (σ 0.005 rad) and with a wrist locked
# mid-pull. Each variant runs on a copy of assets/ whose settings file has
# the rule replaced (`FTC_ASSETS`), so the shipped file is never edited.
#
#     NOISE_EPISODES=100 LOCKED_EPISODES=40 SEED=9200 scripts/frozen_rule_grid.sh
#
# Variants: "none" (rule removed) or "W,C,S,A" = window_steps,
# min_command_rad, max_motion_share, average_steps; default: the table's rows.
set -euo pipefail
cd "$(dirname "$0")/.."
NOISE_EPISODES="${NOISE_EPISODES:-100}"
LOCKED_EPISODES="${LOCKED_EPISODES:-40}"
SEED="${SEED:-9200}"
FTC="$PWD/target/release/ftc"
VARIANTS=("$@")
[ ${#VARIANTS[@]} -gt 0 ] || VARIANTS=(none "6,0.02,0.2,1" "10,0.025,0.2,2" "6,0.02,0.2,2" "8,0.02,0.2,2")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
rate() {
  python3 - "$1" <<'PY'
import json, sys
print(" ".join(f"{100 * s['success_strict_rate']:.1f}" for s in json.load(open(sys.argv[1]))["scenarios"]))
PY
}
echo "| rule | noise no_fault | noise fault_mid_motion | noise permanent | locked j5 works_first_half | locked j5 fault_mid_motion | locked j6 works_first_half | locked j6 fault_mid_motion |"
echo "|---|---|---|---|---|---|---|---|"
for v in "${VARIANTS[@]}"; do
  assets="$work/${v//[,.]/_}"
  cp -r assets "$assets"
  settings="$assets/controllers/ik_baseline.yaml"
  sed -i '/^detect_frozen:/d' "$settings"
  if [ "$v" != none ]; then
    IFS=, read -r w c s a <<< "$v"
    echo "detect_frozen: { window_steps: $w, min_command_rad: $c, max_motion_share: $s, average_steps: $a }" >> "$settings"
  fi
  export FTC_ASSETS="$assets"
  "$FTC" eval --controller ik-qp-fault-aware --scenarios no_fault,fault_mid_motion,permanent \
    --perturb obs_noise=0.005 --episodes "$NOISE_EPISODES" --seed "$SEED" --json "$work/noise.json" > /dev/null
  cells=$(rate "$work/noise.json")
  for j in panda_joint5 panda_joint6; do
    "$FTC" eval --controller ik-qp-fault-aware --scenarios works_first_half,fault_mid_motion \
      --fault-joint "$j" --fault-model locked --episodes "$LOCKED_EPISODES" --seed "$SEED" \
      --json "$work/locked.json" > /dev/null
    cells="$cells $(rate "$work/locked.json")"
  done
  echo "| $v | ${cells// / | } |"
done
