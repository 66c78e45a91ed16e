"""Interop defects the real ``ros2`` CLI showed, checked with rclpy as the independent client.

Each was a behaviour of ros2-client 0.12.1, fixed in the vendored copy (third_party/ros2-client,
third_party/README.md) and checked here from the outside on a running ``/panda_sim``:

- ``/clock`` had two types: every node's spinner subscribed to it as ``builtin_interfaces/msg/Time``
  beside the simulator's ``rosgraph_msgs/msg/Clock`` publisher, so ``ros2 topic echo /clock``
  refused the topic;
- ``/parameter_events`` was published TRANSIENT_LOCAL, so a late ``ros2 topic echo`` replayed old
  events (rclcpp publishes it volatile);
- ``ros2 param describe`` showed "(description missing, not implemented)" and no ranges;
- ``ros2 topic info -v`` showed ``Topic type hash: INVALID`` for every endpoint: RustDDS never
  announced an endpoint's USER_DATA, where rmw puts ``typehash=RIHS01_…;``;
- a service reply long enough for DDS to fragment it never reached an rclpy client (RustDDS
  mis-framed a DATA_FRAG that carries inline QoS);
- there was no ``~/get_type_description`` service (REP-2016), which every Jazzy node offers;
- a node that stopped stayed in a Fast DDS peer's graph (its endpoints) until its lease ran out.

And the ROS arguments a ROS user writes (``ros2 run``, launch files): ``--params-file`` with node
names and wildcards, ``-r FROM:=TO`` topic and service remapping, ``__node``/``__ns``,
``--log-level``; each node takes a ``task`` parameter.
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters
from rclpy.qos import DurabilityPolicy
from ros_graph import EPISODE_STATUS, SIM
from ros_harness import Probe, RustNodeLauncher, ros_args
from sensor_msgs.msg import JointState

NODE = "panda_sim"


def start(rust_node: RustNodeLauncher, probe: Probe, *params: str) -> None:
    rust_node(SIM, NODE, args=ros_args(*params))
    assert probe.wait_for_node(NODE), probe.node_names()


def test_clock_has_one_type(probe: Probe, rust_node: RustNodeLauncher) -> None:
    start(rust_node, probe)
    assert probe.spin_until(lambda: "/clock" in probe.topic_types(), 10.0)
    # Give discovery time to list every endpoint of the node (its spinner's
    # subscription is created with the node).
    probe.spin_until(lambda: probe.node.get_subscriptions_info_by_topic("/clock"), 5.0)
    assert probe.topic_types()["/clock"] == ["rosgraph_msgs/msg/Clock"]
    subs = probe.node.get_subscriptions_info_by_topic("/clock")
    assert subs, "the node's own /clock subscription (for use_sim_time) is listed"
    assert {s.topic_type for s in subs} == {"rosgraph_msgs/msg/Clock"}


def test_parameter_events_are_volatile(probe: Probe, rust_node: RustNodeLauncher) -> None:
    start(rust_node, probe)
    assert probe.spin_until(
        lambda: any(p.node_name == NODE for p in probe.node.get_publishers_info_by_topic("/parameter_events")),
        10.0,
    )
    ours = [p for p in probe.node.get_publishers_info_by_topic("/parameter_events") if p.node_name == NODE]
    assert ours and all(p.qos_profile.durability == DurabilityPolicy.VOLATILE for p in ours), [
        p.qos_profile for p in ours
    ]


def test_describe_gives_description_range_and_read_only(probe: Probe, rust_node: RustNodeLauncher) -> None:
    start(rust_node, probe)
    names = ["control_rate_hz", "stepping_mode", "task", "seed"]
    resp = probe.call(DescribeParameters, f"/{NODE}/describe_parameters", DescribeParameters.Request(names=names))
    d = {x.name: x for x in resp.descriptors}
    assert set(d) == set(names), resp
    rate = d["control_rate_hz"]
    assert rate.type == ParameterType.PARAMETER_DOUBLE
    assert "Hz" in rate.description and "not implemented" not in rate.description, rate.description
    assert [(r.from_value, r.to_value) for r in rate.floating_point_range] == [(1.0, 1000.0)]
    assert not rate.read_only
    assert "lockstep" in d["stepping_mode"].additional_constraints, d["stepping_mode"]
    assert d["task"].read_only and "task file" in d["task"].description
    assert d["seed"].type == ParameterType.PARAMETER_INTEGER


def test_a_service_reply_that_dds_fragments_reaches_an_rclpy_client(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    """A reply above ~1.2 kB goes out as DATA_FRAG submessages carrying the request's sample
    identity as inline QoS. RustDDS 0.15.1 wrote that inline QoS one octet off (speedy's Option
    tag), so Fast DDS never got such a reply, nor the later ones to the same client
    (third_party/README.md, ``rustdds-0.15.1-datafrag-inline-qos.patch``)."""
    start(rust_node, probe)
    names = ["control_rate_hz", "stepping_mode", "task", "seed"]
    client = probe.client(DescribeParameters, f"/{NODE}/describe_parameters")
    try:
        for repeats in (8, 1):  # ~4.5 kB, then a short reply on the same client
            future = client.call_async(DescribeParameters.Request(names=names * repeats))
            assert probe.spin_until(future.done, 10.0), f"no reply to {4 * repeats} names"
            descriptors = future.result().descriptors
            assert [d.name for d in descriptors] == names * repeats
            size = sum(len(d.description) + len(d.additional_constraints) for d in descriptors)
            assert size > 1500 * (repeats > 1), size  # the long one is fragmented
    finally:
        probe.node.destroy_client(client)


def test_a_params_file_sets_parameters_by_node_name_and_wildcard(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    watchdog_timeout_s: 0.5\n"
        "panda_sim:\n  ros__parameters:\n    seed: 11\n    scenario: permanent\n"
        "ik_baseline:\n  ros__parameters:\n    seed: 99\n"
    )
    # A -p after the file wins, as in rcl.
    rust_node(SIM, NODE, args=["--ros-args", "--params-file", str(params), "-p", "scenario:=intermittent"])
    assert probe.get_parameter(NODE, "watchdog_timeout_s").double_value == 0.5
    assert probe.get_parameter(NODE, "seed").integer_value == 11
    assert probe.get_parameter(NODE, "scenario").string_value == "intermittent"


def test_a_bad_params_file_is_refused_at_start_with_its_name(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    params = tmp_path / "bad.yaml"
    params.write_text("panda_sim:\n  seed: 3\n")
    proc = rust_node(SIM, NODE, args=["--ros-args", "--params-file", str(params)], wait=False)
    deadline = time.monotonic() + 20.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not proc.alive() and proc.popen.returncode != 0, proc.describe()
    assert str(params) in proc.stderr() and "ros__parameters" in proc.stderr(), proc.stderr()


def test_topics_services_and_the_node_are_remapped(probe: Probe, rust_node: RustNodeLauncher) -> None:
    rust_node(
        SIM,
        "sim2",
        namespace="/ftc",
        args=[
            "--ros-args",
            "-r", "__node:=sim2",
            "-r", "__ns:=/ftc",
            "-r", "/joint_states:=/robot/joint_states",
            "-r", "/panda_sim/reset_episode:=/ftc/restart",
            "--log-level", "info",
        ],
    )
    assert probe.spin_until(lambda: "/robot/joint_states" in probe.topic_types(), 10.0), probe.topic_types()
    assert "/joint_states" not in probe.topic_types()
    msg = probe.first(JointState, "/robot/joint_states")
    assert msg is not None and len(msg.name) == 9
    assert probe.spin_until(lambda: "/ftc/restart" in probe.service_types(), 10.0), probe.service_types()
    # The system's names are absolute (ros/src/names.rs): the others stay where they were.
    assert "/panda_sim/reset_episode" not in probe.service_types()
    assert "/panda_sim/inject_fault" in probe.service_types()


def _pose(t):
    """A geometry_msgs/Transform as a 4×4 matrix."""
    import numpy as np
    import pinocchio as pin

    q = pin.Quaternion(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z)
    m = np.eye(4)
    m[:3, :3] = q.toRotationMatrix()
    m[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return m


def test_robot_description_and_tf_are_the_scene_as_pinocchio_sees_it(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    import numpy as np
    import pinocchio as pin
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    start(rust_node, probe, "scenario:=permanent")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    description = probe.first(String, "/robot_description", qos=latched)
    assert description is not None and '<robot name="ftc_scene">' in description.data
    static = probe.first(TFMessage, "/tf_static", qos=latched)
    assert static is not None
    # /tf and /joint_states of the same step (same stamp).
    tf_msgs: list = []
    joints: list = []
    tf_sub = probe.node.create_subscription(TFMessage, "/tf", tf_msgs.append, 100)
    js_sub = probe.node.create_subscription(JointState, "/joint_states", joints.append, 100)

    def paired():
        stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in joints}
        return [m for m in tf_msgs if (m.transforms[0].header.stamp.sec, m.transforms[0].header.stamp.nanosec) in stamps]

    assert probe.spin_until(lambda: bool(paired()), 10.0)
    probe.node.destroy_subscription(tf_sub)
    probe.node.destroy_subscription(js_sub)
    tf = paired()[-1]
    stamp = (tf.transforms[0].header.stamp.sec, tf.transforms[0].header.stamp.nanosec)
    js = next(m for m in joints if (m.header.stamp.sec, m.header.stamp.nanosec) == stamp)
    moving = {t.child_frame_id for t in tf.transforms}
    assert moving == {f"panda_link{i}" for i in range(1, 8)} | {"panda_leftfinger", "panda_rightfinger", "drawer_top"}

    # Chain the transforms from world to the TCP ...
    parent = {t.child_frame_id: (t.header.frame_id, _pose(t.transform)) for t in [*static.transforms, *tf.transforms]}

    def world(frame: str):
        if frame == "world":
            return np.eye(4)
        p, m = parent[frame]
        return world(p) @ m

    # ... and compare with Pinocchio's forward kinematics of the published URDF at the measured positions.
    model = pin.buildModelFromXML(description.data)
    data = model.createData()
    q = pin.neutral(model)
    for name, pos in zip(js.name, js.position):
        jid = model.getJointId(name)
        q[model.joints[jid].idx_q] = pos
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    for frame in ("panda_hand_tcp", "panda_leftfinger", "panda_link4"):
        expected = data.oMf[model.getFrameId(frame)].homogeneous
        assert np.allclose(world(frame), expected, atol=1e-9), (frame, world(frame), expected)


def test_a_refused_command_reaches_rosout_under_the_node_name(probe: Probe, rust_node: RustNodeLauncher) -> None:
    from rcl_interfaces.msg import Log
    from std_msgs.msg import Float64MultiArray

    start(rust_node, probe)
    logs: list = []
    probe.node.create_subscription(Log, "/rosout", logs.append, 100)
    pub = probe.publisher(Float64MultiArray, "/panda_sim/commands")

    def refused() -> list:
        return [m for m in logs if m.name == NODE and "command rejected" in m.msg]

    # Three values where nine are wanted: refused, logged as a warning.
    for _ in range(50):
        pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))
        if probe.spin_until(lambda: bool(refused()), 0.2):
            break
    got = refused()
    assert got, [(m.name, m.msg) for m in logs]
    assert got[0].level == Log.WARN and "9" in got[0].msg, got[0]


def test_a_late_joiner_of_active_policy_gets_the_current_policy_only(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    """RustDDS kept every sample of a keep-last-1 transient-local writer while no reader was
    matched, so a late `ros2 topic echo /ppo_policy/active_policy` replayed old policies
    (third_party/rustdds)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from ros_graph import POLICY
    from ros_harness import REPO
    from ros_interfaces import ActivePolicy, SwapPolicy

    rust_node(POLICY, "ppo_policy")
    # Two files the node accepts: the shipped policy and a copy of it under another name.
    other = tmp_path / "other.onnx"
    shutil.copyfile(REPO / "policies" / "default.onnx", other)
    for path in (other, REPO / "policies" / "default.onnx", other):
        resp = probe.call(SwapPolicy, "/ppo_policy/swap_policy", SwapPolicy.Request(path=str(path)), timeout=30.0)
        assert resp.success, resp.message
    probe.spin_for(0.5)
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got: list = []
    sub = probe.node.create_subscription(ActivePolicy, "/ppo_policy/active_policy", got.append, latched)
    probe.spin_until(lambda: bool(got), 10.0)
    probe.spin_for(1.0)  # anything older would arrive with it
    probe.node.destroy_subscription(sub)
    assert [m.path.rsplit("/", 1)[-1] for m in got] == ["other.onnx"], [m.path for m in got]


