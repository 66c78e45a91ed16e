#!/usr/bin/env bash
# The project's test command (README, CI): formatting, lints, Rust unit and
# integration tests, and the Python side (ruff, pytest) where present.
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_DISTRO=jazzy
# The ROS tests reuse the release build of `cargo test --release` below.
export FTC_CARGO_PROFILE=release

cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace --release

if [ -d training ] || [ -d tests/ros ]; then
  scripts/setup-python.sh
  if [ -x training/build.sh ]; then training/build.sh .venv; fi
  if [ -x scripts/build-interfaces.sh ]; then scripts/build-interfaces.sh .venv; fi
  .venv/bin/ruff check training tests scripts
  .venv/bin/python -m pytest -q training tests
fi
