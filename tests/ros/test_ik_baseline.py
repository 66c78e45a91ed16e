"""The /ik_baseline node in the real graph: panda_sim and ik_baseline as separate processes.

Each test starts ``nodes/src/bin/ik_baseline.rs`` and ``nodes/src/bin/panda_sim.rs`` on a ROS
domain of its own (ros_harness.py), in lockstep, and watches from rclpy with best-effort
subscriptions (an observer must not hold back the control loop's reliable writers):

- every IK mode runs a full episode with and without panda_joint3 stuck at 0 rad: commands flow
  every step, the episode ends, and its outcome and completion time are those of the in-process
  ``ftc episode`` for the same seed (lockstep makes the graph deterministic);
- the fault-aware mode names panda_joint3 on its /diagnostics within a bounded time.

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import time

import pytest
import ros_interfaces  # noqa: F401 - skips this module without ftc_interfaces
from diagnostic_msgs.msg import DiagnosticStatus
from ros_graph import (
    COMMANDS,
    EPISODE_STEPS,
    EPISODE_TIMEOUT_S,
    FTC,
    IK,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    in_process,
    start_graph,
    value,
)
from ros_harness import Probe, RustBinaries, RustNodeLauncher, RustProcess, ros_args
from std_msgs.msg import Float64MultiArray

MODES = ["ik", "ik-closed-loop", "ik-fault-aware", "ik-fault-aware-oracle"]
# The QP modes run the paper's permanent fault only (the mode the report's yardstick is, and the
# two that compensate for it): the graph plumbing is the same as the other modes'.
QP_MODES = ["ik-qp", "ik-qp-fault-aware", "ik-qp-fault-aware-oracle"]
SCENARIOS = ["no_fault", "permanent"]
SEED = 0


class Watch:
    """Best-effort observers of the graph's episode status, commands and diagnostics."""

    def __init__(self, probe: Probe) -> None:
        self.statuses = EpisodeStatuses(probe)
        self.commands = Topic(
            probe, Float64MultiArray, COMMANDS, keep=lambda m: list(m.data)
        )
        self.diagnostics = Diagnostics(probe)

    @property
    def last(self):
        return self.statuses.last

    def bad_commands(self) -> list[list[float]]:
        """The commands that were not nine values."""
        return [c for c in self.commands if len(c) != 9]


def ik_graph(
    rust_node: RustNodeLauncher, mode: str, scenario: str, seed: int = SEED
) -> tuple[RustProcess, RustProcess]:
    """ik_baseline in ``mode`` and panda_sim in lockstep on ``scenario`` and ``seed``."""
    return start_graph(
        rust_node,
        IK,
        [f"mode:={mode}"],
        stepping="lockstep",
        scenario=scenario,
        seed=seed,
    )


