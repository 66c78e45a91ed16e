"""The /ppo_policy node in the real graph: panda_sim and ppo_policy as separate processes.

Each test starts ``nodes/src/bin/ppo_policy.rs`` (and, except for the NaN test,
``nodes/src/bin/panda_sim.rs``) on a ROS domain of its own (ros_harness.py) and drives it from
rclpy:

- the shipped policy (policies/default.onnx) runs a full lockstep episode with panda_joint3
  stuck, with the outcome of the in-process ``ftc episode`` for the same seed;
- a swap during an episode changes the active policy (ActivePolicy's content hash) while the
  realtime episode goes on with no gap in commands (the simulator's watchdog never trips);
- bad policy files (empty, truncated, random bytes, wrong input/output width, other joint order,
  other task version, a network that gives NaN, no metadata) are each refused with their own
  message while commands keep flowing and the running policy stays;
- ``ros2 param set``-style SetParameters on ``policy_path`` swaps (a bad file is refused), and
  on ``controller`` switches policy → ik → policy;
- NaN in /joint_states (published by the test, no simulator) makes the node hold the arm.

The test policy files are ftc-policy's fixtures (policy/tests/fixtures, made by
make_fixtures.py), with their ``task_version`` set to the shipped task's where the test needs the
task check to pass (the fixtures carry a fixed placeholder version so that task edits leave them
valid for the Rust tests).

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import onnx
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from policy_files import FIXTURES, SHIPPED, TASK_VERSION, sha256
from ros_graph import (
    ACTIVE_POLICY,
    COMMANDS,
    EPISODE_STATUS,
    EPISODE_TIMEOUT_S,
    FTC,
    JOINTS,
    LATCHED,
    POLICY,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    in_process,
    in_process_reflex,
    start_graph,
    value,
)
from ros_harness import Probe, RustBinaries, RustNodeLauncher, RustProcess, ros_args
from ros_interfaces import ActivePolicy, EpisodeStatus, SwapPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NODE = "ppo_policy"

# Each bad file, with a substring only its refusal carries.
BAD_FILES = {
    "empty.onnx": "the file is empty (0 bytes)",
    # Half of valid.onnx (policy/tests/fixtures/make_fixtures.py).
    "truncated.onnx": "not a readable ONNX model ({} bytes".format(
        (Path(__file__).resolve().parents[2] / "policy/tests/fixtures/valid.onnx").stat().st_size // 2
    ),
    "random_bytes.onnx": "not a readable ONNX model (2048 bytes",
    "wrong_input_24.onnx": 'input "obs" has shape [batch, 24]',
    "wrong_output_8.onnx": 'output "action" has shape [batch, 8]',
    "joint_order.onnx": "joint order differs at index",
    "other_task.onnx": "trained on task task-fnv1a64:0123456789abcdef",
    "nan_output.onnx": "must be finite and within [-1, 1]",
    "no_metadata.onnx": 'metadata key "contract_version" is missing',
    "float64_input.onnx": "has element type double, expected float32",
}


@pytest.fixture(scope="module")
def policies(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The fixtures, those that parse as ONNX with the shipped task's version (other_task.onnx
    keeps its other one), the rest copied as they are; plus ``valid.onnx``, a second policy the
    node accepts."""
    out = tmp_path_factory.mktemp("policies")
    for name in [*BAD_FILES, "valid.onnx"]:
        src = FIXTURES / name
        try:
            model = onnx.load(str(src))
        except Exception:  # noqa: BLE001 - not ONNX on purpose: copied as is
            shutil.copy(src, out / name)
            continue
        if name != "other_task.onnx":
            for prop in model.metadata_props:
                if prop.key == "task_version":
                    prop.value = TASK_VERSION
        onnx.save(model, str(out / name))
    return out


