"""Lets a policy trained on an earlier task model be *evaluated* on today's.

The policy runtime refuses a policy whose ``task_version`` is not today's task
(the physics, drives, timing, observation or action changed). To measure how an
old policy fares under new physics (issue 11: the Franka's limits, reflexes,
self-collision), this re-stamps it with today's version and keeps the one it was
trained on as ``trained_task_version``, with a note saying it was not retrained.
It refuses a policy whose observation or action layout differs from today's
contract (those are checked again at load). The graph is unchanged.

    .venv/bin/python training/restamp_for_evaluation.py policies/an_old_policy.onnx

``--version`` gives today's version by hand; by default it comes from ``ftc_env``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import onnx

REPO = Path(__file__).resolve().parents[1]
NOTE = (
    "re-stamped for evaluation on a later task model by training/restamp_for_evaluation.py; "
    "not retrained: trained_task_version is the model it was trained on"
)


def current_version() -> str:
    import ftc_env

    return ftc_env.task_version(REPO / "assets" / "task.yaml")


def commit() -> str:
    out = subprocess.run(
        ["git", "-C", str(REPO), "describe", "--always", "--dirty"],
        capture_output=True,
        text=True,
        check=False,
    )
    return out.stdout.strip() or "unknown"


def restamp(policy: Path, version: str) -> str:
    model = onnx.load(str(policy))
    props = {p.key: p for p in model.metadata_props}
    if "task_version" not in props:
        raise ValueError(f"{policy}: no task_version in its metadata")
    old = props["task_version"].value
    if old == version:
        return f"{policy}: already {version}"
    if "trained_task_version" not in props:
        entry = model.metadata_props.add()
        entry.key, entry.value = "trained_task_version", old
    for key, value in (("restamped", f"{NOTE} (at {commit()})"),):
        if key in props:
            props[key].value = value
        else:
            entry = model.metadata_props.add()
            entry.key, entry.value = key, value
    props["task_version"].value = version
    onnx.save(model, str(policy))
    return f"{policy}: {old} -> {version} (trained_task_version kept)"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("policies", nargs="+", type=Path)
    ap.add_argument("--version", help="today's task version (default: from ftc_env)")
    args = ap.parse_args()
    version = args.version or current_version()
    status = 0
    for p in args.policies:
        try:
            print(restamp(p, version))
        except ValueError as e:
            print(e, file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
