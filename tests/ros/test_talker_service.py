"""End-to-end check of the ROS plumbing of ftc-ros (through an ftc-nodes example), against rclpy.

Drives ``nodes/examples/talker_service.rs``: graph visibility, topic types, JointState at rate,
std_srvs/Trigger, ftc_interfaces/InjectFault, parameters (get, set, refusal), start-up overrides
and errors, and a clean shutdown.
"""

from __future__ import annotations

import itertools
import time

import build_products
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.srv import ListParameters
from ros_graph import JOINTS, stamp_ns, status_values
from ros_harness import Probe, RustNodeLauncher, Target
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

TALKER = Target("ftc-nodes", "talker_service", kind="example")
NODE = "talker_service"

# The module runs without ftc_interfaces (ros_interfaces would skip all of it); the tests that
# need the types are marked.
try:
    from ftc_interfaces.msg import EpisodeStatus
    from ftc_interfaces.srv import InjectFault
except ImportError:  # interface package not built into this venv
    EpisodeStatus = InjectFault = None
    if build_products.in_ci():
        build_products.missing("ftc_interfaces", "scripts/build-interfaces.sh <venv>")

needs_interfaces = pytest.mark.skipif(
    InjectFault is None,
    reason="ftc_interfaces not built: run scripts/build-interfaces.sh",
)


def rate_hz(msgs: list[JointState], seconds: float) -> float:
    return len(msgs) / seconds


def test_node_topics_and_joint_states(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    rust_node(TALKER, NODE)
    assert probe.has_node(NODE, "/")

    wanted = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/clock": "rosgraph_msgs/msg/Clock",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    assert probe.spin_until(
        lambda: all(
            t in probe.topic_types().get(name, []) for name, t in wanted.items()
        ),
        10.0,
    ), probe.topic_types()

    window = 3.0
    msgs = probe.collect(JointState, "/joint_states", window)
    # 50 Hz nominal; the machine is small and shared, so allow a wide margin.
    assert 35.0 <= rate_hz(msgs, window) <= 60.0, rate_hz(msgs, window)
    last = msgs[-1]
    assert list(last.name) == JOINTS
    assert len(last.position) == len(last.velocity) == len(last.effort) == 9
    assert all(abs(q) <= 0.2 + 1e-9 for q in last.position)
    # Stamps are simulation time: exactly one 20 ms step apart (no drops at this rate).
    stamps = [stamp_ns(m) for m in msgs]
    steps = {b - a for a, b in itertools.pairwise(stamps)}
    assert steps == {20_000_000}, sorted(steps)[:5]

    clock = probe.first(Clock, "/clock")
    assert clock is not None and clock.clock.sec * 10**9 + clock.clock.nanosec > 0

    diag = probe.first(DiagnosticArray, "/diagnostics")
    assert diag is not None
    status = diag.status[0]
    assert status.name == "talker_service: loop" and status.level == DiagnosticStatus.OK
    assert [kv.key for kv in status.values] == ["cycles", "dropped", "node_time_s"]


def test_services_answer(probe: Probe, rust_node: RustNodeLauncher) -> None:
    rust_node(TALKER, NODE)
    services = probe.service_types()
    assert probe.spin_until(
        lambda: (
            "std_srvs/srv/Trigger" in probe.service_types().get(f"/{NODE}/trigger", [])
        ),
        10.0,
    ), services

    first = probe.call(Trigger, f"/{NODE}/trigger", Trigger.Request())
    second = probe.call(Trigger, f"/{NODE}/trigger", Trigger.Request())
    assert first.success and first.message == "triggered 1 times"
    assert second.message == "triggered 2 times"


