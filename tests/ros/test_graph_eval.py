"""``ftc eval --graph``: the evaluation over the real ROS 2 graph agrees with the in-process one.

``ftc eval --graph --compare`` starts ``panda_sim`` (lockstep) and the controller node as separate
processes on the test's own domain, runs every episode on those nodes one after the other (each
started with ``reset_episode``, an exact reset), then runs the same scenarios and seeds
in-process and exits non-zero unless every episode has the same outcome and completion time.
The JSON it writes holds the per-episode outcomes over the graph; the test checks them too.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ros_graph import FTC, IK, POLICY, SIM
from ros_harness import RustBinaries, ros_env, run_in_repo

# The binaries `ftc eval --graph` starts, found beside `ftc`.
NODES = [SIM, IK, POLICY]


@pytest.mark.parametrize(
    ("controller", "scenarios"),
    [
        ("ik-fault-aware", "no_fault,permanent,intermittent"),
        ("policies/default.onnx", "paper"),
    ],
)
def test_graph_episodes_are_the_in_process_ones(
    rust_binaries: RustBinaries,
    domain_id: int,
    tmp_path: Path,
    controller: str,
    scenarios: str,
) -> None:
    for t in NODES:
        rust_binaries.path(t)
    ftc = rust_binaries.path(FTC)
    out = tmp_path / "graph.json"
    episodes = 3
    proc = run_in_repo(
        [str(ftc), "eval", "--graph", "--compare", "--controller", controller]
        + ["--scenarios", scenarios, "--episodes", str(episodes), "--seed", "3"]
        + ["--json", str(out)],
        env=ros_env(domain_id),
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "agreement:" in proc.stdout, proc.stdout
    doc = json.loads(out.read_text())
    assert doc["via"] == "ros2-graph-lockstep"
    rows = doc["scenarios"]
    want = 5 if scenarios == "paper" else len(scenarios.split(","))
    assert len(rows) == want
    for row in rows:
        assert row["episodes"] == episodes == len(row["outcomes"])
        assert row["successes"] == sum(o["success"] for o in row["outcomes"])
        seeds = [o["seed"] for o in row["outcomes"]]
        assert len(set(seeds)) == episodes  # derive_seed(3, i), distinct
    if controller.endswith(".onnx"):
        # The shipped residual policy opens the drawer in every fault-free
        # episode, as its base IK does (in-process too: --compare checked
        # every episode).
        no_fault = next(r for r in rows if r["scenario"] == "no_fault")
        assert no_fault["successes"] == episodes, rows
