#!/usr/bin/env bash
# The figures of the README's "Scale out": distributed eval with 1 and 2 local Ray nodes against
# in-process `ftc eval` on the same seeds, and the trainer's env steps/s with 1, 2 and 4 rollout actors.
# Starts and stops its own cluster (loopback; each node --num-cpus 2, this box has 2 cores).
#
#   scaleout/measure.sh [EPISODES] [TRAIN_STEPS]     # defaults 40 (per scenario, paper's 5), 122880
set -euo pipefail
cd "$(dirname "$0")/.."
episodes=${1:-40}
steps=${2:-122880}
py=.venv/bin/python
ray=.venv/bin/ray
ftc=${FTC:-target/release/ftc}
out=results/scaleout
mkdir -p "$out"
port=6390
# RAY_AUTH_MODE explicit: a loopback cluster without tokens, whatever ~/.ray/auth_token holds.
export RAY_USAGE_STATS_ENABLED=0 RAY_AUTH_MODE=disabled PYTHONPATH="$PWD/scaleout:$PWD/training${PYTHONPATH:+:$PYTHONPATH}"
trap '$ray stop --force >/dev/null 2>&1 || true' EXIT
start_head() { $ray start --head --port $port --num-cpus 2 --node-ip-address 127.0.0.1 --include-dashboard false --disable-usage-stats >/dev/null; }
add_node() { $ray start --address 127.0.0.1:$port --num-cpus 2 --node-ip-address 127.0.0.1 --disable-usage-stats >/dev/null; }

echo "== in-process ftc eval (ik-fault-aware, paper, $episodes episodes, seed 0)"
$ftc eval --controller ik-fault-aware --scenarios paper --episodes "$episodes" --seed 0 --json "$out/eval_local.json" | tail -1
for nodes in 1 2; do
    start_head
    [ "$nodes" = 2 ] && add_node
    echo "== ray eval, $nodes node(s)"
    $py -m ftc_ray eval --address 127.0.0.1:$port --controller ik-fault-aware --scenarios paper \
        --episodes "$episodes" --seed 0 --json "$out/eval_ray_${nodes}node.json" --no-progress | tail -1
    $ray stop --force >/dev/null
done
$py - "$out" <<'PY'
import json, sys
out = sys.argv[1]
local = json.load(open(f"{out}/eval_local.json"))
for n in (1, 2):
    r = json.load(open(f"{out}/eval_ray_{n}node.json"))
    same = [a["outcomes"] == b["outcomes"] for a, b in zip(r["scenarios"], local["scenarios"])]
    print(f"ray {n} node(s): {r['episodes_per_s']:.2f} episodes/s vs in-process {local['episodes_per_s']:.2f}; "
          f"outcomes equal: {all(same)}")
PY
start_head
add_node
for actors in 1 2 4; do
    echo "== ppo.py --ray, $actors actor(s), $steps steps"
    $py training/ppo.py --exp-name "scale_a$actors" --run-dir /tmp/ftc_scale --ray 127.0.0.1:$port \
        --ray-actors "$actors" --ray-actor-cpus 1 --total-timesteps "$steps" --max-minutes 0 --no-progress-bar \
        > "$out/train_ray_a$actors.log" 2>&1
done
echo "== ppo.py in-process, $steps steps"
$ray stop --force >/dev/null
$py training/ppo.py --exp-name scale_local --run-dir /tmp/ftc_scale --total-timesteps "$steps" --max-minutes 0 \
    --no-progress-bar > "$out/train_local.log" 2>&1
$py - "$out" <<'PY'
import csv, json, sys
out, res = sys.argv[1], {}
for name in ("local", "a1", "a2", "a4"):
    rows = list(csv.DictReader(open(f"/tmp/ftc_scale/scale_{name}/progress.csv")))
    last = rows[-1]
    steps, wall = int(last["global_step"]), float(last["time/wall_s"])
    sim = sum(float(r["time/sim_s"]) for r in rows)
    upd = sum(float(r["time/update_s"]) for r in rows)
    res[name] = {"env_steps": steps, "wall_s": wall, "env_steps_per_s": steps / wall,
                 "rollout_s": wall - upd, "update_s": upd, "slowest_actor_sim_s": sim}
    print(f"{name}: {steps / wall:.0f} env steps/s (update {upd / wall:.0%} of the time)")
json.dump(res, open(f"{out}/train.json", "w"), indent=2)
PY
