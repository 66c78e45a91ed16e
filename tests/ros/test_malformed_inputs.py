"""Malformed-input campaign against a running /panda_sim, over real DDS on loopback.

Each test starts ``panda_sim`` (realtime, 60 Hz) on a ROS domain of its own (ros_harness.py) and
throws at least 1,000 bad inputs of one kind at it, from seeded generators, so a failure
reproduces:

- commands on /panda_sim/commands: wrong lengths (0 to 10,000 values), NaN and ±inf at any
  index; each is refused and counted (the ``rejected`` value of the ``panda_sim: commands``
  status on /diagnostics, which goes to WARN with the reason). Huge finite targets are not
  malformed: they are accepted and clamped to the joint limits, and the arm stays inside them;
- ``inject_fault`` requests: unknown joints (random strings, near misses, 5,000 characters),
  unknown models and schedules, non-finite and out-of-range parameters, empty windows, bad dwell
  bounds; each answered ``success: false`` with a message naming the problem;
- ``load_scenario`` with scenario files written to a temp dir: broken YAML, random bytes, wrong
  types, unknown fields, joints, models and schedules, bad parameters, duplicate joints, plus
  random byte-level mutants of the shipped scenarios (which may be valid) and bad names; each
  refused one is answered ``success: false`` with a message naming the file.

Afterwards the node is alive, has not panicked, still publishes /joint_states, and accepts a
valid command (the arm moves), fault and scenario. The campaign is bounded: inputs go in small
batches (below the depth-10 history of the node's reliable readers, so none is dropped), each
batch waits for its answers with a generous timeout, and the test stops after the last one.

ONNX files over the graph (through /ppo_policy's swap service) are in
``test_malformed_policies.py``; the ONNX loader alone is also covered by
``policy/tests/malformed_onnx_replay.rs`` and ``cargo fuzz run onnx_policy``. URDF files: the simulator loads no URDF over ROS (only its task's, at start), so
URDF parsing is covered by ``core/tests/parsers_refuse_malformed_input.rs`` and ``cargo fuzz run
urdf`` (fuzz/README.md).

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import math
import random
import string
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_graph import (
    COMMANDS,
    JOINTS,
    SIM,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    status_values,
)
from ros_harness import REPO, Probe, RustNodeLauncher, RustProcess, ros_args
from ros_interfaces import InjectFault, LoadScenario, ResetEpisode
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NODE = "panda_sim"
# Position limits of assets/panda.urdf (rad; fingers in m), for the clamping check.
LOWER = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973, 0.0, 0.0]
UPPER = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973, 0.04, 0.04]
# Inputs per test (the issue asks for at least 1,000 of each kind).
N = 1100
# Below the depth (10) of the node's reliable request and command readers.
BATCH = 8
# Generous bound for one batch to be answered on a loaded machine.
BATCH_TIMEOUT_S = 30.0
COMMANDS_STATUS = "panda_sim: commands"


@pytest.fixture
def sim(probe: Probe, rust_node: RustNodeLauncher) -> tuple[RustProcess, Observer]:
    """panda_sim (realtime, 60 Hz, watchdog 5 s), and an Observer that has heard it."""
    proc = rust_node(SIM, NODE, args=ros_args("watchdog_timeout_s:=5.0"))
    return proc, Observer(probe)


class Observer:
    """Best-effort views of /joint_states, /diagnostics and the episode status."""

    def __init__(self, probe: Probe) -> None:
        # Bounded over a long campaign: the latest joint states suffice.
        self.joints = Topic(probe, JointState, "/joint_states", bound=2000)
        self.diagnostics = Diagnostics(probe)
        self.statuses = EpisodeStatuses(probe)
        assert probe.spin_until(lambda: bool(self.joints), 15.0), "no /joint_states"

    def command_status(self) -> DiagnosticStatus | None:
        return self.diagnostics.status(COMMANDS_STATUS, recent=50)

    def command_counts(self) -> tuple[int, int]:
        """(received, rejected) as the latest /diagnostics says."""
        s = self.command_status()
        if s is None:
            return (-1, -1)
        values = status_values(s)
        return int(values["received"]), int(values["rejected"])


def call_all(probe: Probe, client, requests: list) -> list:
    """Calls the service with every request, ``BATCH`` at a time; the responses in order."""
    responses = []
    for i in range(0, len(requests), BATCH):
        futures = [client.call_async(r) for r in requests[i : i + BATCH]]
        done = probe.spin_until(
            lambda futures=futures: all(f.done() for f in futures), BATCH_TIMEOUT_S
        )
        assert done, f"requests {i}..{i + len(futures)} not answered"
        responses += [f.result() for f in futures]
    return responses


def assert_still_serving(probe: Probe, proc: RustProcess, seen: Observer) -> None:
    """Alive, no panic, /joint_states flowing; a valid command, fault and scenario work."""
    proc.assert_running()
    n = len(seen.joints)
    assert probe.spin_until(lambda: len(seen.joints) > n + 10, 10.0), (
        "/joint_states stopped"
    )

    # A valid command moves panda_joint1 (the watchdog and any earlier targets
    # notwithstanding), in a fresh episode: the accepted but wild targets
    # before may have ended the last one in a reflex, which holds the arm
    # until a reset, as on the robot.
    reset = probe.call(
        ResetEpisode, f"/{NODE}/reset_episode", ResetEpisode.Request(seed=1)
    )
    assert reset.success, reset.message
    n = len(seen.joints)
    assert probe.spin_until(lambda: len(seen.joints) > n + 5, 10.0)
    q0 = list(seen.joints[-1].position)
    target = [min(max(v, lo), hi) for v, lo, hi in zip(q0, LOWER, UPPER)]
    target[0] = q0[0] + (0.3 if q0[0] < 2.0 else -0.3)
    pub = probe.publisher(Float64MultiArray, COMMANDS)

    def moved() -> bool:
        pub.publish(Float64MultiArray(data=target))
        return abs(seen.joints[-1].position[0] - q0[0]) > 0.15

    assert probe.spin_until(moved, 20.0), (q0[0], seen.joints[-1].position[0])
    probe.node.destroy_publisher(pub)

    ok = probe.call(
        InjectFault,
        f"/{NODE}/inject_fault",
        InjectFault.Request(
            joint="panda_joint3", model="stuck_at", value=0.0, schedule="always"
        ),
    )
    assert ok.success, ok.message
    ok = probe.call(
        LoadScenario,
        f"/{NODE}/load_scenario",
        LoadScenario.Request(scenario="permanent"),
    )
    assert ok.success, ok.message
    proc.assert_running()


# ---------------------------------------------------------------------------------------------
# Commands


def malformed_commands(rng: random.Random, n: int) -> list[tuple[list[float], str]]:
    """(values, expected words of the refusal); none has nine finite values."""
    out = []
    bad = [math.nan, math.inf, -math.inf]
    for i in range(n):
        kind = i % 4
        if kind == 0:  # short, including empty
            k = rng.randrange(0, 9)
            out.append(([rng.uniform(-3, 3) for _ in range(k)], f"got {k}"))
        elif kind == 1:  # long, up to 10,000 values
            k = rng.choice([10, 11, 18, 64, 100, 1000, 10000, rng.randrange(10, 200)])
            out.append(([rng.uniform(-3, 3) for _ in range(k)], f"got {k}"))
        elif kind == 2:  # nine values, some not finite
            v = [rng.uniform(-3, 3) for _ in range(9)]
            idx = sorted(rng.sample(range(9), rng.randrange(1, 10)))
            for j in idx:
                v[j] = rng.choice(bad)
            out.append((v, f"value {idx[0]} is not finite"))
        else:  # wrong length and not finite: the length is named first
            k = rng.choice([0, 1, 8, 10, 50])
            v = [rng.choice(bad) for _ in range(k)]
            out.append((v, f"got {k}"))
    return out


def test_malformed_commands_are_refused_counted_and_the_sim_lives_on(
    probe: Probe, sim: tuple[RustProcess, Observer]
) -> None:
    proc, seen = sim
    # Reliable with room for a batch; the node reads at most 64 per pass.
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    pub = probe.publisher(Float64MultiArray, COMMANDS, qos)
    assert probe.spin_until(lambda: seen.command_counts()[1] == 0, 10.0)

    rng = random.Random(7)
    campaign = malformed_commands(rng, N)
    warnings: set[str] = set()
    sent = 0
    started = time.monotonic()
    for i in range(0, len(campaign), BATCH):
        batch = campaign[i : i + BATCH]
        for values, _ in batch:
            pub.publish(Float64MultiArray(data=values))
        sent += len(batch)

        def counted(sent: int = sent) -> bool:
            s = seen.command_status()
            if s is not None and s.level == DiagnosticStatus.WARN:
                warnings.add(s.message)
            return seen.command_counts()[1] >= sent

        assert probe.spin_until(counted, BATCH_TIMEOUT_S), (
            f"{seen.command_counts()} after {sent} malformed commands; {proc.describe()}"
        )
        assert proc.alive(), proc.describe()
    elapsed = time.monotonic() - started
    received, rejected = seen.command_counts()
    assert rejected == sent == N and received == 0, (received, rejected, sent)
    # The refusals say why: a sample of each reason was on /diagnostics as WARN.
    text = " | ".join(warnings)
    for words in ("got 0", "got 10000", "is not finite (NaN)", "is not finite (inf)"):
        assert words in text, f"no WARN with {words!r} among {sorted(warnings)[:20]}"
    assert all("the previous targets hold" in w for w in warnings if "rejected" in w)
    print(f"{N} malformed commands refused and counted in {elapsed:.1f} s")

    # Huge finite targets are clamped to the limits, not refused; the arm stays inside.
    for _ in range(50):
        pub.publish(
            Float64MultiArray(
                data=[rng.choice([1e300, -1e300, 1.7e308]) for _ in JOINTS]
            )
        )
        probe.spin_for(0.02)
    probe.spin_for(1.0)
    for msg in seen.joints[-30:]:
        for q, lo, hi, name in zip(msg.position, LOWER, UPPER, JOINTS):
            assert math.isfinite(q) and lo - 0.05 <= q <= hi + 0.05, (name, q)
    assert seen.command_counts()[1] == N, "a huge finite command was refused"
    probe.node.destroy_publisher(pub)
    assert_still_serving(probe, proc, seen)


# ---------------------------------------------------------------------------------------------
# Fault requests


def random_text(rng: random.Random) -> str:
    alphabet = string.ascii_letters + string.digits + string.punctuation + " éß漢🙂\t\n"
    return "".join(rng.choice(alphabet) for _ in range(rng.randrange(0, 40)))


def plain(s: str) -> bool:
    """Printed as is inside Rust's {:?} (so the message must contain it verbatim)."""
    return all(c.isalnum() and c.isascii() or c in "_-. " for c in s)


