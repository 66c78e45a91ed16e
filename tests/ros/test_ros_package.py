"""The ament package `ftc` (ament/ftc) as a ROS 2 user runs it: built and installed into the venv by
scripts/build-ros-package.sh (as `colcon build` installs it into a workspace), each executable resolved
through ament_index_python the way `ros2 run ftc NODE` resolves it, and the installed binaries using the
installed assets and default policy, not the checkout's."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import build_products
import pytest
from ros_harness import ros_env

EXECUTABLES = ("panda_sim", "ik_baseline", "ppo_policy", "ftc_composed", "ftc_recorder", "ftc")
PREFIX = Path(sys.prefix)

ament_index_python = build_products.require_module(
    "ament_index_python", "ament_index_python (the ROS 2 wheels)", "scripts/setup-python.sh"
)
if not (PREFIX / "share/ament_index/resource_index/packages/ftc").is_file():
    build_products.missing("the ament package ftc in the venv", "scripts/build-ros-package.sh .venv")


@pytest.fixture(autouse=True)
def sourced(monkeypatch):
    """The venv's prefix on AMENT_PREFIX_PATH, as sourcing a workspace's setup script puts it."""
    monkeypatch.setenv("AMENT_PREFIX_PATH", os.pathsep.join(
        p for p in (str(PREFIX), os.environ.get("AMENT_PREFIX_PATH", "")) if p))


def ros2_run_executables(package: str) -> dict[str, Path]:
    """What `ros2 run PACKAGE` may run: the executable files under `<prefix>/lib/PACKAGE` of the
    package's prefix in the ament index (ros2run's `get_executable_paths`)."""
    prefix = Path(ament_index_python.get_package_prefix(package))
    base = prefix / "lib" / package
    return {p.name: p for p in base.rglob("*") if p.is_file() and os.access(p, os.X_OK)}


def test_every_node_resolves_as_ros2_run_finds_it_and_starts():
    found = ros2_run_executables("ftc")
    assert set(EXECUTABLES) <= set(found), f"ros2 run ftc finds {sorted(found)}"
    share = Path(ament_index_python.get_package_share_directory("ftc"))
    assert (share / "package.xml").is_file() and (share / "policies/default.onnx").is_file()
    for name in EXECUTABLES:
        out = subprocess.run([str(found[name]), "--help"], capture_output=True, text=True, timeout=60,
                             check=False)
        assert out.returncode == 0, f"{name} --help: {out.stderr}"
        assert out.stdout.strip(), f"{name} --help printed nothing"


def test_the_installed_binaries_read_the_installed_assets(tmp_path):
    """A copy of the install (lib/ftc and share/ftc) under another prefix runs an episode from a
    directory outside the checkout, and takes its scenario files from that prefix's share/ftc."""
    found = ros2_run_executables("ftc")
    prefix = tmp_path / "prefix"
    shutil.copytree(found["ftc"].parent, prefix / "lib/ftc")
    shutil.copytree(Path(ament_index_python.get_package_share_directory("ftc")), prefix / "share/ftc")
    env = {k: v for k, v in os.environ.items() if k != "FTC_ASSETS"}
    ftc = prefix / "lib/ftc/ftc"
    ok = subprocess.run([str(ftc), "episode", "--controller", "ik", "--scenario", "permanent", "--seed", "4"],
                        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False)
    assert ok.returncode in (0, 1), ok.stderr  # 1: the drawer stayed shut (a fault), not an error
    assert "permanent" in ok.stdout + ok.stderr
    (prefix / "share/ftc/assets/scenarios/permanent.yaml").unlink()
    gone = subprocess.run([str(ftc), "episode", "--scenario", "permanent"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=60, check=False)
    assert gone.returncode != 0
    assert str(prefix / "share/ftc/assets") in gone.stderr, gone.stderr


def test_the_installed_policy_node_loads_the_installed_default_policy(domain_id, tmp_path):
    ppo = ros2_run_executables("ftc")["ppo_policy"]
    share = Path(ament_index_python.get_package_share_directory("ftc"))
    proc = subprocess.Popen([str(ppo)], cwd=tmp_path, env=ros_env(domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert line.startswith("ppo_policy ready"), f"{line!r} {err}"
    running = re.search(r"running policy (\S+) \(", line)
    assert running, line
    assert Path(running[1]).resolve() == (share / "policies/default.onnx").resolve(), line
