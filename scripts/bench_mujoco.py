#!/usr/bin/env python3
"""The Panda and its drawer in MuJoCo next to ftc's rapier scene, same run.

Builds the MuJoCo model from OUR assets (assets/panda.urdf and
assets/cabinet.urdf through MuJoCo's URDF importer, joined with MjSpec and
placed as assets/task.yaml places them), with the task's drives and scene as
assets/task.yaml declares them: position actuators with the arm's and the
fingers' stiffness, damping and effort limits, gravity compensation routed
through the actuators (so it counts against the same limits, as in ftc), the
arm's and fingers' armature, the drawer's closing spring and damping (plus the
URDF's runner damping and Coulomb friction), contact friction, the floor, the
self-collision pairs, dt and decimation.

It first runs ftc's Rust bench (`cargo bench -p ftc-core --bench env` with
FTC_BENCH_SKIP_CRITERION=1), which prints rapier's figures and hands over
one closed-loop IK episode of joint targets (reach, grasp, pull the drawer
open). MuJoCo then runs the same three motions: hold the start pose, small
sines around it (free space), and the IK episode's targets replayed open
loop (contact), each timed both from a Python loop (`mj_step(m, d, 2)` per
control step) and in C (`mujoco.rollout`, no Python per step). Figures are
control steps per second, median of --repeats runs, by the CPU time of the
measuring thread (robust to a loaded machine) and by the wall clock.

    .venv/bin/python scripts/bench_mujoco.py [--repeats 9] [--no-cargo JSON]
    .venv/bin/python scripts/bench_mujoco.py --quick    # < 2 min: 3 repeats, C rollouts only

The last line is `rapier/mujoco per-step: holding X.XX, contact Y.YY`: the
per-step cost ratio of ftc's DrawerEnv to MuJoCo's C rollout, holding the
start pose in free space and in the IK episode's grasp-and-pull phase.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import yaml
from mujoco import rollout

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT / "assets"

TASK = yaml.safe_load((ASSETS / "task.yaml").read_text())
ARM = TASK["robot"]["arm_joints"]
FINGERS = TASK["robot"]["finger_joints"]
_ACT = TASK["actuators"]
ARM_EFFORT = [float(x) for x in _ACT["arm"]["effort"]]
ARM_KP, ARM_KV = float(_ACT["arm"]["stiffness"]), float(_ACT["arm"]["damping"])
FINGER_KP, FINGER_KV = float(_ACT["fingers"]["stiffness"]), float(_ACT["fingers"]["damping"])
FINGER_EFFORT = float(_ACT["fingers"]["effort"])
ARM_ARMATURE, FINGER_ARMATURE = float(_ACT["arm_armature"]), float(_ACT["finger_armature"])
DRAWER_JOINT = TASK["drawer"]["joint"]
DRAWER_STIFFNESS = float(TASK["drawer"]["closing_stiffness"])
DRAWER_CLOSING_DAMPING = float(TASK["drawer"]["closing_damping"])  # added to the URDF runner damping
_SCENE = TASK["scene"]
ROBOT_POS, ROBOT_YAW = tuple(_SCENE["robot_base"]["xyz"]), float(_SCENE["robot_base"]["rpy"][2])
CABINET_POS = tuple(_SCENE["cabinet_base"]["xyz"])
DT, DECIMATION = float(TASK["timing"]["physics_dt_s"]), int(TASK["timing"]["decimation"])
FRICTION = float(_SCENE["friction"])
FLOOR = _SCENE["floor"]
SELF_COLLISION = [tuple(p) for p in _SCENE["self_collision"]]
SINE_AMPLITUDE, SINE_PERIOD = 0.15, 2.0
FREE_STEPS = 1000

# Collision classes as in ftc: the arm touches the cabinet, the drawer and
# the floor; the drawer never touches the carcass; the arm's links touch each
# other only in the task's self-collision pairs (explicit contact pairs).
ARM_BIT, CABINET_BIT, DRAWER_BIT, FLOOR_BIT = 1, 2, 4, 8

def collision_link(body: str) -> str:
    """The self-collision link a robot body counts as: links named in no pair
    (the hand, the fingers) count as the nearest arm link above them (link 7)."""
    named = {name for pair in SELF_COLLISION for name in pair}
    return body if body in named else "panda_link7"


def build_model() -> tuple[mujoco.MjModel, dict]:
    """The MuJoCo model of the scene, and the names it uses."""
    robot = mujoco.MjSpec.from_file(str(ASSETS / "panda.urdf"))
    cabinet = mujoco.MjSpec.from_file(str(ASSETS / "cabinet.urdf"))
    # The TCP frame is a massless fixed link; keep it as a site.
    tcp = robot.body("panda_hand_tcp")
    tcp.add_site(name="tcp")

    link_geoms: dict[str, list[str]] = {}
    for b in robot.bodies:
        for i, g in enumerate(b.geoms):
            g.name = f"{b.name}_geom{i}"
            g.contype, g.conaffinity = ARM_BIT, CABINET_BIT | DRAWER_BIT | FLOOR_BIT
            g.friction = [FRICTION, 0.005, 0.0001]
            link_geoms.setdefault(collision_link(b.name), []).append(g.name)
    for b in robot.bodies:
        if b.name not in ("world", "panda_link0"):
            b.gravcomp = 1.0
    for j in robot.joints:
        j.armature = ARM_ARMATURE if j.name in ARM else FINGER_ARMATURE
        j.damping = [0.0, 0.0, 0.0]
        j.actgravcomp = 1
        effort = ARM_EFFORT[ARM.index(j.name)] if j.name in ARM else FINGER_EFFORT
        j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.actfrcrange = [-effort, effort]

    for i, g in enumerate(cabinet.body("drawer_handle_top").geoms):
        g.name = f"handle{i}"
    drawer_bodies = {"drawer_top", "drawer_handle_top"}
    for b in cabinet.bodies:
        for g in b.geoms:
            g.contype = DRAWER_BIT if b.name in drawer_bodies else CABINET_BIT
            g.conaffinity = ARM_BIT
            g.friction = [FRICTION, 0.005, 0.0001]
    dj = cabinet.joint(DRAWER_JOINT)
    # MuJoCo 4 keeps damping and stiffness as polynomials: [linear, quadratic, cubic].
    dj.damping = [dj.damping[0] + DRAWER_CLOSING_DAMPING, 0.0, 0.0]
    dj.stiffness = [DRAWER_STIFFNESS, 0.0, 0.0]
    dj.springref = 0.0

    spec = mujoco.MjSpec()
    spec.modelname = "ftc_drawer"
    # Merge fixed links into their parents, as ftc's rapier builder does.
    spec.compiler.fusestatic = True
    spec.option.timestep = DT
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    half = ROBOT_YAW / 2.0
    rframe = spec.worldbody.add_frame(pos=list(ROBOT_POS), quat=[math.cos(half), 0.0, 0.0, math.sin(half)])
    cframe = spec.worldbody.add_frame(pos=list(CABINET_POS), quat=[1.0, 0.0, 0.0, 0.0])
    spec.attach(robot, frame=rframe, prefix="robot/")
    spec.attach(cabinet, frame=cframe, prefix="cabinet/")
    sx, sy, sz = (float(x) for x in FLOOR["size_m"])
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_BOX, size=[sx / 2, sy / 2, sz / 2],
        pos=[0.0, 0.0, float(FLOOR["top_z_m"]) - sz / 2], contype=FLOOR_BIT, conaffinity=ARM_BIT,
        friction=[FRICTION, 0.005, 0.0001],
    )
    for a, b in SELF_COLLISION:
        for ga in link_geoms.get(a, []):
            for gb in link_geoms.get(b, []):
                spec.add_pair(geomname1="robot/" + ga, geomname2="robot/" + gb, condim=3,
                              friction=[FRICTION, FRICTION, 0.005, 0.0001, 0.0001])

    for name in ARM + FINGERS:
        j = spec.joint("robot/" + name)
        a = spec.add_actuator(name=name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if name in ARM:
            kp, kv, effort = ARM_KP, ARM_KV, ARM_EFFORT[ARM.index(name)]
        else:
            kp, kv, effort = FINGER_KP, FINGER_KV, FINGER_EFFORT
        a.set_to_position(kp=kp, kv=kv)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-effort, effort]
        # Targets are clamped into the joint's limits, as ftc's drivers do.
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.ctrlrange = list(j.range)

    model = spec.compile()
    names = {
        "qpos": [model.joint("robot/" + n).qposadr[0] for n in ARM + FINGERS],
        "drawer_qpos": model.joint("cabinet/" + DRAWER_JOINT).qposadr[0],
        "left": model.body("robot/panda_leftfinger").id,
        "right": model.body("robot/panda_rightfinger").id,
        "handle_geoms": {g for g in range(model.ngeom) if model.geom(g).name.startswith("cabinet/handle")},
    }
    return model, names


def start_state(model, names, q0) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[names["qpos"]] = q0
    d.qpos[names["drawer_qpos"]] = 0.0
    d.ctrl[:] = q0
    mujoco.mj_forward(model, d)
    return d


def grasping(model, d, names) -> bool:
    """Both finger pads touch the handle bar."""
    touch = {names["left"]: False, names["right"]: False}
    for c in d.contact[: d.ncon]:
        for g, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            b = model.geom_bodyid[g]
            if b in touch and other in names["handle_geoms"]:
                touch[b] = True
    return all(touch.values())


def sine_targets(q0, n, dt):
    k = np.arange(n)[:, None]
    t = np.tile(np.asarray(q0, float), (n, 1))
    w = 2.0 * math.pi / SINE_PERIOD
    t[:, :7] += SINE_AMPLITUDE * np.sin(w * k * dt + np.arange(7)[None, :])
    return t


def timed(repeats, fn):
    """Median (and spread) of control steps per second by thread CPU time and wall clock."""
    fn()
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.thread_time(), time.perf_counter()
        n = fn()
        cpu.append(n / (time.thread_time() - c0))
        wall.append(n / (time.perf_counter() - w0))
    return {
        "cpu": statistics.median(cpu),
        "wall": statistics.median(wall),
        "wall_min": min(wall),
        "wall_max": max(wall),
    }


def python_loop(model, names, q0, targets):
    d = start_state(model, names, q0)

    def run():
        mujoco.mj_resetData(model, d)
        d.qpos[names["qpos"]] = q0
        d.ctrl[:] = q0
        mujoco.mj_forward(model, d)
        for t in targets:
            d.ctrl[:] = t
            mujoco.mj_step(model, d, DECIMATION)
        return len(targets)

    return run


def c_rollout(model, names, q0, targets, state0=None):
    d = start_state(model, names, q0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    if state0 is None:
        state0 = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, d, state0, spec)
    control = np.repeat(np.asarray(targets, float), DECIMATION, axis=0)[None]
    n = control.shape[1]
    state = np.empty((1, n, mujoco.mj_stateSize(model, spec)))
    sensordata = np.empty((1, n, model.nsensordata))

    def run():
        rollout.rollout(model, d, state0[None], control, state=state, sensordata=sensordata)
        return len(targets)

    return run


def replay_check(model, names, q0, targets):
    """Runs the IK episode's targets once: drawer opening and grasp steps, and
    the full physics state at the first grasping step (for the phase timing)."""
    d = start_state(model, names, q0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    drawer, grasp, first = [], [], None
    first_state = None
    niter, ncon = [], []
    for k, t in enumerate(targets):
        d.ctrl[:] = t
        for _ in range(DECIMATION):
            mujoco.mj_step(model, d)
            niter.append(int(d.solver_niter[0]))
            ncon.append(int(d.ncon))
        drawer.append(float(d.qpos[names["drawer_qpos"]]))
        g = grasping(model, d, names)
        grasp.append(g)
        if g and first is None:
            first = k + 1
            s = np.empty(mujoco.mj_stateSize(model, spec))
            mujoco.mj_getState(model, d, s, spec)
            first_state = s
    stats = {
        "solver_iterations_mean": float(np.mean(niter)),
        "solver_iterations_max": int(max(niter)),
        "contacts_mean": float(np.mean(ncon)),
        "contacts_max": int(max(ncon)),
    }
    return drawer, grasp, (first, first_state), stats


def run_cargo(json_path: Path, repeats: int) -> None:
    env = dict(os.environ, FTC_BENCH_JSON=str(json_path), FTC_BENCH_SKIP_CRITERION="1", FTC_BENCH_REPEATS=str(repeats))
    cmd = ["cargo", "bench", "-p", "ftc-core", "--bench", "env"]
    print("$ FTC_BENCH_SKIP_CRITERION=1 " + " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=ROOT, env=env, check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--quick", action="store_true", help="3 repeats and MuJoCo's C rollouts only (< 2 min)")
    ap.add_argument("--no-cargo", metavar="JSON", help="reuse a JSON written by the Rust bench instead of running it")
    ap.add_argument("--out", metavar="JSON", help="write the figures here")
    args = ap.parse_args()
    if args.quick:
        args.repeats = min(args.repeats, 3)

    if args.no_cargo:
        json_path = Path(args.no_cargo)
    else:
        json_path = Path(tempfile.mkdtemp(prefix="ftc_bench_")) / "env.json"
        run_cargo(json_path, args.repeats)
    rust = json.loads(json_path.read_text())
    assert abs(rust["physics_dt_s"] - DT) < 1e-12 and rust["decimation"] == DECIMATION, "timing differs"
    q0 = np.asarray(rust["start"])
    ik = np.asarray(rust["targets"])
    ctl_dt = DT * DECIMATION

    model, names = build_model()
    print(
        f"\nMuJoCo {mujoco.__version__}: nq {model.nq}, nv {model.nv}, nu {model.nu}, nbody {model.nbody}, "
        f"ngeom {model.ngeom}, dt {model.opt.timestep:.5f} s, integrator implicitfast, "
        f"solver {mujoco.mjtSolver(model.opt.solver).name} ({model.opt.iterations} iterations max), "
        f"{DECIMATION} mj_step per control step; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}"
    )

    drawer, grasp, (first, first_state), solver = replay_check(model, names, q0, ik)
    n_grasp = sum(grasp)
    print(
        f"IK episode replayed open loop in MuJoCo: {len(ik)} steps, drawer {drawer[-1]:.3f} m at the end "
        f"(max {max(drawer):.3f}; rapier {rust['drawer'][-1]:.3f}), {n_grasp} steps grasping "
        f"(rapier {sum(rust['grasping'])}), first grasp at step {first}; per mj_step: "
        f"{solver['contacts_mean']:.1f} contacts (max {solver['contacts_max']}), "
        f"{solver['solver_iterations_mean']:.1f} Newton iterations (max {solver['solver_iterations_max']})"
    )

    cases = {
        "free_hold": np.tile(q0, (FREE_STEPS, 1)),
        "free_sine": sine_targets(q0, FREE_STEPS, ctl_dt),
        "contact_replay": ik,
    }
    mj = {}
    for name, targets in cases.items():
        if not args.quick:
            mj[name + "/python"] = timed(args.repeats, python_loop(model, names, q0, targets))
        mj[name + "/rollout"] = timed(args.repeats, c_rollout(model, names, q0, targets))
    if first is not None:
        mj["contact_grasp_phase/rollout"] = timed(
            args.repeats, c_rollout(model, names, q0, ik[first:], state0=first_state)
        )

    r = rust["results"]

    def rust_cpu(k):
        return r[k]["cpu"]["median"]

    print("\ncontrol steps/s (median; CPU time of the measuring thread, wall clock in brackets)")
    print(
        f"{'case':24} {'MuJoCo C rollout':>22} {'MuJoCo Python loop':>22} {'rapier bare scene':>22} {'rapier DrawerEnv':>22}"
    )
    rows = [
        ("free_hold", "physics_hold", "free_hold"),
        ("free_sine", "physics_sine", "free_sine"),
        ("contact_replay", "physics_contact_replay", "contact_replay"),
    ]
    ratios = {}
    fmt = lambda cpu, wall: f"{cpu:9.0f} [{wall:8.0f}]"
    for case, phys, envk in rows:
        ro, py = mj[case + "/rollout"], mj.get(case + "/python")
        rp, re_ = r[phys], r[envk]
        py_cell = fmt(py["cpu"], py["wall"]) if py else "-"
        print(
            f"{case:24} {fmt(ro['cpu'], ro['wall']):>22} {py_cell:>22} "
            f"{fmt(rp['cpu']['median'], rp['wall']['median']):>22} {fmt(re_['cpu']['median'], re_['wall']['median']):>22}"
        )
        # Per-step cost ratio = rate ratio inverted.
        ratios[case] = {
            "physics_vs_rollout": ro["cpu"] / rust_cpu(phys),
            "env_vs_rollout": ro["cpu"] / rust_cpu(envk),
        }
        if py:
            ratios[case]["env_vs_python_loop"] = py["cpu"] / rust_cpu(envk)
    if "contact_grasp_phase/rollout" in mj and "contact_replay_grasping" in r:
        ro = mj["contact_grasp_phase/rollout"]
        re_ = r["contact_replay_grasping"]
        print(
            f"{'grasp+pull phase':24} {fmt(ro['cpu'], ro['wall']):>22} {'':>22} {'':>22} "
            f"{fmt(re_['cpu']['median'], re_['wall']['median']):>22}"
        )
        ratios["grasp_phase"] = {"env_vs_rollout": ro["cpu"] / rust_cpu("contact_replay_grasping")}

    print("\nper-step cost ratio rapier / MuJoCo (CPU time; > 1 means rapier is slower)")
    for case, v in ratios.items():
        print("  " + case + ": " + ", ".join(f"{k} {x:.1f}x" for k, x in v.items()))

    contact = ratios.get("grasp_phase", {}).get("env_vs_rollout", float("nan"))
    headline = {"holding": ratios["free_hold"]["env_vs_rollout"], "contact": contact}
    if args.out:
        Path(args.out).write_text(
            json.dumps(
                {
                    "mujoco": mj,
                    "rapier": r,
                    "ratios": ratios,
                    "headline": headline,
                    "mujoco_replay": {"drawer_end": drawer[-1], "grasp_steps": n_grasp, **solver},
                },
                indent=1,
            )
        )
    print(f"rapier/mujoco per-step: holding {headline['holding']:.2f}, contact {headline['contact']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