class Watch:
    """Observers of the graph: episode status, commands, active policy, diagnostics."""

    def __init__(self, probe: Probe) -> None:
        self.probe = probe
        self.statuses = EpisodeStatuses(probe)
        self.commands = Topic(
            probe, Float64MultiArray, COMMANDS, keep=lambda m: list(m.data)
        )
        self.active = Topic(probe, ActivePolicy, ACTIVE_POLICY, LATCHED)
        self.diagnostics = Diagnostics(probe)

    @property
    def last(self):
        return self.statuses.last

    def active_is(self, **want) -> bool:
        return bool(self.active) and all(
            getattr(self.active[-1], k) == v for k, v in want.items()
        )

    def more_commands(self, n: int, timeout: float = 10.0) -> bool:
        start = len(self.commands)
        return self.probe.spin_until(lambda: len(self.commands) >= start + n, timeout)


def policy_graph(
    rust_node: RustNodeLauncher,
    stepping: str,
    scenario: str = "no_fault",
    seed: int = 0,
    policy_params: tuple[str, ...] = (),
) -> tuple[RustProcess, RustProcess]:
    """ppo_policy with ``policy_params`` and panda_sim in ``stepping`` on ``scenario`` and
    ``seed``."""
    return start_graph(
        rust_node,
        POLICY,
        policy_params,
        stepping=stepping,
        scenario=scenario,
        seed=seed,
    )


def swap(probe: Probe, path: Path):
    return probe.call(
        SwapPolicy,
        "/ppo_policy/swap_policy",
        SwapPolicy.Request(path=str(path)),
        timeout=30.0,
    )


def set_param(probe: Probe, name: str, text: str):
    return probe.set_parameter(NODE, name, text, timeout=30.0)


def test_the_shipped_policy_meets_joint3_stuck_as_in_process(
    probe: Probe, rust_node: RustNodeLauncher, rust_binaries: RustBinaries
) -> None:
    watch = Watch(probe)
    policy, sim = policy_graph(rust_node, "lockstep", "permanent")
    assert probe.spin_until(watch.statuses.ended, EPISODE_TIMEOUT_S), (
        f"the episode did not end; last {watch.last}; {sim.describe()}\n{policy.describe()}"
    )
    last = watch.last
    assert watch.active_is(
        path=str(SHIPPED.resolve()), content_hash=sha256(SHIPPED), controller="policy"
    ), watch.active[-1:]
    assert watch.active[-1].contract_version == "ftc-policy/1"
    ftc = str(rust_binaries.path(FTC))
    want = in_process(ftc, str(SHIPPED), "permanent", 0)
    got = last.completion_time_s if last.success else None
    print(f"policy / permanent: graph {got} {last.reflex!r}, in-process {want}, {last.step} steps")
    # Over the graph the episode is the in-process one: the same completion
    # time (the shipped residual policy opens it with this seed, as its base
    # IK does), or the same reflex at the same step. `ftc episode` prints 2
    # decimals, and a time of 334 steps (5.5667 s) is not one.
    assert (got is None) == (want is None), (got, want)
    assert got is None or round(got, 2) == want, (got, want)
    reflex = in_process_reflex(ftc, str(SHIPPED), "permanent", 0)
    assert last.reflex == (reflex or ""), (last.reflex, reflex)
    probe.spin_until(
        lambda: (
            (c := watch.diagnostics.status("ppo_policy: controller")) is not None
            and int(value(c, "commands_sent")) >= last.step
        ),
        5.0,
    )
    c = watch.diagnostics.status("ppo_policy: controller")
    assert value(c, "controller") == "policy"
    assert value(c, "refused_inputs") == "0" and value(c, "holds") == "0", c
    assert policy.alive() and sim.alive()


