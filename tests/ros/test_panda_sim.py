"""The /panda_sim node against rclpy as an independent client.

Each test starts ``nodes/src/bin/panda_sim.rs`` on a ROS domain of its own (see ros_harness.py)
and checks one behaviour from the outside: the graph (names and types as ``ros2 topic list -t``
shows them), /joint_states at the configured rate, commands moving the arm, faults through the
service, malformed commands, the watchdog, parameters, and bit-identical lockstep replays.

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build (the physics is slow in debug).
"""

from __future__ import annotations

import itertools
import math
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import ListParameters
from ros_graph import (
    COMMANDS,
    EPISODE_STATUS,
    JOINTS,
    SIM,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    stamp_ns,
    status_in,
    status_values,
)
from ros_harness import Probe, RustNodeLauncher, ros_args
from ros_interfaces import EpisodeStatus, InjectFault, LoadScenario, ResetEpisode
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

NODE = "panda_sim"
# The task's control period: every step advances simulated time by 1/60 s.
DT_NS = 1e9 / 60.0


def start(rust_node: RustNodeLauncher, *params: str):
    return rust_node(SIM, NODE, args=ros_args(*params))


class Commander:
    """Publishes joint targets on /panda_sim/commands."""

    def __init__(self, probe: Probe) -> None:
        self.probe = probe
        self.pub = probe.publisher(Float64MultiArray, COMMANDS)

    def send(self, values) -> None:
        self.pub.publish(Float64MultiArray(data=[float(v) for v in values]))

    def stream(self, values, seconds: float, hz: float = 60.0) -> None:
        """Sends ``values`` at ``hz`` for ``seconds``, spinning in between."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.send(values)
            self.probe.spin_for(1.0 / hz)

    def stream_until(self, values, done, timeout: float, hz: float = 60.0) -> bool:
        """Sends ``values`` at ``hz`` until ``done()`` holds or ``timeout`` passes.

        Waiting on the outcome instead of a fixed duration keeps the test about
        behaviour: on a loaded machine DDS discovery of a new writer can take
        longer than a fixed stream lasts.
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.send(values)
            self.probe.spin_for(1.0 / hz)
            if done():
                return True
        return False


def test_graph_rate_and_messages(probe: Probe, rust_node: RustNodeLauncher) -> None:
    start(rust_node)
    topics = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/panda_sim/drawer_state": "sensor_msgs/msg/JointState",
        "/panda_sim/episode_status": "ftc_interfaces/msg/EpisodeStatus",
        "/panda_sim/commands": "std_msgs/msg/Float64MultiArray",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    services = {
        "/panda_sim/inject_fault": "ftc_interfaces/srv/InjectFault",
        "/panda_sim/clear_faults": "std_srvs/srv/Trigger",
        "/panda_sim/load_scenario": "ftc_interfaces/srv/LoadScenario",
        "/panda_sim/reset_episode": "ftc_interfaces/srv/ResetEpisode",
        "/panda_sim/get_parameters": "rcl_interfaces/srv/GetParameters",
    }

    def graph_complete() -> bool:
        t, s = probe.topic_types(), probe.service_types()
        return all(v in t.get(k, []) for k, v in topics.items()) and all(
            v in s.get(k, []) for k, v in services.items()
        )

    assert probe.spin_until(graph_complete, 10.0), (
        probe.topic_types(),
        probe.service_types(),
    )
    assert probe.has_node(NODE, "/")

    window = 2.0
    msgs = probe.collect(JointState, "/joint_states", window)
    rate = len(msgs) / window
    # 60 Hz nominal on a small shared machine: allow a wide margin.
    assert 45.0 <= rate <= 66.0, rate
    last = msgs[-1]
    assert list(last.name) == JOINTS
    assert len(last.position) == len(last.velocity) == len(last.effort) == 9
    assert all(math.isfinite(v) for v in [*last.position, *last.velocity, *last.effort])
    # Stamps are simulation time: whole control periods apart, nearly always one.
    # A reader that falls more than 10 samples behind loses samples by design (the
    # publisher's `qos::realtime_topic` refuses a sample rather than block the
    # control loop), so on a loaded 2-core machine a gap of several periods is the
    # transport, not a skipped step (CI at a354af7 saw one gap of 15 periods).
    gaps = [(b - a) / DT_NS for a, b in itertools.pairwise(map(stamp_ns, msgs))]
    assert all(round(g) >= 1 and abs(g - round(g)) < 1e-3 for g in gaps), gaps
    assert sum(round(g) == 1 for g in gaps) >= 0.9 * len(gaps), gaps

    drawer = probe.first(JointState, "/panda_sim/drawer_state")
    assert drawer is not None and list(drawer.name) == ["drawer_top_joint"]
    assert abs(drawer.position[0]) < 0.01

    status = probe.first(EpisodeStatus, EPISODE_STATUS)
    assert status is not None
    assert (status.episode, status.scenario, status.seed, status.stepping_mode) == (
        0,
        "no_fault",
        0,
        "realtime",
    )
    assert status.step > 0 and not status.success and status.completion_time_s == -1.0
    assert not status.held_by_watchdog and list(status.faults) == []

    diag = probe.first(DiagnosticArray, "/diagnostics")
    assert diag is not None
    names = [s.name for s in diag.status]
    assert names[:9] == [f"panda_sim: {j}" for j in JOINTS]
    assert "panda_sim: commands" in names
    assert all(s.level == DiagnosticStatus.OK for s in diag.status[:9])