def rosidl_hash(ros_type: str) -> str:
    """The REP-2011 hash rosidl wrote for ``ros_type`` (``pkg/msg/Name``) into the installed package."""
    package, kind, name = ros_type.split("/")
    data = json.loads((Path(sys.prefix) / "share" / package / kind / f"{name}.json").read_text())
    return next(e["hash_string"] for e in data["type_hashes"] if e["type_name"] == ros_type)


def assert_our_publishers_announce(probe: Probe, topic: str, ros_type: str) -> None:
    """The simulator's publishers of ``topic`` appear in the graph with rosidl's hash of ``ros_type``."""
    assert probe.spin_until(
        lambda: any(p.node_name == NODE for p in probe.node.get_publishers_info_by_topic(topic)), 10.0
    ), topic
    ours = [p for p in probe.node.get_publishers_info_by_topic(topic) if p.node_name == NODE]
    assert {str(p.topic_type_hash) for p in ours} == {rosidl_hash(ros_type)}, (topic, ours)


def test_endpoints_announce_the_type_hash_rosidl_gives(probe: Probe, rust_node: RustNodeLauncher) -> None:
    start(rust_node, probe)
    for topic, ros_type in [
        ("/joint_states", "sensor_msgs/msg/JointState"),
        (EPISODE_STATUS, "ftc_interfaces/msg/EpisodeStatus"),
    ]:
        assert_our_publishers_announce(probe, topic, ros_type)
    # A subscription announces it too (the simulator's command input).
    assert probe.spin_until(
        lambda: any(s.node_name == NODE for s in probe.node.get_subscriptions_info_by_topic("/panda_sim/commands")),
        10.0,
    )
    subs = [s for s in probe.node.get_subscriptions_info_by_topic("/panda_sim/commands") if s.node_name == NODE]
    assert all(str(s.topic_type_hash).startswith("RIHS01_") for s in subs), subs


