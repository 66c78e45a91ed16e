"""Moves a policy file from the old task version (FNV-1a of the task file's bytes, prefix
``task-fnv1a64:``) to the current one (ftc-core's ``task::task_version``: the parsed task
without its reward and success sections, and both parsed URDFs; prefix ``task-model-fnv1a64:``).

It re-stamps only what it can prove: the policy's old version must be the byte hash of the task
file given as ``--trained-on`` (so that file is the one the policy was trained on), and that file
must have the current task's new version (so the policy meets the same robot, drives, timing,
observation and action as today's task). Otherwise it refuses and changes nothing.

    .venv/bin/python training/migrate_task_version.py policies/default.onnx
    git show ea301cc:assets/task.yaml > assets/task_ea301cc.yaml
    .venv/bin/python training/migrate_task_version.py --trained-on assets/task_ea301cc.yaml \\
        policies/some_old_policy.onnx

(An old task file must sit in ``assets/`` so that its URDF paths resolve to the same URDFs.)
Exit status 0 when every file is current afterwards, 2 when one was refused.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

import ftc_env
import onnx

REPO = Path(__file__).resolve().parents[1]
LEGACY_PREFIX = "task-fnv1a64:"


def fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def migrate(policy: Path, trained_on: Path, current: str) -> str:
    model = onnx.load(str(policy))
    props = {p.key: p for p in model.metadata_props}
    if "task_version" not in props:
        raise ValueError(f"{policy}: no task_version in its metadata")
    old = props["task_version"].value
    if old == current:
        return f"{policy}: already {current}"
    legacy = f"{LEGACY_PREFIX}{fnv1a64(trained_on.read_bytes()):016x}"
    if old != legacy:
        raise ValueError(
            f"{policy}: task_version {old} is not {trained_on}'s byte hash {legacy}; "
            "give the task file it was trained on with --trained-on"
        )
    then = ftc_env.task_version(trained_on)
    if then != current:
        raise ValueError(
            f"{policy}: trained on {trained_on}, whose task is {then}, not today's {current}: "
            "the robot, drives, timing, observation or action changed; retrain"
        )
    props["task_version"].value = current
    onnx.save(model, str(policy))
    return f"{policy}: {old} -> {current} (sha256 {hashlib.sha256(policy.read_bytes()).hexdigest()})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("policies", nargs="+", type=Path)
    ap.add_argument("--trained-on", type=Path, default=REPO / "assets" / "task.yaml",
                    help="the task file the policies were trained on (default: assets/task.yaml)")
    args = ap.parse_args(argv)
    current = ftc_env.task_version()
    status = 0
    for policy in args.policies:
        try:
            print(migrate(policy, args.trained_on, current))
        except (ValueError, OSError) as e:
            print(f"refused: {e}", file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
