"""``ftc launch`` and ``ftc demo``: the graph as separate node processes, from the outside.

``ftc launch`` starts panda_sim and the controller node next to the ``ftc`` binary (here
``--bin-dir`` of the test build), follows the episode on the test's own ROS domain, and exits with
the outcome: 0 opened, 1 not opened, 2 error, 130 interrupted. It must leave no child process and
no node in the graph behind, on a normal end and on Ctrl-C (SIGINT).

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import ros_interfaces  # noqa: F401 - skips this module without ftc_interfaces
from ros_graph import (
    FTC,
    IK,
    POLICY,
    SIM,
    EpisodeStatuses,
    in_process,
    in_process_reflex,
)
from ros_harness import REPO, Probe, RustBinaries, ros_env, run_in_repo
from ros_interfaces import ResetEpisode

NODES = [SIM, IK, POLICY]
GRAPH_NODES = ["panda_sim", "ik_baseline", "ppo_policy", "ftc_launch"]
LAUNCHED = ("panda_sim", "ik_baseline", "ftc_launch")  # ftc launch --controller ik*
SHIPPED_POLICY = "policies/default.onnx"
TIMEOUT_S = 240.0


@pytest.fixture
def ftc(rust_binaries: RustBinaries) -> tuple[str, Path]:
    """The ``ftc`` executable and the directory of the node binaries."""
    bins = {t.name: rust_binaries.path(t) for t in NODES}
    bin_dir = bins["panda_sim"].parent
    assert bins["ik_baseline"].parent == bin_dir == bins["ppo_policy"].parent
    return str(rust_binaries.path(FTC)), bin_dir


def env_for(domain: int) -> dict[str, str]:
    env = ros_env(domain)
    env.setdefault("RUST_LOG", "warn")
    return env


def launch_args(ftc, bin_dir: Path, domain: int, *extra: str) -> list[str]:
    return [
        ftc,
        "launch",
        "--bin-dir",
        str(bin_dir),
        "--domain-id",
        str(domain),
        *extra,
    ]


def child_pids(stderr: str) -> dict[str, int]:
    """``started panda_sim (pid 123)`` lines of the launcher."""
    return {
        m[1]: int(m[2]) for m in re.finditer(r"started (\w+) \(pid (\d+)\)", stderr)
    }


def running(pid: int, name: str) -> bool:
    """Whether process ``pid`` still runs binary ``name`` (not a zombie, not a reused pid)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    state = stat.rsplit(")", 1)[1].split()[0]
    return state != "Z" and name.encode() in cmdline


def assert_all_gone(probe: Probe, pids: dict[str, int]) -> None:
    assert set(pids) in ({"panda_sim", "ik_baseline"}, {"panda_sim", "ppo_policy"}), (
        pids
    )
    left = [f"{n} ({p})" for n, p in pids.items() if running(p, n)]
    assert not left, f"child processes left behind: {left}"
    assert probe.spin_until(
        lambda: not any(probe.has_node(n) for n in GRAPH_NODES), 10.0
    ), f"nodes still in the graph: {probe.node_names()}"


@pytest.mark.parametrize(
    ("controller", "scenario", "code", "words"),
    [
        ("ik", "no_fault", 0, "drawer OPENED"),
        ("ik", "permanent", 1, "drawer NOT opened"),
        # The shipped policy, through the ppo_policy node, under the same fault
        # (it opens, as its base IK does with this seed), and when the joint
        # breaks mid-pull (the hand's force passes the collision threshold).
        (SHIPPED_POLICY, "permanent", 0, "drawer OPENED"),
        (SHIPPED_POLICY, "works_first_half", 1, "reflex: cartesian_reflex"),
    ],
)
def test_launch_exits_with_the_outcome_and_leaves_nothing_behind(
    probe: Probe,
    ftc,
    controller: str,
    scenario: str,
    code: int,
    words: str,
) -> None:
    exe, bin_dir = ftc
    args = launch_args(exe, bin_dir, probe.domain, "--controller", controller)
    args += ["--scenario", scenario, "--seed", "0", "--stepping", "lockstep"]
    proc = run_in_repo(args, env=env_for(probe.domain), timeout=TIMEOUT_S)
    assert proc.returncode == code, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert words in proc.stdout, proc.stdout
    assert f"domain {probe.domain}" in proc.stdout, proc.stdout
    rate = re.search(r", (\d+) steps/s", proc.stdout)
    assert rate, proc.stdout
    print(f"{controller} / {scenario}: {proc.stdout.strip()}")
    if controller.endswith(".onnx"):
        # The graph's outcome is the in-process one for the same seed: the
        # same completion time, or the same reflex at the same time.
        want = in_process(exe, controller, scenario, 0)
        assert (want is not None) == (code == 0), (want, code)
        if want is not None:
            assert f"t = {want:.2f} s" in proc.stdout, (want, proc.stdout)
        reflex = in_process_reflex(exe, controller, scenario, 0)
        assert (reflex is not None) == ("reflex" in words), (reflex, words)
        if reflex is not None:
            assert reflex in proc.stdout, (reflex, proc.stdout)
    assert_all_gone(probe, child_pids(proc.stderr))


