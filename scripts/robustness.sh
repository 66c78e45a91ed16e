#!/usr/bin/env bash
# The robustness table: each controller over the paper's scenarios in worlds
# that differ from the task, one perturbation at a time, at the magnitudes
# of issue 14 (`ftc eval --perturb`, core/src/perturb.rs), same seeds as the
# unperturbed run -> results/robustness/<controller>__<perturbation>.json,
# and the table on stdout.
#
#     EPISODES=50 scripts/robustness.sh policies/default.onnx ik-fault-aware
set -euo pipefail
cd "$(dirname "$0")/.."
EPISODES="${EPISODES:-50}"
SEED="${SEED:-0}"
SCENARIOS="${SCENARIOS:-no_fault,permanent,intermittent,works_first_half,works_second_half,fault_mid_motion}"
FTC=./target/release/ftc
PERTURBATIONS=(
  ""
  "drawer_friction=2,drawer_spring=2"
  "link_mass=1.1"
  "link_mass=0.9"
  "model_mass=0.9"
  "obs_noise=0.005"
  "action_delay=1"
)
mkdir -p results/robustness
for c in "$@"; do
  name=$(basename "$c" .onnx)
  for p in "${PERTURBATIONS[@]}"; do
    tag=${p:-none}
    "$FTC" eval --controller "$c" --scenarios "$SCENARIOS" --episodes "$EPISODES" --seed "$SEED" \
      ${p:+--perturb "$p"} --json "results/robustness/${name}__${tag//[=,]/_}.json" > /dev/null 2>&1
  done
done
python3 - "$@" <<'PY'
import json, sys, glob, os
ctrls = [os.path.basename(c).removesuffix(".onnx") for c in sys.argv[1:]]
rows = {}
for c in ctrls:
    for f in sorted(glob.glob(f"results/robustness/{c}__*.json")):
        d = json.load(open(f))
        p = d.get("perturbation") or "none"
        for s in d["scenarios"]:
            rows.setdefault((p, s["scenario"]), {})[c] = (
                f"{100 * s['success_strict_rate']:.0f} [{100 * s['success_strict_ci95_low']:.0f}, "
                f"{100 * s['success_strict_ci95_high']:.0f}]")
print("| perturbation | scenario | " + " | ".join(f"`{c}`" for c in ctrls) + " |")
print("|---|---|" + "---|" * len(ctrls))
order = sorted(rows, key=lambda k: (k[0] != "none", k[0], k[1]))
for k in order:
    print(f"| {k[0]} | {k[1]} | " + " | ".join(rows[k].get(c, "–") for c in ctrls) + " |")
PY
