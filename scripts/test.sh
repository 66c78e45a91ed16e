#!/usr/bin/env bash
# The project's test command (README, CI): formatting, lints, Rust unit and
# integration tests, and the Python side (ruff, pytest) where present. Each
# phase prints its wall time, so a slow CI run says where the time went.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_DISTRO=jazzy
# The Python tests use the release build of `cargo test --release` below.
export FTC_CARGO_PROFILE=release

t0=$SECONDS
phase() {
  echo "== [$((SECONDS - t0)) s] $*" >&2
  "$@"
}

phase cargo fmt --all -- --check
phase cargo clippy --workspace --all-targets -- -D warnings
# One after the other: the venv made while clippy compiles was slower on this
# 2-core box (pip's unpacking and byte-compiling takes CPU from rustc: 587 s
# for both from a fresh clone, against 410 s in sequence).
phase scripts/setup-python.sh
# The venv and the interface packages before the Rust tests: some check
# against the ROS 2 files installed there (msgs/tests/msg_files_match_structs.rs),
# and under CI=true a missing build product fails a test instead of skipping it.
phase scripts/build-interfaces.sh .venv
phase cargo test --workspace --release
# Every library (the Python extension's cdylib too), binary and example in one
# build with cargo test's features: little more than link steps here, and the
# Python tests' own build call (tests/cargo_artifacts.py) finds everything built.
phase cargo build --workspace --release --lib --bins --examples
phase training/build.sh .venv --prebuilt "${CARGO_TARGET_DIR:-target}/release/libftc_env.so"
# The ament package `ftc` into the venv (tests/ros/test_ros_package.py), from
# the binaries just built: the tests' feature set, so cargo only checks here.
phase scripts/build-ros-package.sh .venv --workspace --bins --examples
phase .venv/bin/ruff check training tests scripts scaleout
phase .venv/bin/python -m pytest -q --durations=15 training tests scaleout/tests
echo "== [$((SECONDS - t0)) s] all passed" >&2
