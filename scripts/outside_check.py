#!/usr/bin/env python3
"""A check of the simulator from outside its code: only the physics-rate traces of `ftc episode
--trace-rate physics` (positions, as they moved) and the URDFs, read by Pinocchio and Coal.

For every episode it runs (controllers x scenarios x seeds, seeds of your choosing), it computes:
- joint speeds by finite differences of the traced positions, against the Franka's FCI velocity
  limits (written here from the FCI table, not read from the repository's limits file; the two are
  compared): no healthy joint may pass its limit in an episode that did not end in a reflex;
- joint accelerations by second differences, in fault-free episodes: none past its FCI limit;
- the distance of each finger pad's collision box to the handle bar's cylinder (forward kinematics of
  both URDFs at the traced joint positions and drawer opening, placed as the task file places them):
  in at least 95 % of the pull steps the trace marks as grasped, both pads within 2 mm of the bar.

    .venv/bin/python scripts/outside_check.py --controllers ik-fault-aware,policies/default.onnx \\
        --scenarios no_fault,permanent,fault_mid_motion --seeds 7001-7010 --json results/outside_check.json

Exit 0 when every check passes, 1 when one fails (the failures are listed), 2 on bad input.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import yaml

REPO = Path(__file__).resolve().parents[1]

# The FCI "Limits for Panda" table (frankaemika.github.io/docs/control_parameters.html), rad/s and rad/s².
FCI_VELOCITY = [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]
FCI_ACCELERATION = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
ARM = [f"panda_joint{i}" for i in range(1, 8)]
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
# Both pads this close to the bar (m), in this share of the grasped pull steps.
PAD_GAP_M = 0.002
GRASPED_SHARE = 0.95


def placement(xyz_rpy: dict) -> pin.SE3:
    return pin.SE3(pin.rpy.rpyToMatrix(*xyz_rpy["rpy"]), np.array(xyz_rpy["xyz"], dtype=float))


class Scene:
    """The two URDFs as Pinocchio models with their collision geometry, placed as the task file says."""

    def __init__(self, task: dict):
        assets = REPO / "assets"
        self.robot = pin.buildModelFromUrdf(str(assets / "panda.urdf"))
        self.robot_geom = pin.buildGeomFromUrdf(self.robot, str(assets / "panda.urdf"), pin.COLLISION)
        self.cabinet = pin.buildModelFromUrdf(str(assets / "cabinet.urdf"))
        self.cabinet_geom = pin.buildGeomFromUrdf(self.cabinet, str(assets / "cabinet.urdf"), pin.COLLISION)
        scene = task["scene"]
        self.robot_base = placement(scene["robot_base"])
        self.cabinet_base = placement(scene["cabinet_base"])
        self.rdata, self.rgdata = self.robot.createData(), self.robot_geom.createData()
        self.cdata, self.cgdata = self.cabinet.createData(), self.cabinet_geom.createData()
        self.pads = [self.geometry(self.robot_geom, link) for link in ("panda_leftfinger", "panda_rightfinger")]
        bar = [i for i, g in enumerate(self.cabinet_geom.geometryObjects)
               if self.cabinet.frames[g.parentFrame].name == "drawer_handle_top"
               and isinstance(g.geometry, coal.Cylinder)]
        if len(bar) != 1:
            raise SystemExit("cabinet.urdf: expected one cylinder (the bar) on drawer_handle_top")
        self.bar = bar[0]
        self.robot_index = {n: self.robot.idx_qs[self.robot.getJointId(n)] for n in ARM + FINGERS}
        self.drawer_index = self.cabinet.idx_qs[self.cabinet.getJointId("drawer_top_joint")]

    def geometry(self, geom: pin.GeometryModel, link: str) -> int:
        found = [i for i, g in enumerate(geom.geometryObjects) if g.name.startswith(link)]
        if len(found) != 1:
            raise SystemExit(f"panda.urdf: expected one collision box on {link}, found {len(found)}")
        return found[0]

    def pad_gaps(self, q9: np.ndarray, drawer: float) -> tuple[float, float]:
        """The distance (m) of each pad's box to the bar's cylinder."""
        q = pin.neutral(self.robot)
        for name, v in zip(ARM + FINGERS, q9, strict=True):
            q[self.robot_index[name]] = v
        pin.updateGeometryPlacements(self.robot, self.rdata, self.robot_geom, self.rgdata, q)
        qc = pin.neutral(self.cabinet)
        qc[self.drawer_index] = drawer
        pin.updateGeometryPlacements(self.cabinet, self.cdata, self.cabinet_geom, self.cgdata, qc)
        bar_pose = self.cabinet_base * self.cgdata.oMg[self.bar]
        bar = self.cabinet_geom.geometryObjects[self.bar].geometry
        gaps = []
        for pad in self.pads:
            pad_pose = self.robot_base * self.rgdata.oMg[pad]
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            coal.distance(self.robot_geom.geometryObjects[pad].geometry, coal.Transform3s(pad_pose.rotation, pad_pose.translation),
                          bar, coal.Transform3s(bar_pose.rotation, bar_pose.translation), req, res)
            gaps.append(res.min_distance)
        return gaps[0], gaps[1]


def read_trace(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if len(rows) < 3:
        raise SystemExit(f"{path}: {len(rows)} rows, too short to differentiate")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def faulted_joints(scenario: str) -> set[str]:
    spec = yaml.safe_load((REPO / "assets/scenarios" / f"{scenario}.yaml").read_text())
    return {f["joint"] for f in spec.get("faults") or []}


def check_episode(scene: Scene, trace: dict[str, np.ndarray], faulted: set[str]) -> dict:
    t = trace["time_s"]
    dt = np.diff(t)
    q = np.stack([trace[f"q{i}"] for i in range(1, 8)], axis=1)
    speed = np.abs(np.diff(q, axis=0)) / dt[:, None]
    accel = np.abs(np.diff(np.diff(q, axis=0) / dt[:, None], axis=0)) / dt[1:, None]
    reflex = bool(trace["reflex"][-1] > 0.5)
    # The traces round positions to 7 decimals: a finite difference is off by at most this much, so a
    # speed or acceleration counts as past its limit only beyond it.
    tol_v = 2 * 0.5e-7 / dt.min()
    tol_a = 4 * 0.5e-7 / dt.min() ** 2
    out = {"physics_steps": len(t), "reflex": reflex, "velocity_violations": [], "acceleration_violations": []}
    for j, name in enumerate(ARM):
        peak_v, peak_a = float(speed[:, j].max()), float(accel[:, j].max())
        out[f"{name}_peak_speed_ratio"] = peak_v / FCI_VELOCITY[j]
        out[f"{name}_peak_acceleration_ratio"] = peak_a / FCI_ACCELERATION[j]
        if name not in faulted and not reflex and peak_v > FCI_VELOCITY[j] + tol_v:
            out["velocity_violations"].append(f"{name} {peak_v:.3f} > {FCI_VELOCITY[j]} rad/s")
        if not faulted and peak_a > FCI_ACCELERATION[j] + tol_a:
            out["acceleration_violations"].append(f"{name} {peak_a:.2f} > {FCI_ACCELERATION[j]} rad/s²")
    # Pull steps marked grasped: the drawer moving out with the grasp flag on.
    moving = np.concatenate([[False], np.diff(trace["drawer_m"]) > 1e-6])
    rows = np.nonzero((trace["grasping"] > 0.5) & moving)[0]
    both = 0
    worst = -np.inf
    for r in rows:
        q9 = np.array([trace[f"q{i}"][r] for i in range(1, 8)] + [trace["finger1"][r], trace["finger2"][r]])
        g = scene.pad_gaps(q9, trace["drawer_m"][r])
        worst = max(worst, *g)
        both += int(max(g) <= PAD_GAP_M)
    out["grasped_pull_steps"] = len(rows)
    out["both_pads_within_2mm_share"] = both / len(rows) if len(rows) else None
    out["worst_pad_gap_m"] = float(worst) if len(rows) else None
    return out


def seeds(spec: str) -> list[int]:
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ftc", default=str(REPO / "target/release/ftc"))
    p.add_argument("--controllers", default="ik-fault-aware,ik-qp-fault-aware-oracle,policies/default.onnx")
    p.add_argument("--scenarios", default="no_fault,permanent,intermittent,works_second_half,fault_mid_motion")
    p.add_argument("--seeds", default="7001-7010", help="e.g. 7001-7010 or 3,9,27")
    p.add_argument("--json", default=None, help="write every episode's figures here")
    a = p.parse_args(argv)
    task = yaml.safe_load((REPO / "assets/task.yaml").read_text())
    limits = yaml.safe_load((REPO / "assets/franka_limits.yaml").read_text())["joints"]
    if [limits[j]["velocity"] for j in ARM] != FCI_VELOCITY or [limits[j]["acceleration"] for j in ARM] != \
            FCI_ACCELERATION:
        print("assets/franka_limits.yaml differs from the FCI table written here", file=sys.stderr)
        return 1
    scene = Scene(task)
    episodes, failures = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for controller in a.controllers.split(","):
            for scenario in a.scenarios.split(","):
                faulted = faulted_joints(scenario)
                for seed in seeds(a.seeds):
                    path = Path(tmp) / "trace.csv"
                    run = subprocess.run([a.ftc, "episode", "--controller", controller, "--scenario", scenario,
                                          "--seed", str(seed), "--trace", str(path), "--trace-rate", "physics"],
                                         cwd=REPO, capture_output=True, text=True, check=False)
                    if run.returncode not in (0, 1):
                        print(f"ftc episode failed: {run.stderr}", file=sys.stderr)
                        return 2
                    e = check_episode(scene, read_trace(path), faulted)
                    e.update(controller=controller, scenario=scenario, seed=seed,
                             success=run.returncode == 0, outcome=run.stdout.strip())
                    episodes.append(e)
                    where = f"{controller} / {scenario} / seed {seed}"
                    failures += [f"{where}: speed {v}" for v in e["velocity_violations"]]
                    failures += [f"{where}: acceleration {v}" for v in e["acceleration_violations"]]
                    share = e["both_pads_within_2mm_share"]
                    if share is not None and share < GRASPED_SHARE:
                        failures.append(f"{where}: both pads within 2 mm in {share:.1%} of "
                                        f"{e['grasped_pull_steps']} grasped pull steps")
    grasped = [e for e in episodes if e["grasped_pull_steps"]]
    pooled = (sum(e["both_pads_within_2mm_share"] * e["grasped_pull_steps"] for e in grasped)
              / max(1, sum(e["grasped_pull_steps"] for e in grasped)))
    summary = {
        "episodes": len(episodes),
        "ended_in_reflex": sum(e["reflex"] for e in episodes),
        "fault_free_episodes": sum(1 for e in episodes if not faulted_joints(e["scenario"])),
        "episodes_with_grasped_pull": len(grasped),
        "both_pads_within_2mm_share_pooled": pooled,
        "worst_pad_gap_m_on_grasped_pull": max((e["worst_pad_gap_m"] for e in grasped), default=None),
        "peak_healthy_speed_ratio_without_reflex": max(
            (e[f"{j}_peak_speed_ratio"] for e in episodes if not e["reflex"] for j in ARM
             if j not in faulted_joints(e["scenario"])), default=None),
        "peak_acceleration_ratio_fault_free": max(
            (e[f"{j}_peak_acceleration_ratio"] for e in episodes if not faulted_joints(e["scenario"])
             for j in ARM), default=None),
        "failures": failures,
    }
    print(json.dumps(summary, indent=2))
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"command": " ".join(sys.argv), "summary": summary,
                                            "episodes": episodes}, indent=2))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
