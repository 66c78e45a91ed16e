#!/usr/bin/env bash
# Sense->act latency of the whole control loop over DDS: panda_sim (realtime, at RATE Hz) and
# ik_baseline as separate processes on loopback, on a ROS domain of their own.
#
# The simulator measures it itself (nodes/src/sim/latency.rs, PandaSim::on_command): from the end
# of publishing a step's /joint_states to taking the first command after it. A realtime step taken
# before any command came for the previous state is a missed cycle (the drivers go on with the
# previous targets); the first command after a missed cycle may be a late answer and is not timed
# (a Float64MultiArray carries no stamp to match it exactly). At SIGTERM it prints one line, which
# this script reads:
#   panda_sim latency: commands N p50_us .. p90_us .. p99_us .. p999_us .. max_us .. mean_us ..
#     over_500us N missed_cycles N most_missed_in_a_row N steps N overruns N seconds S rate_hz R
# (overruns: steps the simulator itself could not start on time and skipped).
#
# Usage: scripts/bench_latency.sh [SECONDS]      (default 60)
# Environment: RATE (control_rate_hz, default 1000, at most 1000), IK_MODE (default
# ik-closed-loop: it re-solves the IK from the measured state every cycle), ROS_DOMAIN_ID (default
# 5, below the tests' 10..101; the nodes accept 0..101), CARGO_TARGET_DIR.
#
# Each step is one control period of the task (1/60 s of simulated time), so at 1 kHz an episode
# (500 steps) lasts 0.5 s of wall-clock time; after it the simulator holds the arm and the
# controller goes on answering every state, so the loop is timed over the whole run.
set -euo pipefail
cd "$(dirname "$0")/.."

DURATION=${1:-60}
RATE=${RATE:-1000}
IK_MODE=${IK_MODE:-ik-closed-loop}
DOMAIN=${ROS_DOMAIN_ID:-5}
TARGET_DIR=${CARGO_TARGET_DIR:-target}

cargo build --release -q -p ftc-nodes --bin panda_sim --bin ik_baseline
BIN="$TARGET_DIR/release"

LOGS=$(mktemp -d -t ftc-bench-latency.XXXXXX)
export ROS_DISTRO=jazzy ROS_DOMAIN_ID=$DOMAIN RUST_LOG=${RUST_LOG:-warn}
"$BIN/panda_sim" --ros-args -p stepping_mode:=realtime -p "control_rate_hz:=$RATE" \
    -p watchdog_timeout_s:=0.5 >"$LOGS/panda_sim.out" 2>"$LOGS/panda_sim.err" &
SIM=$!
"$BIN/ik_baseline" --ros-args -p "mode:=$IK_MODE" >"$LOGS/ik_baseline.out" 2>"$LOGS/ik_baseline.err" &
IK=$!
cleanup() { kill "$SIM" "$IK" 2>/dev/null || true; }
trap cleanup EXIT

echo "panda_sim at $RATE Hz + ik_baseline ($IK_MODE) on domain $DOMAIN for $DURATION s (logs: $LOGS)"
sleep "$DURATION"
for pid in "$SIM" "$IK"; do
    if ! kill -0 "$pid" 2>/dev/null; then
        echo "a node exited early; see $LOGS:" >&2
        tail -n 3 "$LOGS"/*.err >&2
        exit 1
    fi
done
kill -TERM "$SIM"
wait "$SIM" || true
kill -TERM "$IK"
wait "$IK" || true
trap - EXIT

LINE=$(grep '^panda_sim latency:' "$LOGS/panda_sim.out" || true)
if [[ -z $LINE ]]; then
    echo "panda_sim printed no latency line; see $LOGS" >&2
    tail -5 "$LOGS/panda_sim.err" >&2 || true
    exit 1
fi
echo "$LINE"
# Figures against the Franka's budget: <= 500 us from reading the state to sending the command.
awk -v budget=500 '{
    for (i = 3; i < NF; i += 2) v[$i] = $(i + 1)
    printf "sense->act over %d commands (%.0f s at %.0f Hz achieved): p50 %d us, p99 %d us, max %d us;",
        v["commands"], v["seconds"], v["rate_hz"], v["p50_us"], v["p99_us"], v["max_us"]
    printf " %d above %d us (%.2f %%); missed cycles %d of %d steps (%.2f %%, at most %d in a row);",
        v["over_500us"], budget, 100 * v["over_500us"] / (v["commands"] > 0 ? v["commands"] : 1),
        v["missed_cycles"], v["steps"], 100 * v["missed_cycles"] / (v["steps"] > 0 ? v["steps"] : 1),
        v["most_missed_in_a_row"]
    printf " sim overruns %d\n", v["overruns"]
}' <<<"$LINE"
