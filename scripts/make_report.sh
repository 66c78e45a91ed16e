#!/usr/bin/env bash
# The whole evaluation, in-process, reproducible by seed:
#   1. `ftc report`: every controller over the paper's five scenarios
#      (PAPER_EPISODES per scenario, default 100) and over the fault matrix
#      (each of the seven arm joints × the fault models paper/locked/limp/weak
#      × the paper's four schedules, EPISODES per cell, default 20), each cell
#      compared with the QP IK told which joint failed (ik-qp-fault-aware-oracle)
#      -> results/report.{md,csv,json}
#   1b. `ftc eval` per controller over the paper's five scenarios and
#      fault_mid_motion (PAPER_EPISODES each: the same episodes as the
#      report's headline cells)
#      -> results/eval_<controller>.{md,csv,json,log}, with every episode's outcome
#   2. per-step traces (`ftc episode --trace`) -> results/traces/*.csv:
#      the paper's IK with all joints working and with panda_joint3 stuck,
#      a successful and a failed episode of the shipped policy (the failed one
#      from the matrix cell where the policy did worst)
#   3. the plots (scripts/plots.py) -> results/plots/*.png
# STAGES=report,eval,traces,plots picks stages (default report,eval: the
# traces and plots pick a successful episode of the policy, and the shipped
# policy has none under the Franka's limits); MACHINE describes the box.
set -euo pipefail
cd "$(dirname "$0")/.."

EPISODES="${EPISODES:-20}"
PAPER_EPISODES="${PAPER_EPISODES:-100}"
SEED="${SEED:-0}"
POLICY="${POLICY:-policies/default.onnx}"
# The slow paper IK (its plan is solved per episode) last: a partial report is written after each controller.
CONTROLLERS="${CONTROLLERS:-$POLICY,ik-qp-fault-aware-oracle,ik-qp-fault-aware,ik-qp,ik-fault-aware-oracle,ik-fault-aware,ik-closed-loop,ik}"
MACHINE="${MACHINE:-2-core dev box, no GPU}"
STAGES="${STAGES:-report,eval}"
PYTHON="${PYTHON:-.venv/bin/python}"
FTC=./target/release/ftc

# The workspace build (shared with the tests and train_default.sh), not -p: a
# -p build unifies other features and recompiles most of the tree (~8 min here).
cargo build --release --workspace --bins
mkdir -p results/traces results/plots

if [[ ",$STAGES," == *,report,* ]]; then
  "$FTC" report --controllers "$CONTROLLERS" --joints all --models paper,locked,limp,weak \
    --episodes "$EPISODES" --paper-episodes "$PAPER_EPISODES" --seed "$SEED" \
    --machine "$MACHINE" --out results/report > /dev/null
  head -n 40 results/report.md
fi

if [[ ",$STAGES," == *,eval,* ]]; then
  IFS=, read -r -a ctrls <<< "$CONTROLLERS"
  for c in "${ctrls[@]}"; do
    name=$(basename "$c" .onnx)
    [[ "$c" == *.onnx ]] && name="policy_$name"
    "$FTC" eval --controller "$c" --scenarios all --episodes "$PAPER_EPISODES" --seed "$SEED" \
      --json "results/eval_$name.json" --md "results/eval_$name.md" --csv "results/eval_$name.csv" \
      | tee "results/eval_$name.log"
  done
fi

if [[ ",$STAGES," == *,traces,* ]]; then
  # `ftc episode` exits 1 when the drawer stays shut: expected for some traces.
  trace() {
    local rc=0
    "$FTC" episode "$@" || rc=$?
    [[ $rc -le 1 ]] || { echo "ftc episode $* failed (exit $rc)" >&2; exit "$rc"; }
  }
  trace --controller ik --scenario no_fault --seed "$SEED" --trace results/traces/ik_no_fault.csv
  trace --controller ik --scenario permanent --seed "$SEED" --trace results/traces/ik_permanent.csv
  # The policy episodes, chosen from the report: a success under the paper's
  # intermittent fault, and the first failure of the cell where it did worst.
  read -r OK_ARGS FAIL_ARGS < <("$PYTHON" - "$POLICY" <<'EOF'
import json, sys
policy = sys.argv[1]
rep = json.load(open("results/report.json"))
cells = [c for c in rep["cells"] if policy in c["results"]]
def args(c, seed):
    a = [f"--scenario={c['scenario']}", f"--seed={seed}"]
    if c["joint"]:
        a += [f"--fault-joint={c['joint']}", f"--fault-model={c['model']}"]
    return ",".join(a)
ok = next(c for c in cells if c["paper_cell"] and c["scenario"] == "intermittent")
okr = ok["results"][policy]
faulted = [c for c in cells if c["joint"] and c["results"][policy]["first_failure_seed"] is not None]
bad = min(faulted, key=lambda c: c["results"][policy]["success_rate"]) if faulted else None
print(args(ok, okr["first_success_seed"]),
      args(bad, bad["results"][policy]["first_failure_seed"]) if bad else "none")
EOF
  )
  IFS=, read -r -a ok <<< "$OK_ARGS"
  trace --controller "$POLICY" "${ok[@]}" --trace results/traces/policy_success.csv
  if [[ "$FAIL_ARGS" != none ]]; then
    IFS=, read -r -a bad <<< "$FAIL_ARGS"
    trace --controller "$POLICY" "${bad[@]}" --trace results/traces/policy_failure.csv
  else
    echo "the policy failed no episode of the report: no failure trace" >&2
    rm -f results/traces/policy_failure.csv
  fi
  printf '%s\n%s\n' "policy_success: ${OK_ARGS//,/ }" "policy_failure: ${FAIL_ARGS//,/ }" > results/traces/README.txt
  # (the arguments of `ftc episode --controller $POLICY ...` that reproduce each trace)
fi

if [[ ",$STAGES," == *,plots,* ]]; then
  # "policy_success: --scenario=S --seed=N --fault-joint=J --fault-model=M" -> "<what>: S, J M fault, seed N"
  title() {
    sed -n "s/^$1: //p" results/traces/README.txt | sed -E \
      -e 's/--scenario=([^ ]*)/\1,/' -e 's/--fault-joint=([^ ]*)/\1/' -e 's/--fault-model=([^ ]*)/\1 fault,/' \
      -e 's/--seed=([^ ]*)/seed \1/' -e 's/^(.*) (seed [0-9]*) (.*)$/\1 \3 \2/' | { read -r t; echo "$2: $t"; }
  }
  args=(--ik-nominal results/traces/ik_no_fault.csv --ik-stuck results/traces/ik_permanent.csv
        --policy-success results/traces/policy_success.csv --out results/plots
        --success-title "$(title policy_success "$POLICY, a success")")
  if [[ -f results/traces/policy_failure.csv ]]; then
    args+=(--policy-failure results/traces/policy_failure.csv
           --failure-title "$(title policy_failure "$POLICY, a failure")")
  fi
  "$PYTHON" scripts/plots.py "${args[@]}"
fi
