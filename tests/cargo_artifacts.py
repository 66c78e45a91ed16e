"""The workspace's Rust executables for the Python tests, built with one cargo command.

``cargo build --workspace --bins --examples`` (``--release`` when ``FTC_CARGO_PROFILE=release``)
selects the same features as ``cargo test --workspace``, so after the Rust tests it only links;
building package by package instead unifies features per package and recompiles dependencies
(tract, rapier, RustDDS) once more for each. ``CARGO`` and ``CARGO_TARGET_DIR`` are honoured:
the paths come from cargo's own artifact messages.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_cache: dict[tuple[str, str, str], Path] | None = None


class CargoBuildError(RuntimeError):
    """The build failed, or built nothing of the asked name."""


def build_command() -> list[str]:
    cmd = [os.environ.get("CARGO", "cargo"), "build", "--workspace", "--bins", "--examples"]
    cmd.append("--message-format=json-render-diagnostics")
    if os.environ.get("FTC_CARGO_PROFILE", "dev") == "release":
        cmd.append("--release")
    return cmd


def _package_name(package_id: str) -> str:
    # "path+file:///repo/nodes#ftc-nodes@0.1.0" or "path+file:///repo/ftc#0.1.0".
    url, _, rest = package_id.partition("#")
    name = rest.rpartition("@")[0] if "@" in rest else ""
    return name or url.rstrip("/").rsplit("/", 1)[-1]


def _build_all() -> dict[tuple[str, str, str], Path]:
    cmd = build_command()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800, check=False)
    if proc.returncode != 0:
        raise CargoBuildError(f"`{' '.join(cmd)}` failed:\n{proc.stderr[-4000:]}")
    found: dict[tuple[str, str, str], Path] = {}
    for line in proc.stdout.splitlines():
        try:
            msg = json.loads(line)
        except json.JSONDecodeError:
            continue
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        package = _package_name(msg["package_id"])
        for kind in msg["target"]["kind"]:
            found[(package, kind, msg["target"]["name"])] = Path(msg["executable"])
    return found


def executable(package: str, name: str, kind: str = "bin") -> Path:
    """The path of ``package``'s ``kind`` (``bin`` or ``example``) target ``name``; the first
    call builds every binary and example of the workspace."""
    global _cache
    if _cache is None:
        _cache = _build_all()
    try:
        return _cache[(package, kind, name)]
    except KeyError:
        known = ", ".join(sorted(f"{p}:{k}:{n}" for p, k, n in _cache))
        raise CargoBuildError(
            f"`{' '.join(build_command())}` built no {kind} `{name}` in {package} (built: {known})"
        ) from None