def test_a_swap_during_an_episode_changes_the_policy_with_no_gap(
    probe: Probe, rust_node: RustNodeLauncher, policies: Path
) -> None:
    # Realtime, so that the episode lasts its 8.3 s whatever the machine (in lockstep it
    # can end before a swap's answer comes back: the simulator rests once it is over), and
    # started on the fixture policy (random weights: it does not open the drawer early).
    watch = Watch(probe)
    other = policies / "valid.onnx"
    policy, sim = policy_graph(
        rust_node, "realtime", "no_fault", policy_params=(f"policy_path:={other}",)
    )
    assert probe.spin_until(
        lambda: watch.last is not None and watch.last.step > 20, 60.0
    )
    r = swap(probe, SHIPPED)
    assert r.success and r.content_hash == sha256(SHIPPED), r.message
    step_at_swap = watch.last.step
    assert probe.spin_until(lambda: watch.active_is(content_hash=sha256(SHIPPED)), 10.0)
    # `ros2 param get /ppo_policy policy_path` names what runs after a service swap too
    # (set before the service answered), and that record loads nothing again.
    path = probe.get_parameter("ppo_policy", "policy_path").string_value
    assert Path(path).resolve() == Path(SHIPPED).resolve(), path
    r = swap(probe, other)
    assert r.success, r.message
    assert r.content_hash == sha256(other)
    assert probe.spin_until(lambda: watch.active_is(content_hash=sha256(other)), 10.0)
    hashes = [a.content_hash for a in watch.active]
    assert hashes[-2:] == [sha256(SHIPPED), sha256(other)], hashes
    # The episode went on through both swaps to its end ...
    assert probe.spin_until(watch.statuses.ended, EPISODE_TIMEOUT_S), watch.last
    assert watch.last.step > step_at_swap
    # ... and the commands never stopped for the simulator's watchdog (0.1 s: six cycles).
    assert not any(s.held_by_watchdog for s in watch.statuses)
    probe.spin_until(
        lambda: (
            (c := watch.diagnostics.status("panda_sim: commands")) is not None
            and int(value(c, "received")) >= 0.8 * watch.last.step
        ),
        5.0,
    )
    c = watch.diagnostics.status("panda_sim: commands")
    assert int(value(c, "rejected")) == 0, c
    assert int(value(c, "received")) >= 0.8 * watch.last.step, c
    assert all(len(cmd) == 9 and all(map(math.isfinite, cmd)) for cmd in watch.commands)
    path = probe.get_parameter("ppo_policy", "policy_path").string_value
    assert Path(path).resolve() == other.resolve(), path
    # The node's /diagnostics (every 0.5 s) count both swaps (and no reload of the record).
    assert probe.spin_until(
        lambda: (
            (p := watch.diagnostics.status("ppo_policy: policy")) is not None
            and value(p, "swaps") == "2"
        ),
        5.0,
    ), watch.diagnostics.status("ppo_policy: policy")
    assert policy.alive() and sim.alive()


def test_bad_files_are_refused_each_with_its_own_message_while_control_continues(
    probe: Probe, rust_node: RustNodeLauncher, policies: Path
) -> None:
    watch = Watch(probe)
    policy, _sim = policy_graph(rust_node, "realtime")
    assert watch.more_commands(10), f"no commands: {policy.describe()}"
    messages = {}
    for name, words in BAD_FILES.items():
        r = swap(probe, policies / name)
        messages[name] = r.message
        assert not r.success, f"{name} was accepted: {r.message}"
        assert r.content_hash == ""
        assert words in r.message, f"{name}: {r.message}"
        assert name in r.message and "the running policy continues" in r.message
        assert watch.more_commands(3), f"commands stopped after {name}"
    assert len(set(messages.values())) == len(messages)
    # Still the shipped policy, and every command finite and complete.
    assert watch.active_is(content_hash=sha256(SHIPPED), controller="policy"), (
        watch.active
    )
    assert all(len(c) == 9 and all(map(math.isfinite, c)) for c in watch.commands)
    # The arm moved under the policy's commands.
    moved = max(abs(a - b) for a, b in zip(watch.commands[0], watch.commands[-1]))
    assert moved > 1e-3, moved
    # The simulator never went without commands for its watchdog timeout.
    assert watch.statuses and not any(s.held_by_watchdog for s in watch.statuses)
    assert policy.alive()


