#!/usr/bin/env bash
# skrl's PPO (training/examples/skrl_ppo.py) against the project's trainer
# (training/ppo.py) at the same step count and settings, seeds 1 and 2, one run
# at a time. Writes results/skrl_vs_ppo/*.json and a summary line per run.
#
#   training/examples/compare_skrl.sh [STEPS]     # default 600000
set -euo pipefail
cd "$(dirname "$0")/../.."
steps=${1:-600000}
out=results/skrl_vs_ppo
mkdir -p "$out"
py=.venv/bin/python
for seed in 1 2; do
    $py training/ppo.py --exp-name "cmp_ppo_s$seed" --run-dir /tmp/ftc_cmp --seed "$seed" \
        --total-timesteps "$steps" --max-minutes 0 --no-progress-bar > "$out/ppo_s$seed.log" 2>&1
    $py - "$seed" "$out/ppo_s$seed.json" <<'PY'
import csv, json, sys
seed, path = int(sys.argv[1]), sys.argv[2]
rows = list(csv.DictReader(open(f"/tmp/ftc_cmp/cmp_ppo_s{seed}/progress.csv")))
last = rows[-1]
out = {"library": "ppo.py", "seed": seed, "env_steps": int(last["global_step"]),
       "window_success_rate": float(last["window/success_rate"]),
       "window_success_strict_rate": float(last["window/success_strict_rate"]),
       "window_return": float(last["window/return"]),
       "window_drawer_travel_m": float(last["window/drawer_travel_m"]),
       "wall_s": float(last.get("time/wall_s", "nan") or "nan")}
json.dump(out, open(path, "w"), indent=2)
print(json.dumps(out))
PY
    $py training/examples/skrl_ppo.py --timesteps "$steps" --seed "$seed" --json "$out/skrl_s$seed.json" \
        > "$out/skrl_s$seed.log" 2>&1
    tail -1 "$out/skrl_s$seed.log"
done
