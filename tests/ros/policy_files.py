"""Policy files for the ``ppo_policy`` node: the shipped one, ftc-policy's fixtures, and the
identities the node reports for them.

The fixtures (policy/tests/fixtures, made by make_fixtures.py) carry a fixed placeholder
``task_version``, so that task edits leave them valid for the Rust tests; a test that needs the
task check to pass sets ``TASK_VERSION``, the shipped task's, in their metadata.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import build_products
from ros_harness import REPO

# The training binding (``training/build.sh <venv>``), for the task version;
# without it the importing test module is skipped (a failure under CI).
ftc_env = build_products.require_module("ftc_env", "the training binding ftc_env", "training/build.sh <venv>")

SHIPPED = REPO / "policies" / "default.onnx"
FIXTURES = REPO / "policy" / "tests" / "fixtures"

# The shipped task's version, as ftc-core computes it (through the training binding, so that
# it is not written twice).
TASK_VERSION = ftc_env.task_version()


def sha256(path: Path) -> str:
    """A policy file's content hash as ActivePolicy and swap_policy report it."""
    return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
