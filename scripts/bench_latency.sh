#!/usr/bin/env bash
# Sense->act latency of the whole control loop at RATE Hz, on a ROS domain of its own: over DDS,
# with panda_sim (realtime) and ik_baseline as separate processes on loopback, and/or composed,
# with ftc_composed running both in one process (--composed, --both; see Usage).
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
# Usage: scripts/bench_latency.sh [--composed | --both] [SECONDS]      (default 60)
#   (no option)  the separate processes over DDS, as above;
#   --composed   ftc_composed instead: the simulator and the controller in one process and one
#                thread (nodes/src/composed/), the state and the command handed over in memory, the
#                state still published on DDS for observers. It measures at the same two points
#                with the same code (PandaSim::state_published / on_command) and prints
#                `ftc_composed latency:` with the same keys; its missed cycles are ticks lost to
#                late wake-ups of the loop (wake_*: how late each cycle started after its tick);
#   --both       the separate processes, then the composed mode, SECONDS each, on the same machine.
# Environment: RATE (control_rate_hz, default 1000, at most 1000), IK_MODE (default
# ik-closed-loop: it re-solves the IK from the measured state every cycle), CONTROLLER (the
# composed mode's controller: an IK mode or a policy file such as policies/default.onnx; default
# IK_MODE), ROS_DOMAIN_ID (default 5, below the tests' 10..101; the nodes accept 0..101),
# CARGO_TARGET_DIR, RT_PRIO (if set, every process runs under `chrt -f RT_PRIO`: SCHED_FIFO, as a
# robot's control threads would; needs CAP_SYS_NICE).
#
# Each step is one control period of the task (1/60 s of simulated time), so at 1 kHz an episode
# (500 steps) lasts 0.5 s of wall-clock time; after it the simulator holds the arm and the
# controller goes on answering every state, so the loop is timed over the whole run.
set -euo pipefail
cd "$(dirname "$0")/.."

MODES=separate
case ${1:-} in
--composed) MODES=composed; shift ;;
--both) MODES="separate composed"; shift ;;
-*) echo "unknown option $1 (use --composed or --both)" >&2; exit 2 ;;
esac
DURATION=${1:-60}
RATE=${RATE:-1000}
IK_MODE=${IK_MODE:-ik-closed-loop}
# The composed mode's controller: an IK mode or a policy file (*.onnx).
CONTROLLER=${CONTROLLER:-$IK_MODE}
DOMAIN=${ROS_DOMAIN_ID:-5}
TARGET_DIR=${CARGO_TARGET_DIR:-target}

cargo build --release -q -p ftc-nodes --bin panda_sim --bin ik_baseline --bin ftc_composed
BIN="$TARGET_DIR/release"
export ROS_DISTRO=jazzy ROS_DOMAIN_ID=$DOMAIN RUST_LOG=${RUST_LOG:-warn}

# Figures against the Franka's budget: <= 500 us from reading the state to sending the command.
summarize() {
    awk -v budget=500 -v mode="$1" '{
        for (i = 3; i < NF; i += 2) v[$i] = $(i + 1)
        printf "%s: sense->act over %d commands (%.0f s at %.0f Hz achieved): p50 %d us, p99 %d us, max %d us;",
            mode, v["commands"], v["seconds"], v["rate_hz"], v["p50_us"], v["p99_us"], v["max_us"]
        printf " %d above %d us (%.2f %%); missed cycles %d of %d steps (%.2f %%, at most %d in a row);",
            v["over_500us"], budget, 100 * v["over_500us"] / (v["commands"] > 0 ? v["commands"] : 1),
            v["missed_cycles"], v["steps"], 100 * v["missed_cycles"] / (v["steps"] > 0 ? v["steps"] : 1),
            v["most_missed_in_a_row"]
        printf " sim overruns %d", v["overruns"]
        if ("wake_p50_us" in v)
            printf "; loop wake-up late by p50 %d us, p99 %d us, max %d us", v["wake_p50_us"], v["wake_p99_us"], v["wake_max_us"]
        if ("pass_p50_us" in v)
            printf "; a whole pass p50 %d us, p99 %d us, max %d us", v["pass_p50_us"], v["pass_p99_us"], v["pass_max_us"]
        printf "\n"
    }' <<<"$2"
}

# Stops the processes (the one printing the line first), then prints and summarizes its line.
finish() {
    local mode=$1 prefix=$2 out=$3 logs=$4
    shift 4
    for pid in "$@"; do
        if ! kill -0 "$pid" 2>/dev/null; then
            echo "a node exited early; see $logs:" >&2
            tail -n 3 "$logs"/*.err >&2
            exit 1
        fi
    done
    for pid in "$@"; do
        kill -TERM "$pid"
        wait "$pid" || true
    done
    local line
    line=$(grep "^$prefix latency:" "$out" || true)
    if [[ -z $line ]]; then
        echo "$prefix printed no latency line; see $logs" >&2
        tail -5 "$logs"/*.err >&2 || true
        exit 1
    fi
    echo "$line"
    summarize "$mode" "$line"
}

RUN=()
if [[ -n ${RT_PRIO:-} ]]; then
    RUN=(chrt -f "$RT_PRIO")
    echo "every process under SCHED_FIFO priority $RT_PRIO"
fi
LOGS=$(mktemp -d -t ftc-bench-latency.XXXXXX)
PIDS=()
cleanup() { for pid in "${PIDS[@]}"; do kill "$pid" 2>/dev/null || true; done; }
trap cleanup EXIT

for mode in $MODES; do
    if [[ $mode == separate ]]; then
        "${RUN[@]}" "$BIN/panda_sim" --ros-args -p stepping_mode:=realtime -p "control_rate_hz:=$RATE" \
            -p watchdog_timeout_s:=0.5 >"$LOGS/panda_sim.out" 2>"$LOGS/panda_sim.err" &
        SIM=$!
        "${RUN[@]}" "$BIN/ik_baseline" --ros-args -p "mode:=$IK_MODE" >"$LOGS/ik_baseline.out" 2>"$LOGS/ik_baseline.err" &
        IK=$!
        PIDS=("$SIM" "$IK")
        echo "separate: panda_sim at $RATE Hz + ik_baseline ($IK_MODE) on domain $DOMAIN for $DURATION s (logs: $LOGS)"
        sleep "$DURATION"
        finish separate panda_sim "$LOGS/panda_sim.out" "$LOGS" "$SIM" "$IK"
    else
        "${RUN[@]}" "$BIN/ftc_composed" --ros-args -p "controller:=$CONTROLLER" -p "control_rate_hz:=$RATE" \
            -p watchdog_timeout_s:=0.5 >"$LOGS/ftc_composed.out" 2>"$LOGS/ftc_composed.err" &
        COMPOSED=$!
        PIDS=("$COMPOSED")
        echo "composed: ftc_composed at $RATE Hz with $CONTROLLER on domain $DOMAIN for $DURATION s (logs: $LOGS)"
        sleep "$DURATION"
        finish composed ftc_composed "$LOGS/ftc_composed.out" "$LOGS" "$COMPOSED"
    fi
    PIDS=()
done
trap - EXIT