def malformed_fault_requests(
    rng: random.Random, n: int
) -> list[tuple[object, str, str]]:
    """(request, expected words, bad value to find verbatim or ""); every one is invalid."""
    near_misses = [
        "panda_joint0",
        "panda_joint8",
        "PANDA_JOINT1",
        " panda_joint1",
        "panda_joint1 ",
        "panda_finger_joint3",
        "panda_joint",
        "",
        "joint1",
        "panda_hand",
        "drawer_top_joint",
        "x" * 5000,
    ]
    models = ["locked", "stuck_at", "limp", "weak"]
    schedules = ["always", "first_half", "second_half", "intermittent"]
    out = []
    for i in range(n):
        req = InjectFault.Request(
            joint=rng.choice(JOINTS),
            model=rng.choice(models),
            value=0.2,
            schedule=rng.choice(schedules),
        )
        kind = i % 7
        if kind == 0:
            req.joint = (
                rng.choice(near_misses) if rng.random() < 0.4 else random_text(rng)
            )
            if req.joint in JOINTS:
                req.joint += "_"
            out.append((req, "unknown joint", req.joint if plain(req.joint) else ""))
        elif kind == 1:
            req.model = rng.choice(["Locked", "stuck", "stuck-at", "", "weak ", "LIMP"])
            if rng.random() < 0.5:
                req.model = random_text(rng)
            if req.model in models:
                req.model += "!"
            out.append(
                (req, "unknown fault model", req.model if plain(req.model) else "")
            )
        elif kind == 2:
            req.schedule = rng.choice(
                ["Always", "never", "half", "window ", "", "random"]
            )
            if rng.random() < 0.5:
                req.schedule = random_text(rng)
            if req.schedule in schedules + ["window", "intermittent_dwell", "onset"]:
                req.schedule += "?"
            out.append(
                (req, "unknown schedule", req.schedule if plain(req.schedule) else "")
            )
        elif kind == 3:
            req.model = rng.choice(["stuck_at", "weak"])
            req.value = rng.choice([math.nan, math.inf, -math.inf])
            out.append((req, "must be finite", ""))
        elif kind == 4:
            req.model = "weak"
            req.value = rng.choice(
                [
                    -1e-9,
                    -1.0,
                    -1e300,
                    1.0 + 1e-9,
                    2.0,
                    1e300,
                    rng.uniform(-1e6, -1e-6),
                    rng.uniform(1.000001, 1e6),
                ]
            )
            out.append((req, "must be in [0, 1]", ""))
        elif kind == 5:
            req.schedule = "window"
            req.end_step = rng.randrange(0, 2**32 - 1)
            req.start_step = rng.randrange(req.end_step, 2**32)
            out.append(
                (req, "needs end_step > start_step", f"start_step={req.start_step}")
            )
        else:
            req.schedule = "intermittent_dwell"
            good = lambda: sorted(rng.randrange(1, 100) for _ in range(2))
            (req.min_on_steps, req.max_on_steps) = good()
            (req.min_off_steps, req.max_off_steps) = good()
            which = rng.choice(["on", "off"])
            lo, hi = (
                (0, rng.randrange(0, 2**32))
                if rng.random() < 0.5
                else (rng.randrange(2, 2**32), 0)
            )
            if lo > 0:
                hi = rng.randrange(0, lo)
            setattr(req, f"min_{which}_steps", lo)
            setattr(req, f"max_{which}_steps", hi)
            out.append((req, "intermittent_dwell", f"got {lo} and {hi}"))
    return out