def test_ctrl_c_stops_the_graph_cleanly(probe: Probe, ftc) -> None:
    exe, bin_dir = ftc
    statuses = EpisodeStatuses(probe)
    # Realtime: 8.3 s of episode, time enough to interrupt it.
    args = launch_args(exe, bin_dir, probe.domain, "--controller", "ik-closed-loop")
    args += ["--scenario", "no_fault", "--stepping", "realtime"]
    proc = subprocess.Popen(
        args,
        cwd=REPO,
        env=env_for(probe.domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert probe.spin_until(lambda: len(statuses) >= 10, 60.0), (
            "no episode status from the launched graph"
        )
        # The graph runs: its statuses arrive, and its nodes are listed.
        assert probe.spin_until(lambda: all(probe.has_node(n) for n in LAUNCHED), 10.0), (
            f"the graph lists {probe.node_names()}"
        )
        assert proc.poll() is None, "ftc launch ended before it was interrupted"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, f"stdout:\n{out}\nstderr:\n{err}"
    assert "interrupted" in out, out
    assert took < 10.0, f"stopping took {took:.1f} s"
    pids = child_pids(err)
    assert_all_gone(probe, pids)


def test_a_kept_graph_follows_the_episodes_others_start_until_ctrl_c(probe: Probe, ftc) -> None:
    exe, bin_dir = ftc
    statuses = EpisodeStatuses(probe)
    args = launch_args(exe, bin_dir, probe.domain, "--controller", "ik", "--keep-running")
    args += ["--scenario", "no_fault", "--seed", "1", "--stepping", "lockstep"]
    proc = subprocess.Popen(
        args, cwd=REPO, env=env_for(probe.domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        # The first episode ends (the paper's IK opens the drawer without a fault) ...
        assert probe.spin_until(lambda: bool(statuses) and statuses.last.success, 120.0), "first episode"
        probe.spin_for(1.0)
        # ... and the graph stays: a ROS user starts the next one.
        assert proc.poll() is None, "ftc launch --keep-running ended after its episode"
        assert all(probe.has_node(n) for n in LAUNCHED), (
            f"the graph lists {probe.node_names()}"
        )
        first = statuses.last.episode
        resp = probe.call(
            ResetEpisode, "/panda_sim/reset_episode", ResetEpisode.Request(seed=2, scenario="permanent")
        )
        assert resp.success, resp.message
        assert probe.spin_until(lambda: statuses.last.episode == first + 1 and statuses.ended(), 120.0), (
            "the second episode ran to its end"
        )
        probe.spin_for(1.0)
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, f"stdout:\n{out}\nstderr:\n{err}"
    assert "2 episode(s) ended, 1 opened" in out, out
    assert f"episode {first} (no_fault, seed 1): opened at" in err, err
    assert f"episode {first + 1} (permanent, seed 2): not opened" in err, err
    assert_all_gone(probe, child_pids(err))


def test_an_observer_started_with_the_launch_hears_and_lists_it(probe: Probe, ftc) -> None:
    """The regression behind the SEDP writers' pull mode (third_party/README.md). An rclpy
    participant started just before ``ftc launch`` now and then got none of the episode
    statuses and did not list ik_baseline for seconds (until the episode had ended),
    though it had acknowledged every SEDP sample of theirs: RustDDS pushed SEDP
    samples before Fast DDS had matched its writers, Fast DDS dropped those and kept the
    later ones, and then left some of the repaired ones out of its discovery. Measured by
    hand under load (three busy loops on the two cores): 22 of 360 launches before, 0 of
    240 after. A statistical guard: eight launches, each with a participant of its own,
    started as the launch is."""
    exe, bin_dir = ftc
    for launch in range(8):
        observer = Probe(probe.domain, name=f"ftc_test_observer_{launch}")
        try:
            statuses = EpisodeStatuses(observer)
            args = launch_args(exe, bin_dir, probe.domain, "--controller", "ik-closed-loop")
            args += ["--scenario", "no_fault", "--stepping", "realtime"]
            proc = subprocess.Popen(
                args, cwd=REPO, env=env_for(probe.domain), stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True,
            )
            try:
                # The realtime episode takes 5 s: both must happen well within it.
                heard = observer.spin_until(lambda s=statuses: len(s) >= 10, 3.0)
                listed = observer.spin_until(lambda o=observer: all(o.has_node(n) for n in LAUNCHED), 3.0)
                names = observer.node_names()
            finally:
                proc.send_signal(signal.SIGINT)
                out, err = proc.communicate(timeout=30)
        finally:
            observer.close()
        assert proc.returncode == 130, f"stdout:\n{out}\nstderr:\n{err}"
        assert heard, f"launch {launch}: {len(statuses)} episode statuses"
        assert listed, f"launch {launch}: the graph lists {names}"
        assert_all_gone(probe, child_pids(err))


def test_errors_exit_2_with_a_reason(probe: Probe, ftc, tmp_path: Path) -> None:
    exe, bin_dir = ftc
    env = env_for(probe.domain)

    def run(*a: str) -> subprocess.CompletedProcess[str]:
        return run_in_repo([exe, *a], env=env, timeout=60)

    empty = tmp_path / "no-binaries"
    empty.mkdir()
    for cmd in (["launch"], ["demo"]):
        p = run(*cmd, "--bin-dir", str(empty))
        assert p.returncode == 2, (cmd, p.stdout, p.stderr)
        assert "cargo build --release --bins" in p.stderr, p.stderr
        assert "panda_sim" in p.stderr or "ik_baseline" in p.stderr, p.stderr
    p = run("launch", "--bin-dir", str(bin_dir), "--controller", "ik-magic")
    assert p.returncode == 2 and "ik-magic" in p.stderr, p.stderr
    p = run("launch", "--bin-dir", str(bin_dir), "--controller", "no_such_policy.onnx")
    assert p.returncode == 2 and "no_such_policy.onnx" in p.stderr, p.stderr
    assert "no such policy file" in p.stderr, p.stderr
    p = run("launch", "--bin-dir", str(bin_dir), "--scenario", "no_such_scenario")
    assert p.returncode == 2 and "no_such_scenario" in p.stderr, p.stderr
    assert not any(probe.has_node(n) for n in GRAPH_NODES)


def in_process_outcome(exe: str, controller: str) -> str:
    """``OPENED`` or ``NOT opened``: ``ftc episode`` with panda_joint3 stuck, seed 0."""
    return (
        "NOT opened"
        if in_process(exe, controller, "permanent", 0) is None
        else "OPENED"
    )


def test_the_demo_runs_four_acts_over_the_graph(ftc) -> None:
    exe, bin_dir = ftc
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)
    env["ROS_DISTRO"] = "jazzy"
    proc = run_in_repo(
        [exe, "demo", "--bin-dir", str(bin_dir)], env=env, timeout=3 * TIMEOUT_S
    )
    assert proc.returncode == 0, f"stdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    outcomes = re.findall(r"→ drawer (OPENED|NOT opened)", proc.stdout)
    # Acts 1 and 2 are the paper's finding; acts 3 (the shipped policy) and 4 (its base, the
    # QP IK with its own detector) are whatever they do in-process for the same seed (the graph
    # must not change it).
    want3 = in_process_outcome(exe, SHIPPED_POLICY)
    want4 = in_process_outcome(exe, "ik-qp-fault-aware")
    assert outcomes == ["OPENED", "NOT opened", want3, want4], proc.stdout
    assert "PPO policy" in proc.stdout, proc.stdout
    domains = re.findall(r"graph: domain (\d+), lockstep", proc.stdout)
    assert len(set(domains)) == 4, f"the acts shared a domain: {domains}"
    print(proc.stdout)


def test_an_observer_already_up_lists_every_launched_node(probe: Probe, ftc) -> None:
    """The regression behind rustdds-0.15.1-push-history-to-late-readers.patch. An rclpy
    participant that was up first now and then never listed a launched node, nor its
    topics: RustDDS pushed a new SEDP sample to the Fast DDS reader it had just matched
    before the older ones, which waited for the repair, and Fast DDS acknowledged them all
    but reported only the first few to its discovery. Measured by hand (issue 15): 3 of 58
    such launches before the fix, 0 of 100 after; the patch's own test in RustDDS checks
    the order on the wire. This one is a statistical guard: eight launches, each listed
    whole, by an observer whose own discovery has settled."""
    exe, bin_dir = ftc
    probe.spin_for(3.0)
    for launch in range(8):
        args = launch_args(exe, bin_dir, probe.domain, "--controller", "ik", "--keep-running")
        args += ["--scenario", "no_fault", "--stepping", "lockstep"]
        proc = subprocess.Popen(
            args, cwd=REPO, env=env_for(probe.domain), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True,
        )
        try:
            listed = probe.spin_until(
                lambda: probe.has_node("panda_sim") and probe.has_node("ik_baseline"), 10.0
            )
            topics = probe.topic_types()
        finally:
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, f"stdout:\n{out}\nstderr:\n{err}"
        assert listed, f"launch {launch}: the graph lists {probe.node_names()}"
        assert "/joint_states" in topics, f"launch {launch}: topics {sorted(topics)}"
        assert_all_gone(probe, child_pids(err))
        probe.spin_for(1.0)