@pytest.mark.parametrize(
    ("mode", "scenario"),
    [(m, s) for m in MODES for s in SCENARIOS] + [(m, "permanent") for m in QP_MODES],
)
def test_a_full_lockstep_episode_matches_the_in_process_run(
    probe: Probe,
    rust_node: RustNodeLauncher,
    rust_binaries: RustBinaries,
    mode: str,
    scenario: str,
) -> None:
    ftc = str(rust_binaries.path(FTC))
    watch = Watch(probe)
    ik, sim = ik_graph(rust_node, mode, scenario)
    assert probe.spin_until(watch.statuses.ended, EPISODE_TIMEOUT_S), (
        f"the episode did not end within {EPISODE_TIMEOUT_S} s; last status "
        f"{watch.last}; {sim.describe()}\n{ik.describe()}"
    )
    last = watch.last
    # The end of an episode persists (the simulator holds until a reset): let the diagnostics
    # of both nodes catch up.
    probe.spin_until(
        lambda: (
            (c := watch.diagnostics.status("ik_baseline: controller")) is not None
            and int(value(c, "commands_sent")) >= min(last.step, EPISODE_STEPS)
        ),
        5.0,
    )

    # Commands flowed every step: lockstep takes one step per command, the controller sent one
    # per step and none was dropped or refused.
    controller = watch.diagnostics.status("ik_baseline: controller")
    assert controller is not None, "no /diagnostics from ik_baseline"
    assert value(controller, "mode") == mode
    sent = int(value(controller, "commands_sent"))
    end_step = last.step if last.success else EPISODE_STEPS
    assert sent >= end_step, (sent, end_step)
    assert value(controller, "commands_dropped") == "0", controller
    assert value(controller, "refused_inputs") == "0", controller
    # Every joint state was answered with the episode status of its own step (step and time
    # exactly as in-process).
    assert value(controller, "unmatched_status") == "0", controller
    commands = watch.diagnostics.status("panda_sim: commands")
    assert commands is not None, "no /diagnostics from panda_sim"
    assert int(value(commands, "rejected")) == 0, commands
    assert int(value(commands, "received")) >= end_step, commands
    bad_commands = watch.bad_commands()
    assert not bad_commands, bad_commands[:3]
    # An outside observer sees the command stream (what `ros2 topic echo` shows). How many
    # samples a best-effort Python subscriber keeps up with at lockstep speed depends on the
    # machine's load (241 of 500 in one CI run), so the count is not asserted: the nodes' own
    # counters above are the delivery check.
    assert watch.commands, "an observer saw no commands"
    steps = [s.step for s in watch.statuses if s.episode == last.episode]
    assert steps == sorted(steps), "episode steps went backwards"

    # The outcome is the in-process one for the same seed.
    want = in_process(ftc, mode, scenario, SEED)
    got = last.completion_time_s if last.success else None
    print(f"{mode} / {scenario}: graph {got}, in-process {want}, {last.step} steps")
    if want is None:
        assert got is None, (
            f"the graph opened the drawer at {got} s, in-process did not"
        )
    else:
        assert got is not None, "in-process opened the drawer, the graph did not"
        assert abs(got - want) <= 0.006, (got, want)  # ftc episode prints 2 decimals
    assert ik.alive() and sim.alive()


def test_the_fault_aware_mode_names_the_stuck_joint_on_diagnostics(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    watch = Watch(probe)
    ik, _sim = ik_graph(rust_node, "ik-fault-aware", "permanent")
    started = time.monotonic()

    def named() -> bool:
        s = watch.diagnostics.status("ik_baseline: fault detector")
        return s is not None and value(s, "failed_joints") == "panda_joint3"

    assert probe.spin_until(named, 30.0), (
        f"ik_baseline did not name panda_joint3 within 30 s: {watch.diagnostics.status('ik_baseline: fault detector')}; "
        f"{ik.describe()}"
    )
    took = time.monotonic() - started
    s = watch.diagnostics.status("ik_baseline: fault detector")
    assert s.level == DiagnosticStatus.WARN
    assert "panda_joint3" in s.message and "detected" in s.message, s.message
    assert value(s, "detected_at_step").startswith("panda_joint3@"), s
    step = int(value(s, "detected_at_step").split("@")[1])
    assert step < 120, f"declared failed only at step {step}"
    print(f"panda_joint3 declared failed at step {step}, seen {took:.2f} s after start")


def test_a_healthy_arm_has_no_joint_declared_failed(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    watch = Watch(probe)
    ik_graph(rust_node, "ik-fault-aware", "no_fault")
    assert probe.spin_until(watch.statuses.ended, EPISODE_TIMEOUT_S), watch.last
    probe.spin_for(1.0)
    s = watch.diagnostics.status("ik_baseline: fault detector")
    assert s is not None
    assert s.level == DiagnosticStatus.OK, s.message
    assert value(s, "failed_joints") == "none"


def test_a_bad_mode_is_refused_at_start_with_a_reason(
    rust_node: RustNodeLauncher,
) -> None:
    proc = rust_node(IK, "ik_baseline", args=ros_args("mode:=ik-magic"), wait=False)
    assert proc.popen.wait(timeout=30) == 2
    err = proc.stderr()
    assert "ik-magic" in err and "ik-fault-aware" in err, err