def test_malformed_fault_requests_are_refused_with_the_reason(
    probe: Probe, sim: tuple[RustProcess, Observer]
) -> None:
    proc, seen = sim
    client = probe.client(InjectFault, f"/{NODE}/inject_fault")
    campaign = malformed_fault_requests(random.Random(11), N)
    started = time.monotonic()
    responses = call_all(probe, client, [req for req, _, _ in campaign])
    elapsed = time.monotonic() - started
    wrong = [
        (
            i,
            req.joint[:40],
            req.model,
            req.value,
            req.schedule,
            resp.success,
            resp.message[:200],
        )
        for i, ((req, words, bad), resp) in enumerate(zip(campaign, responses))
        # Answers are cut to 800 bytes (ros/src/node.rs, MAX_RESPONSE_MESSAGE): the
        # start of a long bad value is still quoted.
        if resp.success
        or words not in resp.message
        or (bad and bad[:200] not in resp.message)
    ]
    assert not wrong, f"{len(wrong)} of {N} not refused as expected, e.g. {wrong[:5]}"
    assert proc.alive(), proc.describe()
    # None of them configured a fault.
    assert probe.spin_until(lambda: bool(seen.statuses), 5.0)
    assert list(seen.statuses[-1].faults) == []
    print(f"{N} malformed fault requests refused in {elapsed:.1f} s")
    probe.node.destroy_client(client)
    assert_still_serving(probe, proc, seen)