def test_a_command_moves_the_arm_and_malformed_ones_are_rejected(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    proc = start(rust_node, "watchdog_timeout_s:=0.5")
    joints = Topic(probe, JointState, "/joint_states", 10)
    diags = Diagnostics(probe, 10)
    joints.wait_matched()
    assert probe.spin_until(lambda: joints.last is not None, 5.0)
    q0 = list(joints.last.position)
    target = list(q0)
    target[0] += 0.3  # panda_joint1
    cmd = Commander(probe)
    assert cmd.stream_until(
        target, lambda: joints.last.position[0] - q0[0] > 0.2, 15.0
    ), (q0[0], joints.last.position[0])

    # Wrong length, then NaN: each refused with a WARN naming the reason; the arm holds the
    # previous targets and the node lives on.
    cmd.send([0.0, 0.0, 0.0])
    warn = diags.wait_for(
        "panda_sim: commands", lambda s: s.level == DiagnosticStatus.WARN
    )
    assert warn is not None and "got 3" in warn.message, warn
    nan = list(target)
    nan[4] = float("nan")
    cmd.send(nan)
    warn = diags.wait_for("panda_sim: commands", lambda s: "not finite" in s.message)
    assert warn is not None and warn.level == DiagnosticStatus.WARN, warn
    values = status_values(warn)
    assert int(values["rejected"]) == 2 and int(values["received"]) > 2, values

    cmd.stream(target, 0.3)
    assert proc.alive()
    q = joints.last.position
    assert abs(q[0] - target[0]) < 0.05 and abs(q[4] - q0[4]) < 0.05, (q, target)
    n = len(joints)
    probe.spin_for(0.3)
    assert len(joints) > n, "no /joint_states after the malformed commands"


def test_an_injected_fault_shows_on_diagnostics_and_stops_its_joint(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    # 20 Hz of wall clock for the 60 Hz task: an episode (500 steps) lasts 25 s, so it does not
    # end (and hold the arm) while a loaded machine is still making the first service calls.
    start(rust_node, "watchdog_timeout_s:=0.5", "control_rate_hz:=20.0")
    joints = Topic(probe, JointState, "/joint_states", 10)
    diags = Diagnostics(probe, 10)
    statuses = EpisodeStatuses(probe, 10)
    joints.wait_matched()
    req = InjectFault.Request
    for bad, needle in [
        (req(joint="elbow", model="locked", schedule="always"), "elbow"),
        (req(joint="panda_joint3", model="frozen", schedule="always"), "frozen"),
        (
            req(joint="panda_joint3", model="weak", value=1.5, schedule="always"),
            "[0, 1]",
        ),
        (req(joint="panda_joint3", model="locked", schedule="sometimes"), "sometimes"),
    ]:
        resp = probe.call(InjectFault, "/panda_sim/inject_fault", bad)
        assert not resp.success and needle in resp.message, resp.message

    # A fresh episode for the motion checks below (the refusals above may have taken long).
    reset = probe.call(
        ResetEpisode, "/panda_sim/reset_episode", ResetEpisode.Request(seed=1)
    )
    assert reset.success, reset.message
    ok = probe.call(
        InjectFault,
        "/panda_sim/inject_fault",
        req(joint="panda_joint3", model="locked", schedule="always"),
    )
    assert ok.success and "panda_joint3" in ok.message, ok.message
    # The joint state of the new episode (its start pose), not the last one before the reset.
    assert probe.spin_until(
        lambda: statuses.last is not None and statuses.last.episode >= 1, 10.0
    )
    probe.spin_for(0.3)
    q0 = list(joints.last.position)
    target = list(q0)
    target[0] += 0.3  # panda_joint1 moves ...
    target[2] += 0.5  # ... panda_joint3 is locked and must not
    cmd = Commander(probe)
    assert cmd.stream_until(
        target, lambda: joints.last.position[0] - q0[0] > 0.2, 15.0
    ), (
        q0[0],
        joints.last.position[0],
        status_in(diags.last, "panda_sim: commands"),
        statuses.last,
    )
    cmd.stream(target, 0.3)  # joint 3 had time to move, were it not locked
    q = joints.last.position
    assert abs(q[2] - q0[2]) < 0.01, (q0[2], q[2])

    err = diags.wait_for("panda_sim: panda_joint3", lambda s: True)
    assert err is not None and err.level == DiagnosticStatus.ERROR, err
    assert err.message.startswith("locked at ") and " since t=" in err.message, (
        err.message
    )
    assert status_in(diags.last, "panda_sim: panda_joint1").level == DiagnosticStatus.OK
    fault = statuses.last.faults[0]
    assert (fault.joint, fault.model, fault.schedule, fault.active) == (
        "panda_joint3",
        "locked",
        "always",
        True,
    )

    cleared = probe.call(Trigger, "/panda_sim/clear_faults", Trigger.Request())
    assert cleared.success, cleared.message
    ok_again = diags.wait_for(
        "panda_sim: panda_joint3", lambda s: s.level == DiagnosticStatus.OK
    )
    assert ok_again is not None
    assert cmd.stream_until(
        target, lambda: joints.last.position[2] - q0[2] > 0.2, 15.0
    ), (q0[2], joints.last.position[2])


def test_the_watchdog_holds_the_arm_until_commands_resume(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    start(rust_node, "watchdog_timeout_s:=0.1")
    joints = Topic(probe, JointState, "/joint_states", 10)
    statuses = EpisodeStatuses(probe, 10)
    diags = Diagnostics(probe, 10)
    joints.wait_matched()
    assert probe.spin_until(
        lambda: joints.last is not None and statuses.last is not None, 5.0
    )
    q0 = list(joints.last.position)
    far = list(q0)
    far[0] += 1.5  # panda_joint1: > 0.7 s away at its 2.175 rad/s limit
    cmd = Commander(probe)
    cmd.stream(far, 0.1)

    assert probe.spin_until(lambda: statuses.last.held_by_watchdog, 4.0)
    warn = diags.wait_for("panda_sim: commands", lambda s: "watchdog" in s.message)
    assert warn is not None and warn.level == DiagnosticStatus.WARN, warn
    # Every drive holds the position it had when the watchdog tripped (the arm's PD drives,
    # stiffness 80, damping 4, swing about it a little) and does not go on to the target.
    tripped = joints.last.position[0]
    n = len(joints)
    probe.spin_for(1.0)
    after = [m.position[0] for m in joints[n:]]
    assert len(after) > 30
    assert max(abs(q - tripped) for q in after) < 0.25, (
        tripped,
        min(after),
        max(after),
    )
    assert far[0] - max(after) > 0.5, (q0[0], max(after), far[0])
    assert statuses.last.held_by_watchdog
    held = joints.last.position[0]

    assert cmd.stream_until(
        far,
        lambda: (
            not statuses.last.held_by_watchdog and joints.last.position[0] - held > 0.2
        ),
        15.0,
    ), (held, joints.last.position[0], statuses.last.held_by_watchdog)


def test_parameters_get_set_and_apply(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    start(rust_node)
    listed = probe.call(
        ListParameters, f"/{NODE}/list_parameters", ListParameters.Request()
    )
    wanted = {
        "control_rate_hz",
        "stepping_mode",
        "scenario",
        "seed",
        "watchdog_timeout_s",
    }
    assert wanted <= set(listed.result.names), listed.result.names
    assert probe.get_parameter(NODE, "control_rate_hz").double_value == 60.0
    assert probe.get_parameter(NODE, "stepping_mode").string_value == "realtime"
    assert probe.get_parameter(NODE, "scenario").string_value == "no_fault"

    # The rate applies at once.
    assert probe.set_parameter(NODE, "control_rate_hz", 120.0).successful
    probe.spin_for(0.2)
    window = 1.5
    fast = probe.collect(JointState, "/joint_states", window)
    assert len(fast) / window >= 90.0, len(fast) / window
    for name, value, needle in [
        ("control_rate_hz", 0.0, "[1, 1000]"),
        ("stepping_mode", "fast", "lockstep"),
        ("scenario", " ", "empty"),
    ]:
        result = probe.set_parameter(NODE, name, value)
        assert not result.successful and needle in result.reason, result.reason

    # The scenario applies from the next reset.
    statuses = EpisodeStatuses(probe, 10)
    assert probe.set_parameter(NODE, "scenario", "permanent").successful
    probe.spin_for(0.3)
    assert statuses.last.scenario == "no_fault" and list(statuses.last.faults) == []
    resp = probe.call(
        ResetEpisode, "/panda_sim/reset_episode", ResetEpisode.Request(seed=4)
    )
    assert resp.success, resp.message
    assert probe.spin_until(lambda: statuses.last.episode == 1, 3.0)
    last = statuses.last
    assert (last.scenario, last.seed) == ("permanent", 4)
    assert [(f.joint, f.model, f.value) for f in last.faults] == [
        ("panda_joint3", "stuck_at", 0.0)
    ]

    # A scenario file with a bad entry is refused, naming the file and the line.
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "name: bad\nfaults:\n  - joint: panda_joint3\n    model: { weak: 2.0 }\n"
        "    schedule: always\n"
    )
    resp = probe.call(
        LoadScenario,
        "/panda_sim/load_scenario",
        LoadScenario.Request(scenario=str(bad)),
    )
    assert not resp.success and f"{bad}:4:" in resp.message, resp.message


def test_lockstep_replays_identically_after_a_reset(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    """Same seed, same commands: bit-identical /joint_states (reset via the service between)."""
    start(rust_node, "stepping_mode:=lockstep")
    steps = 60
    cmd = Commander(probe)
    seen: dict[str, object] = {"active": False, "after": -1, "run": [], "stamps": set()}
    seen["start"] = None

    def command_for(k: int) -> list[float]:
        q = seen["start"]
        return [q[i] + 0.2 * math.sin(0.05 * k * (i + 1)) for i in range(7)] + [
            0.035,
            0.035,
        ]

    def on_state(msg: JointState) -> None:
        # Answer each new state of this run once (a re-published state has the same stamp).
        t = stamp_ns(msg)
        if not seen["active"] or t <= seen["after"] or t in seen["stamps"]:
            return
        seen["stamps"].add(t)
        run = seen["run"]
        if seen["start"] is None:
            seen["start"] = list(msg.position)
        run.append((tuple(msg.position), tuple(msg.velocity), tuple(msg.effort)))
        if len(run) <= steps:
            cmd.send(command_for(len(run) - 1))

    newest = [-1]
    sub = probe.node.create_subscription(
        JointState,
        "/joint_states",
        lambda m: (newest.__setitem__(0, max(newest[0], stamp_ns(m))), on_state(m)),
        10,
    )
    assert probe.spin_until(lambda: sub.get_publisher_count() > 0, 10.0)
    # The state published at start (or re-published) tells where the clock is.
    assert probe.spin_until(lambda: newest[0] >= 0, 5.0)

    def run(seed: int):
        seen.update(active=True, after=newest[0], run=[], stamps=set(), start=None)
        t0 = time.monotonic()
        resp = probe.call(
            ResetEpisode, "/panda_sim/reset_episode", ResetEpisode.Request(seed=seed)
        )
        assert resp.success, resp.message
        assert probe.spin_until(lambda: len(seen["run"]) == steps + 1, 20.0), len(
            seen["run"]
        )
        return list(seen["run"]), time.monotonic() - t0

    first, t_first = run(7)
    second, t_second = run(7)
    assert first == second
    moved = max(abs(a - b) for a, b in zip(first[0][0], first[-1][0]))
    assert moved > 0.05, moved
    status = probe.first(EpisodeStatus, EPISODE_STATUS)
    assert (
        status is not None and status.stepping_mode == "lockstep" and status.seed == 7
    )

    diag = probe.first(DiagnosticArray, "/diagnostics")
    cmds = status_values(status_in(diag, "panda_sim: commands"))
    print(
        f"lockstep: {steps} steps in {t_first:.2f} s and {t_second:.2f} s through rclpy; "
        f"sense->act p50 {cmds['sense_to_act_p50_ms']} ms, max {cmds['sense_to_act_max_ms']} ms"
    )