def test_the_client_librarys_own_endpoints_announce_their_type_hash(probe: Probe, rust_node: RustNodeLauncher) -> None:
    """The endpoints ros2-client makes for every node (its parameter services, `/parameter_events`,
    `/rosout`) announce rosidl's hash too; before the fix in third_party/ros2-client they said none, and
    `ros2 topic info -v` showed `INVALID`."""
    start(rust_node, probe)
    for topic, ros_type in [
        ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
        ("/rosout", "rcl_interfaces/msg/Log"),
    ]:
        assert_our_publishers_announce(probe, topic, ros_type)
    # A service's request reader and reply writer, under their DDS names.
    request, reply = f"rq/{NODE}/get_parametersRequest", f"rr/{NODE}/get_parametersReply"
    assert probe.spin_until(
        lambda: any(s.node_name == NODE for s in probe.node.get_subscriptions_info_by_topic(request, no_mangle=True)),
        10.0,
    ), request
    expected = rosidl_hash("rcl_interfaces/srv/GetParameters")
    readers = [s for s in probe.node.get_subscriptions_info_by_topic(request, no_mangle=True) if s.node_name == NODE]
    writers = [p for p in probe.node.get_publishers_info_by_topic(reply, no_mangle=True) if p.node_name == NODE]
    assert {str(e.topic_type_hash) for e in readers + writers} == {expected}, (readers, writers)


