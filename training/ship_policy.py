"""Ships a trained run's policy as policies/<name>.onnx with its record, policies/<name>.json.

    python training/ship_policy.py training/runs/default_s1 --name default [--eval results/eval.json]

The record says how to make the policy again: the exact command, the commit it was trained from, the env
steps, the wall time and the machine, all read from the ONNX metadata the trainer wrote (`trained_with`)
and from this machine. A policy trained from a tree with uncommitted changes (`-dirty` commit) cannot be
reproduced from the repository and is refused.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shutil
import sys
from pathlib import Path

import onnx

REPO = Path(__file__).resolve().parent.parent


def machine() -> str:
    """This machine in words: CPU model, cores, memory."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = ""
    try:
        kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f", {kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    return f"{cpu}, {os.cpu_count()} cores{mem}, no GPU"


def train_command(run: Path, commit: str, trained_with: dict) -> str:
    """The one command that trains this run again from its commit.

    `training/train_default.sh` names its runs `default_s<SEED>`; any other run is the trainer's own
    command line, as it recorded it.
    """
    seed = trained_with.get("seed")
    if run.name == f"default_s{seed}":
        return f"git checkout {commit[:12]} && SEED={seed} training/train_default.sh"
    command = trained_with.get("command") or ""
    if not command.startswith("python "):
        raise SystemExit(f"ship_policy: {run} records no trainer command ({command!r})")
    return f"git checkout {commit[:12]} && .venv/bin/{command}"


def ship(run: Path, name: str, which: str, evaluation: Path | None) -> dict:
    src = run / f"{which}.onnx"
    model = onnx.load(str(src))
    meta = {p.key: p.value for p in model.metadata_props}
    trained_with = json.loads(meta["trained_with"])
    commit = trained_with.get("git_commit", "unknown")
    if commit.endswith("-dirty") or commit == "unknown":
        raise SystemExit(f"ship_policy: {src} was trained from commit {commit!r}, not a clean commit; "
                         "commit the tree and train again (training/train_default.sh)")
    out = REPO / "policies" / f"{name}.onnx"
    shutil.copyfile(src, out)
    record = {
        "policy": str(out.relative_to(REPO)),
        "sha256": hashlib.sha256(out.read_bytes()).hexdigest(),
        "from_run": str(run.relative_to(REPO)) if run.is_relative_to(REPO) else str(run),
        "which": f"{which}.onnx (best.onnx: the iterate with the best strict success over the last "
                 "training episodes; policy.onnx: the last iterate)",
        "train_command": train_command(run, commit, trained_with),
        "command": trained_with.get("command"),
        "git_commit": commit,
        "env_steps": trained_with.get("env_steps"),
        "wall_s": trained_with.get("wall_s"),
        "seed": trained_with.get("seed"),
        "machine": machine(),
        "contract": {k: meta[k] for k in ("contract_version", "task_version", "action_interface",
                                          "residual_base_config", "control_period_s") if k in meta},
        "trained_with": trained_with,
    }
    last = run / "policy.onnx"
    if which == "best" and last.exists():
        # The run went on past the best iterate: what the whole command cost.
        whole = json.loads({p.key: p.value for p in onnx.load(str(last)).metadata_props}["trained_with"])
        record["run_env_steps"] = whole.get("env_steps")
        record["run_wall_s"] = whole.get("wall_s")
        record["run_iterations"] = whole.get("iterations")
    csv = run / "progress.csv"
    if csv.exists():
        shutil.copyfile(csv, REPO / "policies" / f"{name}_training.csv")
        record["training_csv"] = f"policies/{name}_training.csv"
    png = run / "rewards.png"
    if png.exists():
        shutil.copyfile(png, REPO / "policies" / f"{name}_rewards.png")
        record["rewards_png"] = f"policies/{name}_rewards.png"
    if evaluation is not None:
        record["evaluation"] = json.loads(evaluation.read_text())
    (REPO / "policies" / f"{name}.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", type=Path, help="the run folder (training/runs/<exp-name>)")
    p.add_argument("--name", default="default", help="policies/<name>.onnx (default: default)")
    p.add_argument("--which", default="policy", choices=["best", "policy"],
                   help="policy.onnx (the last iterate, default) or best.onnx (the iterate with the best strict "
                        "success over the last 256 training episodes: a noisy choice, selected on the same "
                        "episodes it is judged by)")
    p.add_argument("--eval", type=Path, default=None, help="an `ftc eval --json` file to keep in the record")
    a = p.parse_args(argv)
    r = ship(a.run.resolve(), a.name, a.which, a.eval)
    print(f"shipped {r['policy']} ({r['sha256'][:12]}) from {r['git_commit'][:12]}, {r['env_steps']} env steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
