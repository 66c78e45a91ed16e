"""Recording the graph into a rosbag2 bag (MCAP) with ``ftc_recorder``, read back with rosbags.

The recorder (``record/src/bin/ftc_recorder.rs``), the IK baseline and the simulator run as
separate processes on the test's own domain; a lockstep episode runs to its end; the recorder is
stopped with SIGTERM. ``rosbags`` (an independent reader, as ``ros2 bag`` and Foxglove are) then
opens the bag from its ``metadata.yaml``, builds the message types from the ``ros2msg`` schemas
in the file, and decodes every message.
"""

from __future__ import annotations

from pathlib import Path

import build_products
import pytest
import ros_interfaces  # noqa: F401 - skips this module without ftc_interfaces
from ros_graph import EPISODE_TIMEOUT_S, IK, JOINTS, EpisodeStatuses, start_graph
from ros_harness import Probe, RustNodeLauncher, Target, ros_args

rosbags_highlevel = build_products.require_module(
    "rosbags.highlevel", "rosbags (requirements.txt)", "scripts/setup-python.sh"
)

RECORDER = Target("ftc-record", "ftc_recorder")


def test_a_recorded_episode_reads_back_with_rosbags(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    bag_dir = tmp_path / "episode_bag"
    statuses = EpisodeStatuses(probe)
    recorder = rust_node(RECORDER, "ftc_recorder", args=ros_args(f"output:={bag_dir}"))
    # The simulator last (start_graph starts it after the controller): in lockstep it
    # publishes its first state when it starts, and the recorder's and the controller's
    # subscriptions should be matched by then.
    _ik, sim = start_graph(rust_node, IK, ["mode:=ik"], stepping="lockstep", seed=0)

    assert probe.spin_until(statuses.ended, EPISODE_TIMEOUT_S), sim.describe()
    last = statuses[-1]
    assert last.success, last  # the paper's IK opens the drawer with no fault
    probe.spin_for(1.0)  # the last samples reach the recorder
    assert recorder.stop() == 0, recorder.describe()
    assert "messages in" in recorder.stdout(), recorder.stdout()

    want_types = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/panda_sim/commands": "std_msgs/msg/Float64MultiArray",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
        "/panda_sim/episode_status": "ftc_interfaces/msg/EpisodeStatus",
        "/panda_sim/drawer_state": "sensor_msgs/msg/JointState",
        "/ppo_policy/active_policy": "ftc_interfaces/msg/ActivePolicy",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
    }
    assert (bag_dir / "metadata.yaml").is_file()
    assert (bag_dir / "episode_bag_0.mcap").is_file()
    by_topic: dict[str, list] = {t: [] for t in want_types}
    with rosbags_highlevel.AnyReader([bag_dir]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == want_types
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos["/joint_states"][0].depth == 10, qos
        for conn, stamp, raw in reader.messages():
            by_topic[conn.topic].append((stamp, reader.deserialize(raw, conn.msgtype)))
        assert reader.message_count == sum(len(v) for v in by_topic.values())

    # Every step's state and command is in the bag, decoded field by field.
    joint_states = [m for _, m in by_topic["/joint_states"]]
    assert len(joint_states) >= last.step, (len(joint_states), last.step)
    assert all(list(m.name) == JOINTS and len(m.position) == 9 for m in joint_states)
    commands = [m for _, m in by_topic["/panda_sim/commands"]]
    assert len(commands) >= last.step, (len(commands), last.step)
    assert all(len(m.data) == 9 for m in commands)
    recorded = [m for _, m in by_topic["/panda_sim/episode_status"]]
    steps = [m.step for m in recorded if m.episode == last.episode]
    assert steps == sorted(steps)
    assert len(set(steps)) >= 0.95 * last.step, (len(set(steps)), last.step)
    # The status the probe saw at the end is in the bag, identical (the simulator steps on
    # after success until the recorder stops; those steps are recorded too).
    final = next(
        m for m in recorded if m.episode == last.episode and m.step == last.step
    )
    assert final.success, final
    assert final.completion_time_s == pytest.approx(last.completion_time_s)
    assert final.drawer_opening_m == pytest.approx(last.drawer_opening_m)
    assert final.stepping_mode == "lockstep" and final.scenario == "no_fault"
    drawer = [m for _, m in by_topic["/panda_sim/drawer_state"]]
    assert drawer and list(drawer[-1].name) == ["drawer_top_joint"]
    assert max(m.position[0] for m in drawer) > 0.37  # opened (success threshold)
    # The frames: the moving ones every step, the fixed ones and the URDF once (latched).
    tf = [m for _, m in by_topic["/tf"]]
    assert tf and {t.child_frame_id for t in tf[-1].transforms} >= {"panda_link7", "drawer_top"}
    assert by_topic["/tf_static"] and by_topic["/robot_description"]
    assert '<robot name="ftc_scene">' in by_topic["/robot_description"][0][1].data
    names = {s.name for _, d in by_topic["/diagnostics"] for s in d.status}
    assert "panda_sim: panda_joint3" in names and "ik_baseline: controller" in names
    # Receive times are in order and span the episode.
    times = [t for t, _ in by_topic["/joint_states"]]
    assert times == sorted(times) and times[-1] > times[0]