def test_get_type_description_answers_as_an_rclpy_node_does(probe: Probe, rust_node: RustNodeLauncher) -> None:
    """``~/get_type_description`` (REP-2016; ``ros2 service call``, rosbag2 and Foxglove ask it for
    types they lack) answers as rcl does: the description and sources of a type the node uses, found
    by hash, and rcl's reasons for a bad or unused hash. rclpy's own node is the reference: it uses
    the same types, and its answer must equal ours field for field."""
    from std_srvs.srv import Trigger
    from type_description_interfaces.srv import GetTypeDescription

    start(rust_node, probe)
    # The probe (an rclpy node) uses the same types, so rcl describes them for it.
    probe.node.create_publisher(JointState, "/ftc_test/joint_states", 1)
    probe.node.create_service(Trigger, "/ftc_test/trigger", lambda _req, resp: resp)
    ours = probe.client(GetTypeDescription, f"/{NODE}/get_type_description")
    reference = probe.client(GetTypeDescription, f"/{probe.node.get_name()}/get_type_description")

    def ask(client, type_name: str, type_hash: str, sources: bool = True):
        request = GetTypeDescription.Request(
            type_name=type_name, type_hash=type_hash, include_type_sources=sources
        )
        future = client.call_async(request)
        assert probe.spin_until(future.done, 10.0), (type_name, type_hash)
        return future.result()

    for ros_type in [
        "sensor_msgs/msg/JointState",
        "std_srvs/srv/Trigger",
        "rcl_interfaces/msg/ParameterEvent",
        "rcl_interfaces/srv/DescribeParameters",
    ]:
        for sources in (True, False):
            got = ask(ours, ros_type, rosidl_hash(ros_type), sources)
            want = ask(reference, ros_type, rosidl_hash(ros_type), sources)
            assert got.successful and want.successful, (ros_type, got.failure_reason, want.failure_reason)
            assert got.type_description == want.type_description, ros_type
            assert list(got.type_sources) == list(want.type_sources), ros_type
            assert bool(got.type_sources) == sources, ros_type
    # A type the node has no endpoint of, and a malformed hash: rcl's reasons.
    for type_name, type_hash in [
        ("std_srvs/srv/SetBool", rosidl_hash("std_srvs/srv/SetBool")),
        ("x", "junk"),
    ]:
        got, want = ask(ours, type_name, type_hash), ask(reference, type_name, type_hash)
        assert not got.successful and got.failure_reason == want.failure_reason, (got, want)
    # One of ftc's own types, from the package built from msgs/ftc_interfaces.
    status = ask(ours, "ftc_interfaces/msg/EpisodeStatus", rosidl_hash("ftc_interfaces/msg/EpisodeStatus"))
    assert status.successful and status.type_sources[0].encoding == "msg", status.failure_reason
    own_file = Path(__file__).resolve().parents[2] / "msgs" / "ftc_interfaces" / "msg" / "EpisodeStatus.msg"
    # As rosidl embeds a source: its lines, without the last one's end.
    assert status.type_sources[0].raw_file_contents == "\n".join(own_file.read_text().splitlines())


