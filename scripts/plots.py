"""The evaluation's figures (PNG) from per-step traces written by `ftc episode --trace`.

(a) ``ik_ee_path.png``: the end-effector (TCP) path against the desired
    p_i -> p_d -> p_p path, for the paper's IK with every joint working and
    with panda_joint3 stuck (the paper's figure), side and top views.
(b) ``policy_success.png`` / ``policy_failure.png``: a policy episode's drawer
    opening and joint angles over time, with the periods of an active fault
    shaded.

The traces come from the core (TCP by its forward kinematics, the desired path
by the IK baseline's own trajectory); this script only draws them.

    python scripts/plots.py --ik-nominal results/traces/ik_no_fault.csv \
        --ik-stuck results/traces/ik_permanent.csv \
        --policy-success results/traces/policy_success.csv \
        --policy-failure results/traces/policy_failure.csv --out results/plots
"""

from __future__ import annotations

import argparse
import csv
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

#: Success threshold of the drawer task, m (assets/task.yaml).
DRAWER_OPEN_M = 0.37


def read_csv(path: Path) -> dict[str, list[str]]:
    """Columns of a CSV file by header name (values as strings)."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no rows")
    return {k: [r[k] for r in rows] for k in rows[0]}


def floats(col: list[str]) -> list[float]:
    return [float(v) for v in col]


def path_file(trace: Path) -> Path:
    """The desired-path file written beside a trace (`x.csv` -> `x.path.csv`)."""
    return trace.with_suffix(".path.csv")


def fault_spans(time: list[float], flags: list[bool]) -> list[tuple[float, float]]:
    """Maximal time intervals where `flags` holds (a row's flag covers the
    control step that ended at its time)."""
    spans: list[tuple[float, float]] = []
    start = None
    dt = time[1] - time[0] if len(time) > 1 else 1 / 60
    for t, f in zip(time, flags):
        if f and start is None:
            start = t - dt
        elif not f and start is not None:
            spans.append((start, t - dt))
            start = None
    if start is not None:
        spans.append((start, time[-1]))
    return spans


def plot_ee_paths(traces: list[tuple[str, Path]], out: Path) -> Path:
    """Figure (a): actual vs desired TCP path, side (x-z) and top (x-y) views."""
    fig, axes = plt.subplots(len(traces), 2, figsize=(11, 4.6 * len(traces)), squeeze=False)
    for row, (title, trace) in enumerate(traces):
        tr = read_csv(trace)
        des = read_csv(path_file(trace))
        keys = {k: i for i, k in enumerate(des["key"]) if k}
        timed = [i for i, k in enumerate(des["key"]) if not k]
        opened = max(floats(tr["drawer_m"])) > DRAWER_OPEN_M
        for col, (a, b, label) in enumerate([("x", "z", "side view"), ("x", "y", "top view")]):
            ax = axes[row][col]
            ax.plot(
                [float(des[a][i]) for i in timed],
                [float(des[b][i]) for i in timed],
                "--",
                color="0.45",
                lw=1.5,
                label="desired path",
            )
            ax.plot(floats(tr[f"tcp_{a}"]), floats(tr[f"tcp_{b}"]), color="C0", lw=2, label="TCP (measured joints, FK)")
            for k, marker in (("p_i", "o"), ("p_d", "s"), ("p_p", "^")):
                if k in keys:
                    i = keys[k]
                    ax.plot(float(des[a][i]), float(des[b][i]), marker, color="C3", ms=8)
                    ax.annotate(k, (float(des[a][i]), float(des[b][i])), textcoords="offset points", xytext=(6, 6))
            ax.set_xlabel(f"{a} (m, world)")
            ax.set_ylabel(f"{b} (m, world)")
            ax.set_aspect("equal", adjustable="datalim")
            ax.grid(alpha=0.3)
            ax.set_title(
                f"{title} — drawer {'opened' if opened else 'NOT opened'}\n{label}",
                fontsize=10,
            )
            if row == 0 and col == 0:
                ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    target = out / "ik_ee_path.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def plot_episode(title: str, trace: Path, target: Path) -> Path:
    """Figure (b): drawer opening and the seven joint angles over time, fault periods shaded."""
    tr = read_csv(trace)
    t = floats(tr["time_s"])
    faults = [[v == "1" for v in tr[f"fault_j{j}"]] for j in range(1, 8)]
    any_fault = [any(f[i] for f in faults) for i in range(len(t))]
    faulted = [j + 1 for j in range(7) if any(faults[j])]
    spans = fault_spans(t, any_fault)
    fig, (ax_d, ax_q) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, gridspec_kw={"height_ratios": [1, 2]})
    for ax in (ax_d, ax_q):
        for k, (a, b) in enumerate(spans):
            ax.axvspan(a, b, color="C3", alpha=0.15, lw=0, label="fault active" if k == 0 else None)
    drawer = floats(tr["drawer_m"])
    ax_d.plot(t, drawer, color="k", lw=2, label="drawer opening")
    ax_d.axhline(DRAWER_OPEN_M, color="C2", ls="--", lw=1, label=f"success {DRAWER_OPEN_M} m")
    ax_d.set_ylabel("drawer (m)")
    ax_d.grid(alpha=0.3)
    ax_d.legend(loc="upper left", fontsize=8)
    opened = max(drawer) > DRAWER_OPEN_M
    verdict = f"drawer {'opened' if opened else 'NOT opened'}"
    ax_d.set_title(textwrap.fill(f"{title} — {verdict}", 100), fontsize=10)
    for j in range(1, 8):
        lw = 2.5 if j in faulted else 1.2
        ax_q.plot(t, floats(tr[f"q{j}"]), lw=lw, label=f"panda_joint{j}" + (" (faulted)" if j in faulted else ""))
    ax_q.set_xlabel("time (s)")
    ax_q.set_ylabel("joint angle (rad)")
    ax_q.grid(alpha=0.3)
    ax_q.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8)
    fig.tight_layout()
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def main(argv: list[str] | None = None) -> list[Path]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ik-nominal", type=Path, help="trace of the paper's IK, no fault")
    p.add_argument("--ik-stuck", type=Path, help="trace of the paper's IK, panda_joint3 stuck")
    p.add_argument("--policy-success", type=Path, help="trace of a successful policy episode")
    p.add_argument("--policy-failure", type=Path, help="trace of a failed policy episode")
    p.add_argument("--success-title", default="Policy, successful episode")
    p.add_argument("--failure-title", default="Policy, failed episode")
    p.add_argument("--out", type=Path, default=Path("results/plots"))
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    made = []
    ik = [(t, f) for t, f in (("IK, all joints working", a.ik_nominal), ("IK, panda_joint3 stuck at 0 rad", a.ik_stuck)) if f]
    if ik:
        made.append(plot_ee_paths(ik, a.out))
    if a.policy_success:
        made.append(plot_episode(a.success_title, a.policy_success, a.out / "policy_success.png"))
    if a.policy_failure:
        made.append(plot_episode(a.failure_title, a.policy_failure, a.out / "policy_failure.png"))
    if not made:
        p.error("no trace given")
    for m in made:
        print(f"wrote {m}")
    return made


if __name__ == "__main__":
    main()
