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
phase cargo test --workspace --release
# Every binary and example in one build with cargo test's features: a no-op
# link step here, and the Python tests' own build call (tests/cargo_artifacts.py)
# finds everything built.
phase cargo build --workspace --release --bins --examples

if [ -d training ] || [ -d tests/ros ]; then
  phase scripts/setup-python.sh
  if [ -x training/build.sh ]; then phase training/build.sh .venv; fi
  if [ -x scripts/build-interfaces.sh ]; then phase scripts/build-interfaces.sh .venv; fi
  phase .venv/bin/ruff check training tests scripts
  phase .venv/bin/python -m pytest -q --durations=15 training tests
fi
echo "== [$((SECONDS - t0)) s] all passed" >&2