def test_a_stopped_node_leaves_the_dds_graph_at_once(probe: Probe, rust_node: RustNodeLauncher) -> None:
    """A node that stops cleanly disposes its participant and endpoints, and a Fast DDS peer drops
    them at once. RustDDS sent those disposes with the GUID as serialized key only; Fast DDS reads a
    key-only DATA's instance from PID_KEY_HASH, so it ignored them and kept the publishers (``ros2
    topic info /joint_states`` listed a dead one) until the lease ran out
    (``rustdds-0.15.1-dispose-key-hash.patch``)."""
    def discovery_writers() -> int:
        return len(probe.node.get_publishers_info_by_topic("ros_discovery_info", no_mangle=True))

    before = discovery_writers()  # the probe's own
    proc = rust_node(SIM, NODE)
    assert probe.wait_for_node(NODE), probe.node_names()
    assert probe.spin_until(lambda: bool(probe.node.get_publishers_info_by_topic("/joint_states")), 10.0)
    assert probe.spin_until(lambda: discovery_writers() == before + 1, 10.0)
    assert proc.stop() == 0, proc.describe()
    gone = probe.spin_until(lambda: not probe.node.get_publishers_info_by_topic("/joint_states"), 3.0)
    assert gone, probe.node.get_publishers_info_by_topic("/joint_states")
    assert probe.spin_until(lambda: discovery_writers() == before, 3.0), discovery_writers()
