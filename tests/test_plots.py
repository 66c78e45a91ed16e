"""scripts/plots.py draws its figures from small traces in the format of `ftc episode --trace`."""

import csv
import importlib.util
import math
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def load_plots():
    spec = importlib.util.spec_from_file_location("plots", REPO / "scripts" / "plots.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_trace(path: Path, steps: int, faulted_joint: int | None) -> None:
    """A small trace: the TCP sweeping in and out, the drawer opening, a fault
    on `faulted_joint` (1-based) during the middle third; and its path file."""
    header = (
        ["step", "time_s"]
        + [f"q{j}" for j in range(1, 8)]
        + ["finger1", "finger2"]
        + [f"target_q{j}" for j in range(1, 8)]
        + ["target_finger1", "target_finger2"]
        + ["tcp_x", "tcp_y", "tcp_z", "desired_x", "desired_y", "desired_z", "phase", "drawer_m"]
        + [f"fault_j{j}" for j in range(1, 8)]
        + ["grasping"]
    )
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for k in range(steps + 1):
            t = k / 60
            s = k / steps
            q = [math.sin(s * 3 + j) for j in range(7)]
            tcp = [0.6 - 0.2 * s, 0.0, 0.6 - 0.2 * s]
            active = faulted_joint is not None and steps / 3 <= k < 2 * steps / 3
            faults = [int(active and j + 1 == faulted_joint) for j in range(7)]
            w.writerow(
                [k, t, *q, 0.04, 0.04, *q, 0.04, 0.04, *tcp, *tcp, "pull", 0.4 * s, *faults, 0]
            )
    with path.with_suffix(".path.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "x", "y", "z", "phase", "key"])
        for k in range(steps + 1):
            s = k / steps
            w.writerow([k / 60, 0.6 - 0.2 * s, 0.0, 0.6 - 0.2 * s, "pull", ""])
        for key, x in (("p_i", 0.6), ("p_d", 0.5), ("p_p", 0.4)):
            w.writerow(["", x, 0.0, x, "hold", key])


def test_small_traces_give_non_empty_pngs(tmp_path):
    plots = load_plots()
    nominal, stuck, ok, bad = (tmp_path / f"{n}.csv" for n in ("nominal", "stuck", "ok", "bad"))
    write_trace(nominal, 30, None)
    write_trace(stuck, 30, 3)
    write_trace(ok, 40, 3)
    write_trace(bad, 40, 5)
    out = tmp_path / "plots"
    made = plots.main(
        [
            "--ik-nominal", str(nominal),
            "--ik-stuck", str(stuck),
            "--policy-success", str(ok),
            "--policy-failure", str(bad),
            "--out", str(out),
        ]
    )
    names = sorted(p.name for p in made)
    assert names == ["ik_ee_path.png", "policy_failure.png", "policy_success.png"]
    for p in made:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", p
        assert len(data) > 10_000, (p, len(data))


def test_fault_spans_merge_consecutive_steps():
    plots = load_plots()
    t = [k / 60 for k in range(1, 11)]
    flags = [False, True, True, False, False, True, False, False, True, True]
    spans = plots.fault_spans(t, flags)
    assert len(spans) == 3
    assert math.isclose(spans[0][0], 1 / 60) and math.isclose(spans[0][1], 3 / 60)
    assert math.isclose(spans[-1][1], t[-1])
