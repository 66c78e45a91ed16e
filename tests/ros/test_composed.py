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
  service response is sent, ros/src/node.rs) and the client keeps getting answers;
- a bad ``controller`` parameter stops it at start with a message carrying the bad value.

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from ros_graph import JOINTS, Diagnostics, EpisodeStatuses, Topic, status_values
from ros_harness import (
    Probe,
    RustBinaries,
    RustNodeLauncher,
    Target,
    ros_args,
    ros_env,
    run_in_repo,
)
from ros_interfaces import InjectFault, ResetEpisode
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

COMPOSED = Target("ftc-nodes", "ftc_composed")
# 250 steps/s: an episode (at most 500 steps) lasts at most 2 s of wall-clock time.
RATE_HZ = 250
# Generous bounds for a loaded machine (each is an upper bound, not a sleep).
GRAPH_TIMEOUT_S = 30.0
EPISODE_TIMEOUT_S = 60.0
MAX_RESPONSE_MESSAGE = 800  # ros/src/node.rs


class Watch:
    """Best-effort observers of the episode status, the joint states and /diagnostics."""

    def __init__(self, probe: Probe) -> None:
        self.statuses = EpisodeStatuses(probe)
        self.joint_states = Topic(probe, JointState, "/joint_states")
        self.diagnostics = Diagnostics(probe)


def start(rust_node: RustNodeLauncher, probe: Probe, controller: str = "ik"):
    proc = rust_node(
        COMPOSED,
        "panda_sim",
        args=ros_args(
            f"controller:={controller}",
            f"control_rate_hz:={RATE_HZ}",
            "watchdog_timeout_s:=0.5",
        ),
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

    assert probe.spin_until(lambda: watch.statuses.opened(0), EPISODE_TIMEOUT_S), (
        f"drawer not open; last status {watch.statuses[-1:]}; {proc.describe()}"
    )
    steps = [s.step for s in watch.statuses if s.episode == 0]
    assert max(steps) > min(steps), "the episode did not advance"
    assert all(not s.faults and not s.held_by_watchdog for s in watch.statuses)

    def controller_status() -> DiagnosticStatus | None:
        return watch.diagnostics.status("ik_baseline: controller")

    assert probe.spin_until(lambda: controller_status() is not None, GRAPH_TIMEOUT_S)
    st = controller_status()
    values = status_values(st)
    assert st.level == DiagnosticStatus.OK, st.message
    assert values["controller"] == "ik"
    assert int(values["cycles"]) > 0
    episode = watch.diagnostics.status("panda_sim: episode")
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
    assert probe.spin_until(lambda: watch.statuses.opened(1), EPISODE_TIMEOUT_S), (
        f"episode 1 did not open the drawer; last status {watch.statuses[-1:]}"
    )
    assert any(s.episode == 1 and s.seed == 3 for s in watch.statuses)

    # One client for several calls: a long answer must not cut it off.
    client = probe.client(InjectFault, "/panda_sim/inject_fault", GRAPH_TIMEOUT_S)
    try:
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
    proc = run_in_repo(
        [str(exe), *ros_args("controller:=ik-sideways")],
        env=ros_env(domain_id),
        timeout=60,
    )
    assert proc.returncode != 0
    assert "ik-sideways" in proc.stderr, proc.stderr[-2000:]