# ---------------------------------------------------------------------------------------------
# Scenario files

VALID_FAULT = "  - joint: panda_joint3\n    model: {model}\n    schedule: {schedule}\n"


def one_fault(name: str, model: str = "locked", schedule: str = "always") -> bytes:
    """A scenario file (``name`` its first line) with one fault of panda_joint3."""
    return (
        name + "faults:\n" + VALID_FAULT.format(model=model, schedule=schedule)
    ).encode()


def bad_scenario(rng: random.Random, i: int) -> bytes:
    """A scenario file that must be refused (kind chosen by ``i``)."""
    name = f"name: bad_{i}\n"
    kind = i % 14
    if kind == 0:
        return rng.randbytes(rng.randrange(1, 400))
    if kind == 1:
        return rng.choice([b"", b"   \n", b"~\n", b"[]\n", b"42\n", b"- 1\n- [2]\n"])
    if kind == 2:  # YAML syntax errors
        return rng.choice(
            [
                b"name: [unclosed\n",
                b"name: x\nfaults: {\n",
                b"\tname: x\n",
                b"name: x\n  faults: - joint\n",
                b"name: 'x\n",
                b"name: x: y: z\n",
                b"faults:\n  - joint: a\n   model: b\n",
            ]
        )
    if kind == 3:  # unknown fields
        field = rng.choice(
            ["fault", "Faults", "seed", "scene", random_text(rng) or "?"]
        )
        return (name + f"{field!r}: 1\n").encode()
    if kind == 4:  # missing name
        return (
            "faults:\n" + VALID_FAULT.format(model="locked", schedule="always")
        ).encode()
    if kind == 5:  # wrong types
        return rng.choice(
            [
                name + "faults: 3\n",
                "name: [1, 2]\n",
                name + "faults: {a: 1}\n",
                name + "faults:\n  - 7\n",
                name + "faults:\n  - joint: [1]\n"
                "    model: locked\n    schedule: always\n",
            ]
        ).encode()
    if kind == 6:
        joint = rng.choice(["panda_joint0", "panda_joint8", "PANDA_JOINT3", "x" * 300])
        return (
            name
            + "faults:\n"
            + VALID_FAULT.format(model="locked", schedule="always").replace(
                "panda_joint3", joint
            )
        ).encode()
    if kind == 7:
        model = rng.choice(
            [
                "broken",
                "{ stuck_at: }",
                "{ locked: 1 }",
                "stuck_at",
                "{ weak: [1] }",
                random_text(rng).replace("\n", " ") or "''",
            ]
        )
        return one_fault(name, model=model)
    if kind == 8:
        schedule = rng.choice(
            [
                "never",
                "{ window: { start: 5 } }",
                "{ first_half: 3 }",
                "{ window: { start: -1, end: 4 } }",
                "{ window: { start: 1, end: 4294967296 } }",
            ]
        )
        return one_fault(name, schedule=schedule)
    if kind == 9:  # non-finite or out-of-range parameters
        model = rng.choice(
            [
                "{ stuck_at: .nan }",
                "{ stuck_at: .inf }",
                "{ weak: -.inf }",
                "{ weak: 1.5 }",
                "{ weak: -0.1 }",
                "{ weak: .nan }",
                "{ stuck_at: 1e999 }",
            ]
        )
        return one_fault(name, model=model)
    if kind == 10:  # empty windows, bad dwell bounds
        end = rng.randrange(0, 600)
        schedule = rng.choice(
            [
                f"{{ window: {{ start: {end + rng.randrange(0, 100)}, end: {end} }} }}",
                "{ intermittent_dwell: { min_on: 0, max_on: 5, min_off: 1, max_off: 2 } }",
                "{ intermittent_dwell: { min_on: 9, max_on: 5, min_off: 1, max_off: 2 } }",
                "{ intermittent_dwell: { min_on: 1, max_on: 5, min_off: 3, max_off: 2 } }",
            ]
        )
        return one_fault(name, schedule=schedule)
    if kind == 11:  # the same joint twice
        f = VALID_FAULT.format(model="limp", schedule="always")
        return (name + "faults:\n" + f + f).encode()
    if kind == 12:  # deep nesting and aliases
        depth = rng.randrange(50, 3000)
        return (
            name + "description: " + "[" * depth + "]" * depth + "\nfaults: 3\n"
        ).encode()
    return (name + "faults: &a\n  - *a\n").encode()