def test_parameters_swap_the_policy_and_switch_the_controller(
    probe: Probe, rust_node: RustNodeLauncher, policies: Path
) -> None:
    watch = Watch(probe)
    policy, _sim = policy_graph(rust_node, "realtime")
    assert watch.more_commands(10), policy.describe()
    other = policies / "valid.onnx"
    r = set_param(probe, "policy_path", str(other))
    assert r.successful, r.reason
    assert probe.spin_until(lambda: watch.active_is(content_hash=sha256(other)), 10.0)
    r = set_param(probe, "policy_path", str(policies / "truncated.onnx"))
    assert not r.successful
    assert "not a readable ONNX model" in r.reason and "truncated.onnx" in r.reason, (
        r.reason
    )
    assert watch.active_is(content_hash=sha256(other))

    for controller in ["ik", "policy", "ik-closed-loop", "ik-qp-fault-aware", "policy"]:
        r = set_param(probe, "controller", controller)
        assert r.successful, r.reason
        # `ik` plans its whole trajectory first (on a thread of its own, ~0.3 s from the
        # start pose; longer from wherever the fixture policy left the arm, on a loaded box).
        assert probe.spin_until(
            lambda c=controller: watch.active_is(controller=c),
            60.0 if controller == "ik" else 10.0,
        ), (
            controller,
            watch.active[-1:],
        )
        assert watch.more_commands(5), (
            f"commands stopped after switching to {controller}"
        )
    r = set_param(probe, "controller", "ik-fault-aware-oracle")
    assert not r.successful and "ik-fault-aware" in r.reason
    assert all(len(c) == 9 and all(map(math.isfinite, c)) for c in watch.commands)
    # Swaps and switches left no gap the simulator's watchdog saw.
    assert watch.statuses and not any(s.held_by_watchdog for s in watch.statuses)
    assert policy.alive()


def test_nan_in_joint_states_makes_the_node_hold(
    probe: Probe, rust_node: RustNodeLauncher
) -> None:
    """No simulator: the test is the arm, publishing the step's status and joint state."""
    watch = Watch(probe)
    policy = rust_node(POLICY, NODE)
    status_pub = probe.publisher(EpisodeStatus, EPISODE_STATUS, timeout=15.0)
    joints_pub = probe.publisher(JointState, "/joint_states", timeout=15.0)
    start = [0.0, -0.569, 0.0, -2.81, 0.0, 3.037, 0.741, 0.04, 0.04]

    def publish(k: int, position: list[float]) -> None:
        st = EpisodeStatus()
        st.header.stamp.sec = k
        st.episode = 0
        st.step = k
        st.time_s = k / 60.0
        status_pub.publish(st)
        js = JointState()
        js.header.stamp.sec = k
        js.name = JOINTS
        js.position = position
        js.velocity = [0.0] * 9
        js.effort = [0.0] * 9
        joints_pub.publish(js)

    for k in range(1, 4):
        publish(k, start)
        # The first status may reach the node before its subscription has
        # matched the probe's publisher on a loaded machine: publish again.
        got = watch.more_commands(1)
        if not got and k == 1:
            publish(k, start)
            got = watch.more_commands(1, timeout=20.0)
        assert got, f"no command for step {k}: {policy.describe()}"
    last_good = watch.commands[-1]
    bad = list(start)
    bad[2] = float("nan")
    publish(4, bad)
    assert watch.more_commands(1), "no hold command"
    assert watch.commands[-1] == last_good, (watch.commands[-1], last_good)
    assert probe.spin_until(lambda: watch.active_is(controller="hold"), 5.0), (
        watch.active
    )
    assert probe.spin_until(
        lambda: (
            (c := watch.diagnostics.status("ppo_policy: controller")) is not None
            and c.level == DiagnosticStatus.WARN
            and "holding the arm" in c.message
        ),
        5.0,
    ), watch.diagnostics.status("ppo_policy: controller")
    c = watch.diagnostics.status("ppo_policy: controller")
    assert "position[2]" in c.message and "not finite" in c.message, c.message
    assert value(c, "holds") == "1"
    # A finite state again: the policy runs again.
    publish(5, start)
    assert watch.more_commands(1)
    assert probe.spin_until(lambda: watch.active_is(controller="policy"), 5.0), (
        watch.active
    )
    assert policy.alive()


def test_a_bad_policy_at_start_is_refused_with_the_reason(
    rust_node: RustNodeLauncher, policies: Path
) -> None:
    proc = rust_node(
        POLICY,
        NODE,
        args=ros_args(f"policy_path:={policies / 'joint_order.onnx'}"),
        wait=False,
    )
    assert proc.popen.wait(timeout=60) == 2
    err = proc.stderr()
    assert "joint order differs" in err and "joint_order.onnx" in err, err
