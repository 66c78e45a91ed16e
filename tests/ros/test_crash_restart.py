"""Crash and restart of the graph's nodes, in realtime mode, over real DDS on loopback.

- The controller dies: ``ik_baseline`` is killed (SIGKILL, no goodbye) mid-episode. The
  simulator's watchdog makes every driver hold within one watchdog period (the episode status
  says ``held_by_watchdog``, the joints stop moving); a restarted ``ik_baseline`` takes over
  (commands are accepted again, the watchdog lets go, the arm moves).
- The simulator dies: ``panda_sim`` is killed and restarted. ``ik_baseline`` stays alive while it
  is gone and commands the new simulator when it is back (its commands are accepted, the arm
  moves).

The simulator runs at 10 Hz of wall-clock time (each step is still 1/60 s of simulated time), so
an episode lasts 50 s of wall-clock time and a kill, restart and DDS discovery on a loaded machine
fit inside one; both binaries are built before either starts. Every wait is on an outcome with a generous timeout; the measured delays are
printed (they are for reading, not asserted tightly).

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import time

import ros_interfaces  # noqa: F401 - skips this module without ftc_interfaces
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_graph import (
    IK,
    SIM,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    stamp_ns,
    status_values,
)
from ros_harness import Probe, RustBinaries, RustNodeLauncher, RustProcess, ros_args
from sensor_msgs.msg import JointState

RATE_HZ = 10.0
WATCHDOG_S = 0.5
# The controller that re-solves from the measured state: it moves the arm from wherever it is.
MODE = "ik-closed-loop"
COMMANDS_STATUS = "panda_sim: commands"


def start_sim(rust_node: RustNodeLauncher) -> RustProcess:
    args = ros_args(
        "stepping_mode:=realtime",
        f"control_rate_hz:={RATE_HZ}",
        f"watchdog_timeout_s:={WATCHDOG_S}",
    )
    return rust_node(SIM, "panda_sim", args=args)


def start_ik(rust_node: RustNodeLauncher, wait: bool = True) -> RustProcess:
    return rust_node(IK, "ik_baseline", args=ros_args(f"mode:={MODE}"), wait=wait)


class Watch:
    """Best-effort observers (they must not hold back the control loop's reliable writers)."""

    def __init__(self, probe: Probe) -> None:
        self.probe = probe
        self.statuses = EpisodeStatuses(probe)
        self.joints = Topic(probe, JointState, "/joint_states")
        self.diagnostics = Diagnostics(probe)

    @property
    def last(self):
        return self.statuses.last

    def received(self) -> int:
        """Commands the simulator accepted, as its latest /diagnostics says (-1: none yet)."""
        s = self.diagnostics.status(COMMANDS_STATUS)
        return -1 if s is None else int(status_values(s)["received"])

    def targets(self, array: DiagnosticArray) -> list[float]:
        """The drivers' targets of the seven arm joints in one /diagnostics message (rad)."""
        out = []
        for s in array.status:
            if s.name.startswith("panda_sim: panda_joint"):
                text = status_values(s)["target"]  # "0.1234 rad"
                out.append(float(text.split()[0]))
        return out

    def spread(self, seconds: float) -> float:
        """Largest change of any arm joint over the last ``seconds`` of /joint_states (rad)."""
        if not self.joints:
            return 0.0
        newest = self.joints[-1]
        end_ns = stamp_ns(newest)
        window = [
            m for m in self.joints[-200:] if end_ns - stamp_ns(m) <= seconds * 1e9
        ]
        return max(
            max(m.position[j] for m in window) - min(m.position[j] for m in window)
            for j in range(7)
        )


def wait_commanding(probe: Probe, watch: Watch, timeout: float) -> bool:
    """The simulator accepts commands and the arm moves."""
    before = watch.received()
    return probe.spin_until(
        lambda: (
            watch.last is not None
            and not watch.last.held_by_watchdog
            and watch.received() > max(before, 0) + 10
            and watch.spread(0.5) > 1e-3
        ),
        timeout,
    )


def test_a_killed_controller_makes_the_drivers_hold_and_a_restarted_one_takes_over(
    probe: Probe, rust_node: RustNodeLauncher, rust_binaries: RustBinaries
) -> None:
    rust_binaries.path(SIM), rust_binaries.path(IK)
    start_sim(rust_node)
    watch = Watch(probe)
    ik = start_ik(rust_node)
    assert wait_commanding(probe, watch, 30.0), (
        watch.last,
        watch.received(),
        ik.describe(),
    )
    assert watch.last.step < 150 and not watch.last.success, (
        "too late to test a takeover"
    )

    # SIGKILL: no clean shutdown, no last message.
    ik.popen.kill()
    ik.popen.wait(timeout=10)
    killed_step = watch.last.step
    killed_at = time.monotonic()
    assert probe.spin_until(lambda: watch.last.held_by_watchdog, 10.0), watch.last
    held_step = watch.last.step
    delay = time.monotonic() - killed_at
    # The watchdog trips on the simulator's wall clock: at most one watchdog period after the
    # last command, plus a step to notice it and slack for the observer seeing it late.
    steps_to_hold = held_step - killed_step
    print(
        f"held_by_watchdog {delay:.2f} s after the kill (observer's clock), "
        f"{steps_to_hold} steps = {steps_to_hold / RATE_HZ:.2f} s of the simulator's pacing; "
        f"watchdog {WATCHDOG_S} s"
    )
    assert steps_to_hold / RATE_HZ <= WATCHDOG_S + 2.0 / RATE_HZ + 0.5, steps_to_hold
    # The drivers hold: their targets stay where the watchdog froze them (at the measured
    # position when it tripped) while nothing commands, and the joints stay near them (the PD
    # drives, stiffness 80 without gravity compensation, sag and swing a little).
    assert probe.spin_until(lambda: len(watch.diagnostics) > 0, 5.0)
    n = len(watch.diagnostics)
    assert probe.spin_until(lambda: len(watch.diagnostics) >= n + 8, 10.0)
    frozen = [watch.targets(a) for a in watch.diagnostics[n:]]
    assert all(t == frozen[0] for t in frozen), frozen
    held_q = list(watch.joints[-1].position)
    assert max(abs(q - t) for q, t in zip(held_q, frozen[0])) < 0.1, (held_q, frozen[0])
    assert watch.last.held_by_watchdog
    diag = next(s for s in watch.diagnostics[-1].status if s.name == COMMANDS_STATUS)
    assert diag.level == DiagnosticStatus.WARN and "watchdog" in diag.message, diag

    # A new controller process takes over from the held pose.
    ik2 = start_ik(rust_node, wait=False)
    taken_over = wait_commanding(probe, watch, 60.0)
    assert taken_over, (watch.last, watch.received(), ik2.describe())
    # Commands apply again: the targets leave the frozen ones and the arm follows.
    assert probe.spin_until(
        lambda: watch.targets(watch.diagnostics[-1]) != frozen[0], 10.0
    )
    assert probe.spin_until(
        lambda: (
            max(abs(a - b) for a, b in zip(watch.joints[-1].position[:7], held_q[:7]))
            > 0.02
        ),
        30.0,
    ), (watch.joints[-1].position, held_q)
    assert ik2.alive(), ik2.describe()
    print(f"restarted ik_baseline commanding at step {watch.last.step}")


def test_the_controller_waits_for_a_killed_simulator_and_resumes_when_it_is_back(
    probe: Probe, rust_node: RustNodeLauncher, rust_binaries: RustBinaries
) -> None:
    rust_binaries.path(SIM), rust_binaries.path(IK)
    sim = start_sim(rust_node)
    watch = Watch(probe)
    ik = start_ik(rust_node)
    assert wait_commanding(probe, watch, 30.0), (watch.last, ik.describe())

    sim.popen.kill()
    sim.popen.wait(timeout=10)
    n = len(watch.joints)
    # Without a simulator the controller neither crashes nor exits.
    probe.spin_for(3.0)
    assert len(watch.joints) <= n + 1, "/joint_states after the simulator was killed"
    ik.assert_running()

    # A new simulator (a fresh episode) gets commands from the same controller process.
    watch.diagnostics.clear()
    watch.statuses.clear()
    watch.joints.clear()
    sim2 = start_sim(rust_node)
    assert probe.spin_until(lambda: watch.last is not None, 20.0), sim2.describe()
    resumed = wait_commanding(probe, watch, 60.0)
    assert resumed, (watch.last, watch.received(), ik.describe(), sim2.describe())
    assert ik.alive() and sim2.alive(), (ik.describe(), sim2.describe())
    assert "panicked" not in ik.stderr() + sim2.stderr()
    print(f"ik_baseline resumed commanding the new simulator at step {watch.last.step}")