def mutant(rng: random.Random, base: bytes) -> bytes:
    out = bytearray(base)
    for _ in range(rng.randrange(1, 5)):
        op = rng.randrange(4)
        if op == 0 and out:
            out[rng.randrange(len(out))] = rng.randrange(256)
        elif op == 1:
            out.insert(
                rng.randrange(len(out) + 1), rng.choice(b":{}[]-#&*!|>'\"\n\t 0.9e")
            )
        elif op == 2 and out:
            j = rng.randrange(len(out))
            del out[j : j + rng.randrange(1, 20)]
        else:
            token = rng.choice(
                [b".nan", b"-1", b"1e999", b"panda_joint9", b"window", b"weak"]
            )
            j = rng.randrange(len(out) + 1)
            out[j:j] = token
    return bytes(out)


def test_malformed_scenario_files_are_refused_naming_the_file(
    probe: Probe, sim: tuple[RustProcess, Observer], tmp_path: Path
) -> None:
    proc, seen = sim
    client = probe.client(LoadScenario, f"/{NODE}/load_scenario")
    rng = random.Random(13)
    folder = tmp_path / "scenarios"
    folder.mkdir()
    must_fail: list[Path] = []
    for i in range(N):
        path = folder / f"bad_{i:04}.yaml"
        path.write_bytes(bad_scenario(rng, i))
        must_fail.append(path)
    shipped = sorted((REPO / "assets" / "scenarios").glob("*.yaml"))
    mutants: list[Path] = []
    for i in range(200):
        path = folder / f"mutant_{i:04}.yaml"
        path.write_bytes(mutant(rng, rng.choice(shipped).read_bytes()))
        mutants.append(path)
    names = [
        "",
        " ",
        "no_such_scenario",
        "../task",
        "..",
        "/",
        "a/../../etc/passwd",
        str(folder / "missing.yaml"),
        "permanent/x",
        "x" * 3000,
        "é🙂",
        "perm\nanent",
    ]

    started = time.monotonic()
    requests = [LoadScenario.Request(scenario=str(p)) for p in must_fail + mutants]
    requests += [LoadScenario.Request(scenario=s) for s in names]
    responses = call_all(probe, client, requests)
    elapsed = time.monotonic() - started

    wrong = []
    for path, resp in zip(must_fail, responses):
        if resp.success or path.name not in resp.message:
            wrong.append(
                (path.name, path.read_bytes()[:120], resp.success, resp.message[:300])
            )
    assert not wrong, (
        f"{len(wrong)} of {N} bad files not refused as expected, e.g. {wrong[:4]}"
    )
    outcomes = {True: 0, False: 0}
    for path, resp in zip(mutants, responses[N:]):
        outcomes[resp.success] += 1
        assert resp.message.strip(), path
        assert resp.success or path.name in resp.message, (path.name, resp.message)
    for name, resp in zip(names, responses[N + len(mutants) :]):
        assert not resp.success and resp.message.strip(), (name, resp.message)
    assert proc.alive(), proc.describe()
    print(
        f"{N} bad scenario files refused, {len(mutants)} mutants "
        f"({outcomes[True]} valid, {outcomes[False]} refused), {len(names)} bad names, "
        f"in {elapsed:.1f} s"
    )
    probe.node.destroy_client(client)
    assert_still_serving(probe, proc, seen)
