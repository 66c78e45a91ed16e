"""The composed mode in the real graph: ``ftc_composed`` (nodes/src/bin/ftc_composed.rs).

One process runs the simulated arm and the IK controller, handing the state and the command
over in memory; observers still see the simulator's topics, services and diagnostics on DDS.
Each test starts it on a ROS domain of its own (ros_harness.py) and watches from rclpy with
best-effort subscriptions, waiting on outcomes with generous timeouts:

- both nodes of the process (/panda_sim and /ik_baseline) appear in the graph; /joint_states
  carries the nine joints; the episode advances and the drawer opens with controller ``ik``,
  no fault and no watchdog hold; the controller's /diagnostics status names it;
- the simulator's services answer: a reset starts the next episode, which the in-process
  controller drives again; an over-long fault request gets a short refusal (cut where every
  service response is sent, nodes/src/node.rs) and the client keeps getting answers;
- a bad ``controller`` parameter stops it at start with a message carrying the bad value.

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import os
import subprocess

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.qos import qos_profile_sensor_data
from ros_harness import REPO, Probe, RustBinaries, RustNodeLauncher, Target
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

try:
    from ftc_interfaces.msg import EpisodeStatus
    from ftc_interfaces.srv import InjectFault, ResetEpisode
except ImportError:  # interface package not built into this venv
    pytest.skip(
        "ftc_interfaces not built: run scripts/build-interfaces.sh",
        allow_module_level=True,
    )

COMPOSED = Target("ftc-nodes", "ftc_composed")
JOINTS = [f"panda_joint{i}" for i in range(1, 8)] + [
    "panda_finger_joint1",
    "panda_finger_joint2",
]
# 250 steps/s: an episode (at most 500 steps) lasts at most 2 s of wall-clock time.
RATE_HZ = 250
# Generous bounds for a loaded machine (each is an upper bound, not a sleep).
GRAPH_TIMEOUT_S = 30.0
EPISODE_TIMEOUT_S = 60.0
MAX_RESPONSE_MESSAGE = 800  # nodes/src/node.rs


class Watch:
    """Best-effort observers of the episode status, the joint states and /diagnostics."""

    def __init__(self, probe: Probe) -> None:
        self.statuses: list = []
        self.joint_states: list = []
        self.diagnostics: list = []
        node = probe.node
        node.create_subscription(
            EpisodeStatus,
            "/panda_sim/episode_status",
            self.statuses.append,
            qos_profile_sensor_data,
        )
        node.create_subscription(
            JointState,
            "/joint_states",
            self.joint_states.append,
            qos_profile_sensor_data,
        )
        node.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            self.diagnostics.append,
            qos_profile_sensor_data,
        )

    def opened(self, episode: int) -> bool:
        return any(s.episode == episode and s.success for s in self.statuses)

    def status(self, name: str) -> DiagnosticStatus | None:
        for array in reversed(self.diagnostics):
            for s in array.status:
                if s.name == name:
                    return s
        return None


def start(rust_node: RustNodeLauncher, probe: Probe, controller: str = "ik"):
    proc = rust_node(
        COMPOSED,
        "panda_sim",
        args=["--ros-args", "-p", f"controller:={controller}"]
        + ["-p", f"control_rate_hz:={RATE_HZ}", "-p", "watchdog_timeout_s:=0.5"],
        timeout=GRAPH_TIMEOUT_S,
    )
    assert probe.wait_for_node("ik_baseline", timeout=GRAPH_TIMEOUT_S), (
        probe.node_names()
    )
    return proc


def test_the_composed_process_opens_the_drawer_and_observers_see_it(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    watch = Watch(probe)
    proc = start(rust_node, probe)

    assert probe.spin_until(lambda: bool(watch.joint_states), GRAPH_TIMEOUT_S), (
        proc.describe()
    )
    js = watch.joint_states[-1]
    assert list(js.name) == JOINTS
    assert len(js.position) == len(js.velocity) == 9

    assert probe.spin_until(lambda: watch.opened(0), EPISODE_TIMEOUT_S), (
        f"drawer not open; last status {watch.statuses[-1:]}; {proc.describe()}"
    )
    steps = [s.step for s in watch.statuses if s.episode == 0]
    assert max(steps) > min(steps), "the episode did not advance"
    assert all(not s.faults and not s.held_by_watchdog for s in watch.statuses)

    def controller_status() -> DiagnosticStatus | None:
        return watch.status("ik_baseline: controller")

    assert probe.spin_until(lambda: controller_status() is not None, GRAPH_TIMEOUT_S)
    st = controller_status()
    values = {kv.key: kv.value for kv in st.values}
    assert st.level == DiagnosticStatus.OK, st.message
    assert values["controller"] == "ik"
    assert int(values["cycles"]) > 0
    episode = watch.status("panda_sim: episode")
    assert episode is not None and episode.level == DiagnosticStatus.OK, episode
    assert proc.alive(), proc.describe()


def test_the_simulator_services_answer_in_the_composed_process(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    watch = Watch(probe)
    proc = start(rust_node, probe)

    resp = probe.call(
        ResetEpisode, "/panda_sim/reset_episode", ResetEpisode.Request(seed=3)
    )
    assert resp.success, resp.message
    assert probe.spin_until(lambda: watch.opened(1), EPISODE_TIMEOUT_S), (
        f"episode 1 did not open the drawer; last status {watch.statuses[-1:]}"
    )
    assert any(s.episode == 1 and s.seed == 3 for s in watch.statuses)

    # One client for several calls: a long answer must not cut it off.
    client = probe.node.create_client(InjectFault, "/panda_sim/inject_fault")
    try:
        assert probe.spin_until(client.service_is_ready, GRAPH_TIMEOUT_S)
        for joint in ["x" * 5000, "elbow"]:
            req = InjectFault.Request(joint=joint, model="locked", schedule="always")
            future = client.call_async(req)
            assert probe.spin_until(future.done, GRAPH_TIMEOUT_S), (
                f"no answer for a {len(joint)}-character joint; {proc.describe()}"
            )
            answer = future.result()
            assert not answer.success
            assert len(answer.message.encode()) <= MAX_RESPONSE_MESSAGE
            assert answer.message.startswith('unknown joint "' + joint[:20]), (
                answer.message
            )
    finally:
        probe.node.destroy_client(client)
    cleared = probe.call(Trigger, "/panda_sim/clear_faults", Trigger.Request())
    assert cleared.success, cleared.message
    assert proc.alive(), proc.describe()


def test_a_bad_controller_stops_it_with_the_bad_value(
    rust_binaries: RustBinaries, domain_id: int
) -> None:
    exe = rust_binaries.path(COMPOSED)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_DISTRO="jazzy")
    proc = subprocess.run(
        [str(exe), "--ros-args", "-p", "controller:=ik-sideways"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode != 0
    assert "ik-sideways" in proc.stderr, proc.stderr[-2000:]