@needs_interfaces
def test_inject_fault_validates_requests(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    rust_node(TALKER, NODE)
    service = f"/{NODE}/inject_fault"
    req = InjectFault.Request
    ok = probe.call(
        InjectFault,
        service,
        req(
            joint="panda_joint3", model=req.MODEL_STUCK_AT, value=0.0, schedule="always"
        ),
    )
    assert ok.success, ok.message
    assert "panda_joint3" in ok.message

    window = probe.call(
        InjectFault,
        service,
        req(
            joint="panda_joint4",
            model="limp",
            schedule="window",
            start_step=100,
            end_step=250,
        ),
    )
    assert window.success, window.message

    for bad, needle in [
        (req(joint="panda_joint9", model="locked", schedule="always"), "panda_joint9"),
        (req(joint="panda_joint3", model="broken", schedule="always"), "broken"),
        (
            req(joint="panda_joint3", model="weak", value=1.5, schedule="always"),
            "[0, 1]",
        ),
        (
            req(
                joint="panda_joint3",
                model="stuck_at",
                value=float("nan"),
                schedule="always",
            ),
            "finite",
        ),
        (
            req(
                joint="panda_joint3",
                model="locked",
                schedule="window",
                start_step=5,
                end_step=5,
            ),
            "end_step",
        ),
        (
            req(joint="panda_joint3", model="locked", schedule="intermittent_dwell"),
            "min_on_steps",
        ),
    ]:
        resp = probe.call(InjectFault, service, bad)
        assert not resp.success and needle in resp.message, resp.message


@needs_interfaces
def test_commands_in_and_custom_status_out(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    """A Rust subscription and a Rust-published nested custom message, both ways on the wire."""
    rust_node(TALKER, NODE)
    req = InjectFault.Request
    ok = probe.call(
        InjectFault,
        f"/{NODE}/inject_fault",
        req(joint="panda_joint3", model="weak", value=0.25, schedule="second_half"),
    )
    assert ok.success, ok.message

    statuses: list = []
    probe.node.create_subscription(
        EpisodeStatus, f"/{NODE}/episode_status", statuses.append, 10
    )
    pub = probe.publisher(Float64MultiArray, f"/{NODE}/commands")
    for _ in range(3):
        pub.publish(Float64MultiArray(data=[1.0, 2.0, 3.5]))
        probe.spin_for(0.05)

    def echoed() -> bool:
        return bool(statuses) and statuses[-1].episode >= 3

    assert probe.spin_until(echoed, 10.0), statuses[-1:] or "no EpisodeStatus"
    last = statuses[-1]
    assert last.drawer_opening_m == 6.5
    assert (last.scenario, last.seed, last.stepping_mode) == ("probe", 42, "realtime")
    assert last.completion_time_s == -1.0 and not last.success
    assert last.time_s > 0.0 and last.step > 0
    assert len(last.faults) == 1
    fault = last.faults[0]
    assert (fault.joint, fault.model, fault.value, fault.schedule, fault.active) == (
        "panda_joint3",
        "weak",
        0.25,
        "second_half",
        True,
    )

    # A parameter change shows up in the node's output.
    assert probe.set_parameter(NODE, "mode", "lockstep").successful
    assert probe.spin_until(lambda: statuses[-1].stepping_mode == "lockstep", 5.0), (
        statuses[-1]
    )


def test_parameters_get_set_and_refuse(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    rust_node(TALKER, NODE)
    listed = probe.call(
        ListParameters, f"/{NODE}/list_parameters", ListParameters.Request()
    )
    assert {"rate_hz", "mode", "label", "use_sim_time"} <= set(listed.result.names)

    assert probe.get_parameter(NODE, "rate_hz").double_value == 50.0
    assert probe.get_parameter(NODE, "mode").string_value == "realtime"

    # Accepted: the node applies it (the publish rate follows).
    result = probe.set_parameter(NODE, "rate_hz", 100.0)
    assert result.successful, result.reason
    assert probe.get_parameter(NODE, "rate_hz").double_value == 100.0
    time.sleep(0.3)
    window = 3.0
    fast = probe.collect(JointState, "/joint_states", window)
    assert rate_hz(fast, window) >= 70.0, rate_hz(fast, window)

    # Refused, each with a reason, and the value stays.
    for name, value, needle in [
        ("rate_hz", 0.0, "[1, 500]"),
        ("rate_hz", float("inf"), "finite"),
        ("rate_hz", 60, "type"),  # an integer where a double belongs
        ("mode", "fast", "lockstep"),
        ("label", "other", "read-only"),
        ("no_such_param", 1.0, "no_such_param"),
    ]:
        result = probe.set_parameter(NODE, name, value)
        assert not result.successful, (name, value)
        assert needle in result.reason, result.reason
    assert probe.get_parameter(NODE, "rate_hz").double_value == 100.0
    assert probe.get_parameter(NODE, "label").string_value == "probe"


def test_ros_args_remap_and_override(probe: Probe, rust_node: RustNodeLauncher) -> None:
    rust_node(
        TALKER,
        "renamed",
        namespace="/ftc",
        args=[
            "--ros-args",
            "-r",
            "__node:=renamed",
            "-r",
            "__ns:=/ftc",
            "-p",
            "rate_hz:=20",
            "-p",
            "label:=x",
        ],
    )
    assert probe.get_parameter("ftc/renamed", "rate_hz").double_value == 20.0
    assert probe.get_parameter("ftc/renamed", "label").string_value == "x"
    assert probe.spin_until(
        lambda: "/ftc/renamed/trigger" in probe.service_types(), 10.0
    )


@pytest.mark.parametrize(
    ("args", "env", "needle"),
    [
        (["--ros-args", "-p", "rate_hz:=0.0"], {}, "[1, 500]"),
        (["--ros-args", "-p", "nope:=1"], {}, "no such parameter"),
        (["--ros-args", "--params-file", "x.yaml"], {}, "--params-file"),
        ([], {"ROS_DOMAIN_ID": "150"}, "ROS_DOMAIN_ID"),
        ([], {"ROS_DOMAIN_ID": "abc"}, "0..=101"),
    ],
)
def test_bad_start_up_is_refused_with_a_reason(
    rust_node: RustNodeLauncher, args: list[str], env: dict[str, str], needle: str
) -> None:
    proc = rust_node(TALKER, NODE, args=args, env=env, wait=False)
    code = proc.popen.wait(timeout=20)
    assert code != 0
    assert needle in proc.stderr(), proc.stderr()


def test_sigterm_stops_the_node_and_it_leaves_the_graph(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    proc = rust_node(TALKER, NODE)
    start = time.monotonic()
    code = proc.stop()
    assert code == 0, proc.describe()
    assert "stopping after" in proc.stdout()
    # It leaves at once (not after a DDS lease timeout of tens of seconds).
    assert probe.spin_until(lambda: not probe.has_node(NODE, "/"), 5.0), (
        probe.node_names()
    )
    assert time.monotonic() - start < 6.0


@pytest.mark.parametrize("sim_time", [False, True])
def test_use_sim_time_follows_the_rust_clock(
    probe: Probe, rust_node: RustNodeLauncher, sim_time: bool
) -> None:
    """With use_sim_time, a ros2-client node's time is the /clock it hears.

    ros2-client subscribes to /clock as builtin_interfaces/Time, not rosgraph_msgs/Clock: the
    bytes are the same and RustDDS matches it with a Rust Clock publisher, but rmw_fastrtps
    publishers of /clock (rclpy, Gazebo) will not match it because the type names differ.
    """
    rust_node(
        TALKER,
        NODE,
        args=["--ros-args", "-p", f"use_sim_time:={str(sim_time).lower()}"],
    )

    def node_time() -> float | None:
        diag = probe.first(DiagnosticArray, "/diagnostics")
        if diag is None:
            return None
        return float(status_values(diag.status[0])["node_time_s"])

    assert probe.spin_until(lambda: (node_time() or 0.0) > 0.0, 10.0)
    t = node_time()
    wall = time.time()
    if sim_time:
        assert t is not None and 0.0 < t < 60.0, t
    else:
        assert t is not None and abs(t - wall) < 60.0, (t, wall)
