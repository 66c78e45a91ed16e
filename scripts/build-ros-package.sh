#!/usr/bin/env bash
# Build the ament package `ftc` (ament/ftc: the node binaries, the assets and
# the default policy) with CMake and install it into a Python venv that holds
# the ROS 2 Jazzy wheels from PyPI, as scripts/build-interfaces.sh does for
# the interface packages, so that ament_index_python finds
# <venv>/lib/ftc/<node> the way `ros2 run ftc <node>` does.
#
# Usage: scripts/build-ros-package.sh <venv> [cargo args...]
#
# The cargo args (default: --workspace --bins) pick what cargo builds; give
# `--workspace --bins --examples`, the feature set of `cargo test
# --workspace`, to reuse a tree built by the tests (only links then).
# CARGO_TARGET_DIR, if set, is the target dir (default: the workspace's target/).
# Needs scripts/build-interfaces.sh first (it installs ament_cmake).
set -euo pipefail

[[ $# -ge 1 ]] || { echo "usage: $0 <venv> [cargo args...]" >&2; exit 2; }
VENV_ARG=$1
shift
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ -d $VENV_ARG ]] || { echo "error: venv '$VENV_ARG' does not exist" >&2; exit 1; }
VENV=$(cd "$VENV_ARG" && pwd)
[[ -x $VENV/bin/cmake ]] || {
  echo "error: no cmake in $VENV/bin: run scripts/build-interfaces.sh $VENV_ARG first" >&2
  exit 1
}
CARGO_ARGS=("$@")
[[ ${#CARGO_ARGS[@]} -gt 0 ]] || CARGO_ARGS=(--workspace --bins)
TARGET_DIR=${CARGO_TARGET_DIR:-$REPO/target}
[[ $TARGET_DIR == /* ]] || TARGET_DIR=$REPO/$TARGET_DIR

export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$PATH"
unset PYTHONHOME
export ROS_DISTRO=jazzy
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"

BUILD_DIR="$VENV/var/ftc_package/build"
mkdir -p "$BUILD_DIR"
LOG="$VENV/var/ftc_package"
START=$(date +%s)
IFS=';'
cmake_list="${CARGO_ARGS[*]}"
unset IFS
"$VENV/bin/cmake" -S "$REPO/ament/ftc" -B "$BUILD_DIR" -G Ninja \
  -DCMAKE_INSTALL_PREFIX="$VENV" \
  -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja" \
  -DPython3_EXECUTABLE="$VENV/bin/python" \
  -DBUILD_TESTING=OFF \
  -DFTC_CARGO_TARGET_DIR="$TARGET_DIR" \
  "-DFTC_CARGO_ARGS=$cmake_list" \
  >"$LOG/configure.log" 2>&1 || {
  tail -n 40 "$LOG/configure.log" >&2
  echo "error: configure failed; full log: $LOG/configure.log" >&2
  exit 1
}
"$VENV/bin/cmake" --build "$BUILD_DIR" >"$LOG/build.log" 2>&1 || {
  tail -n 40 "$LOG/build.log" >&2
  echo "error: build failed; full log: $LOG/build.log" >&2
  exit 1
}
"$VENV/bin/cmake" --install "$BUILD_DIR" >"$LOG/install.log" 2>&1 || {
  tail -n 40 "$LOG/install.log" >&2
  echo "error: install failed; full log: $LOG/install.log" >&2
  exit 1
}
echo "ftc built and installed into $VENV in $(($(date +%s) - START)) s ($VENV/lib/ftc)"
