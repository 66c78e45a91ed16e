"""Malformed-policy campaign against a running /ppo_policy, over real DDS on loopback.

``panda_sim`` (realtime) and ``ppo_policy`` (on the shipped policy, policies/default.onnx) run on
the test's own ROS domain (ros_harness.py). The test writes more than 1,000 bad policy files to
a temp dir, from seeded generators so a failure reproduces, and offers each through the
``/ppo_policy/swap_policy`` service (a few also through the ``policy_path`` parameter, with
SetParameters):

- the file level: empty files, a valid file truncated at several hundred lengths, random bytes,
  and byte-level mutants and single-bit flips of a valid file that no longer decode as ONNX
  (mutants that still decode may be valid policies and are left to
  ``policy/tests/malformed_onnx_replay.rs``); nonexistent paths, directories, the empty path;
- the graph: wrong input and output shapes, wrong element types, extra or missing inputs and
  outputs, graphs tract cannot build (unknown operators, dangling outputs);
- the contract: each metadata key missing, malformed values (not numbers, NaN, bad JSON), and
  each contract field wrong: contract version, task version, joint names and order,
  observation and action lengths, control period, action scale and clip, speed scales, the
  observation layout and the joint limits it was scaled with;
- the behaviour: networks that give NaN, or finite actions outside [-1, 1], on the probe
  observations.

The variants are made with the ``onnx`` package from ftc-policy's ``valid.onnx`` fixture (3.8 kB,
so a load costs milliseconds), its ``task_version`` set to the shipped task's.

Each one must be answered ``success: false`` with a message that names the file and the reason
of its category (each category has its own kind of message); the active policy (ActivePolicy's
content hash, latched) never changes; commands keep flowing on /panda_sim/commands in every
window of the campaign and the simulator's watchdog never holds the arm; ppo_policy stays alive
and never panics. Afterwards a valid file (the shipped policy copied to the temp dir) is
accepted and becomes active.

Bounded and self-stopping: at most ``IN_FLIGHT`` requests wait at a time (below the node's
loader queue of 8, nodes/src/control/swap.rs, so none is refused as busy), each answer is
awaited with a generous timeout, and the test stops after the last one.

Found by this campaign: a network with NaN (or infinite) weights before its final Tanh loaded,
because tract's Tanh turns NaN into a finite value (about -1) and every probe action looked
fine; ftc-policy now refuses NaN and infinite weights (the ``nan_weights`` and ``inf_weights``
categories).

Every answer here stays below about 600 bytes (the file's path, in the temp dir, is named once).
Today a swap_policy answer of about 1,260 bytes or more (a path of 1,160 characters) does not
reach rclpy, and no later answer does either (RustDDS to Fast DDS, being fixed separately), so
no case here has a long path; ``call_all`` would fail naming the first unanswered request.

Run with ``FTC_CARGO_PROFILE=release`` to reuse a release build.
"""

from __future__ import annotations

import itertools
import json
import random
import re
import shutil
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import onnx
import pytest
from google.protobuf.message import DecodeError
from onnx import TensorProto, helper, numpy_helper
from policy_files import FIXTURES, SHIPPED, TASK_VERSION, sha256
from ros_graph import (
    ACTIVE_POLICY,
    COMMANDS,
    LATCHED,
    POLICY,
    Diagnostics,
    EpisodeStatuses,
    Topic,
    start_graph,
)
from ros_harness import Probe, RustNodeLauncher
from ros_interfaces import ActivePolicy, SwapPolicy
from std_msgs.msg import Float64MultiArray

NODE = "ppo_policy"
# Requests waiting for an answer at a time: below the loader's queue (8).
IN_FLIGHT = 6
# Generous bound for the oldest waiting request to be answered on a loaded machine.
ANSWER_TIMEOUT_S = 30.0
# Between two chunks of this many requests at least one command must come.
CHUNK = 50
# Commands are also counted in windows of this length (s); each must hold at least one.
WINDOW_S = 1.0
# The contract keys the runtime requires (policy/src/contract.rs, from_metadata).
REQUIRED_KEYS = [
    "contract_version",
    "task_version",
    "obs_dim",
    "action_dim",
    "joint_names",
    "obs_layout",
    "action_scale",
    "control_period_s",
    "trained_with",
]


# ---------------------------------------------------------------------------------------------
# The campaign: (file, category); each category's refusal has its own kind of message.

# The words every refusal of a category carries (a regular expression; ``{name}`` is the file
# name, ``{size}`` its length in bytes).
EXPECTED: dict[str, str] = {
    "empty": r"the file is empty \(0 bytes\)",
    # A cut at a field boundary decodes, without what follows (valid.onnx: the last
    # metadata entry, trained_with).
    "truncated_decodes": r'metadata key "\w+" is missing|decodes to no model',
    "truncated": r"not a readable ONNX model \({size} bytes; truncated or not ONNX\)",
    "random": r"not a readable ONNX model \({size} bytes; truncated or not ONNX\)",
    "mutant": r"not a readable ONNX model \({size} bytes; truncated or not ONNX\)",
    "bit_flip": r"not a readable ONNX model \({size} bytes; truncated or not ONNX\)",
    "no_such_file": r"cannot read it: No such file or directory",
    "directory": r"cannot read it: Is a directory",
    "empty_path": r"cannot read it: No such file or directory",
    "input_shape": r'input "obs" has shape .*, expected \[(batch or )?1, 23\]',
    "output_shape": r'output "action" has shape .*, expected \[(batch or )?1, 9\]',
    "input_dtype": r'input "obs" has element type \w+, expected float32',
    "output_dtype": r'output "action" has element type \w+, expected float32',
    "tensor_count": r"the graph has \d+ (inputs|outputs), a policy has exactly 1",
    "tract": r"tract failed while|is produced by no node",
    "missing_metadata": r'metadata key "\w+" is missing \(present: ',
    "malformed_metadata": r'metadata "\w+" = .* is malformed: ',
    "contract_version": r'contract version ".*", this runtime reads "ftc-policy/1"',
    "task_version": r"trained on task .*, but the task file here is " + TASK_VERSION,
    "joint_order": r"joint order differs at index \d+ ",
    "obs_dim": r"input length \d+, but the task's observation with the policy's history_frames gives 23",
    "action_dim": r"action length \d+, the task's is 9",
    "control_period": r"control period \S+ s, the task's is 0\.01666",
    "action_scale": r"action_scale \S+, the task's is 7\.5",
    "action_clip": r"action_clip \S+, the task's is 1",
    "speed_scales": r"speed scale of joint \d is \S+, the task's is",
    "obs_layout": r"observation layout: \S+.* is .*, the task's is",
    "joint_limits": r"joint panda_\w+ was scaled with limits \[.*\] in training, the robot's are",
    "nan_weights": r'weight "[\w.]+" holds NaN at index \d+; a network with NaN or infinite '
    r"weights is refused",
    "inf_weights": r'weight "[\w.]+" holds -?inf at index \d+; a network with NaN or infinite '
    r"weights is refused",
    "nan_output": r"gave action\[\d\] = (NaN|-?inf) \(must be finite and within \[-1, 1\]\)",
    "out_of_range": r"gave action\[\d\] = \S+ \(must be finite and within \[-1, 1\]\)",
}


@dataclass
class Case:
    path: str
    category: str

    def expected(self) -> re.Pattern[str]:
        p = Path(self.path)
        size = p.stat().st_size if p.is_file() else 0
        return re.compile(
            EXPECTED[self.category].format(name=re.escape(p.name), size=size)
        )


class Campaign:
    """Writes the bad files into ``folder``, a category at a time."""

    def __init__(self, folder: Path, rng: random.Random) -> None:
        self.folder = folder
        self.rng = rng
        self.cases: list[Case] = []
        base = onnx.load(str(FIXTURES / "valid.onnx"))
        set_meta(base, task_version=TASK_VERSION)
        self.base = base
        self.base_bytes = base.SerializeToString()
        self.meta = {p.key: p.value for p in base.metadata_props}

    def add(self, category: str, data: bytes | onnx.ModelProto) -> Path:
        if isinstance(data, onnx.ModelProto):
            data = data.SerializeToString()
        path = self.folder / f"{category}_{len(self.cases):04}.onnx"
        path.write_bytes(data)
        self.cases.append(Case(str(path), category))
        return path

    def variant(self, category: str, edit, *args) -> None:
        m = onnx.ModelProto()
        m.CopyFrom(self.base)
        edit(m, *args)
        self.add(category, m)

    def meta_variant(self, category: str, **values: str | None) -> None:
        self.variant(category, lambda m: set_meta(m, **values))


def set_meta(model: onnx.ModelProto, **values: str | None) -> None:
    """Sets (``None``: removes) metadata_props, keeping the order of the others."""
    kept = [(p.key, p.value) for p in model.metadata_props if p.key not in values]
    order = [p.key for p in model.metadata_props]
    del model.metadata_props[:]
    new = dict(kept)
    for k, v in values.items():
        if v is not None:
            new[k] = v
    for k in order + [k for k in new if k not in order]:
        if k in new:
            model.metadata_props.add(key=k, value=new.pop(k))


def decodes(data: bytes) -> bool:
    """Whether protobuf decodes ``data`` as a ModelProto (onnx's own decoder)."""
    try:
        onnx.ModelProto.FromString(data)
    except (DecodeError, RuntimeError, ValueError):
        return False
    return True


def mutate(rng: random.Random, data: bytes) -> bytes:
    """One to four of libFuzzer's classic mutations (as fuzz/mutate.rs does)."""
    out = bytearray(data)
    for _ in range(rng.randrange(1, 5)):
        op = rng.randrange(5)
        if op == 0 and out:
            out[rng.randrange(len(out))] = rng.randrange(256)
        elif op == 1:
            j = rng.randrange(len(out) + 1)
            out[j:j] = rng.randbytes(rng.randrange(1, 8))
        elif op == 2 and out:
            j = rng.randrange(len(out))
            del out[j : j + rng.randrange(1, 32)]
        elif op == 3 and out:
            j = rng.randrange(len(out))
            k = rng.randrange(j, min(len(out), j + 64) + 1)
            at = rng.randrange(len(out) + 1)
            out[at:at] = out[j:k]
        elif out:
            out[rng.randrange(len(out))] ^= 1 << rng.randrange(8)
    return bytes(out)


def scale_initializers(model: onnx.ModelProto, factor: float) -> None:
    for t in model.graph.initializer:
        a = numpy_helper.to_array(t) * factor
        t.CopyFrom(numpy_helper.from_array(a.astype(a.dtype), t.name))


def set_initializer_value(model: onnx.ModelProto, value: float, every: bool) -> None:
    """Puts ``value`` into the last layer's bias (all of it, or one entry)."""
    t = model.graph.initializer[-1]
    a = numpy_helper.to_array(t).copy()
    if every:
        a[...] = value
    else:
        a.flat[0] = value
    t.CopyFrom(numpy_helper.from_array(a, t.name))


def drop_final_tanh(model: onnx.ModelProto, gain: float) -> None:
    """Output straight from the last Gemm, its weights times ``gain``: finite, unbounded."""
    g = model.graph
    tanh = next(n for n in g.node if n.op_type == "Tanh")
    produced = tanh.input[0]
    g.node.remove(tanh)
    for n in g.node:
        for i, o in enumerate(n.output):
            if o == produced:
                n.output[i] = g.output[0].name
    scale_initializers(model, gain)


def set_dims(vi: onnx.ValueInfoProto, dims: list[int | str]) -> None:
    shape = vi.type.tensor_type.shape
    del shape.dim[:]
    for d in dims:
        if isinstance(d, str):
            shape.dim.add(dim_param=d)
        else:
            shape.dim.add(dim_value=d)


def build_campaign(folder: Path, rng: random.Random) -> Campaign:
    c = Campaign(folder, rng)
    base, meta = c.base_bytes, c.meta

    # -- the file level
    for _ in range(3):
        c.add("empty", b"")
    lengths = sorted(rng.sample(range(1, len(base)), 400))
    for n in lengths:
        if decodes(base[:n]):
            # A cut at a field boundary: decodes, with what followed lost.
            c.add("truncated_decodes", base[:n])
        else:
            c.add("truncated", base[:n])
    for _ in range(150):
        n = rng.choice([1, 2, 7, 16, 100, 1000, 4096, rng.randrange(1, 20000)])
        data = rng.randbytes(n)
        if not decodes(data):
            c.add("random", data)
    made = 0
    while made < 200:
        data = mutate(rng, base)
        if not decodes(data):
            c.add("mutant", data)
            made += 1
    made = 0
    while made < 120:
        data = bytearray(base)
        data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        if not decodes(bytes(data)):
            c.add("bit_flip", bytes(data))
            made += 1
    for name in ["missing.onnx", "no/such/dir/p.onnx", "missing dir/ä ö.onnx"]:
        c.cases.append(Case(str(folder / name), "no_such_file"))
    c.cases.append(Case("/nonexistent/policy.onnx", "no_such_file"))
    c.cases.append(Case("relative/missing.onnx", "no_such_file"))
    (folder / "a_dir.onnx").mkdir()
    for d in [str(folder), str(folder / "a_dir.onnx"), "/", "/tmp", "."]:
        c.cases.append(Case(d, "directory"))
    c.cases.append(Case("", "empty_path"))

    # -- the graph
    for dims in [
        [1, 22],
        [1, 24],
        ["batch", 24],
        ["batch", 0],
        ["batch", 230],
        [23],
        ["batch", 23, 1],
        [1, 1, 23],
        [2, 23],
        ["batch", "features"],
        [],
        [23, "batch"],
        [1000, 23],
    ]:
        c.variant("input_shape", lambda m, d=dims: set_dims(m.graph.input[0], d))
    for dims in [
        [1, 8],
        [1, 10],
        ["batch", 0],
        ["batch", 90],
        [9],
        ["batch", 9, 1],
        [2, 9],
        ["batch", "actions"],
        [],
        [9, "batch"],
    ]:
        c.variant("output_shape", lambda m, d=dims: set_dims(m.graph.output[0], d))
    for t in [
        TensorProto.DOUBLE,
        TensorProto.FLOAT16,
        TensorProto.BFLOAT16,
        TensorProto.INT64,
        TensorProto.INT32,
        TensorProto.INT8,
        TensorProto.UINT8,
        TensorProto.BOOL,
        TensorProto.STRING,
        TensorProto.COMPLEX64,
    ]:
        c.variant(
            "input_dtype",
            lambda m, t=t: setattr(m.graph.input[0].type.tensor_type, "elem_type", t),
        )
        c.variant(
            "output_dtype",
            lambda m, t=t: setattr(m.graph.output[0].type.tensor_type, "elem_type", t),
        )

    def extra_input(m: onnx.ModelProto) -> None:
        m.graph.input.append(
            helper.make_tensor_value_info("aux", TensorProto.FLOAT, [1, 3])
        )

    def extra_output(m: onnx.ModelProto) -> None:
        m.graph.output.append(
            helper.make_tensor_value_info(
                m.graph.node[0].output[0], TensorProto.FLOAT, None
            )
        )

    c.variant("tensor_count", extra_input)
    c.variant("tensor_count", extra_output)
    c.variant("tensor_count", lambda m: m.graph.ClearField("output"))
    c.variant("tensor_count", lambda m: m.graph.ClearField("input"))

    def unknown_op(m: onnx.ModelProto, op: str) -> None:
        m.graph.node[-1].op_type = op

    for op in ["NoSuchOp", "Tanhh", "", "Loop"]:
        c.variant("tract", unknown_op, op)

    def dangling(m: onnx.ModelProto) -> None:
        m.graph.output[0].name = "nothing_makes_this"

    c.variant("tract", dangling)

    def missing_initializer(m: onnx.ModelProto) -> None:
        m.graph.initializer.pop()

    c.variant("tract", missing_initializer)

    # -- the contract
    for key in REQUIRED_KEYS:
        c.meta_variant("missing_metadata", **{key: None})
        others = [k for k in REQUIRED_KEYS if k != key]
        c.meta_variant(
            "missing_metadata",
            **{k: None for k in [key, *rng.sample(others, rng.randrange(0, 4))]},
        )
    c.variant("missing_metadata", lambda m: m.ClearField("metadata_props"))
    for key, values in {
        "obs_dim": ["", "23.0", "-1", "abc", "1e3", "٢٣", "99999999999999999999999"],
        "action_dim": ["nine", "9 9", "-9", "0x9"],
        "action_scale": ["", "x", "NaN", "inf", "-inf", "7,5", "1e999"],
        "control_period_s": ["NaN", "one sixtieth", "1/60", "inf"],
        "action_clip": ["nan", "?", "inf"],
        "joint_names": ["", "not json", "[1, 2]", '{"a": 1}', "[", "null"],
        "speed_scales": ["[1", "x", '["a"]'],
        "obs_layout": ["", "{", "[]", '{"clip": 5.0}', '{"terms": []}'],
        "trained_with": ["", "{", "not json"],
    }.items():
        for v in values:
            c.meta_variant("malformed_metadata", **{key: v})
    for v in [
        "ftc-policy/2",
        "ftc-policy/0",
        "",
        "FTC-POLICY/1",
        "ftc-policy/1 ",
        "ftc-policy/10",
        "x" * 64,
    ]:
        c.meta_variant("contract_version", contract_version=v)
    for v in [
        "",
        "task-fnv1a64:0123456789abcdef",
        TASK_VERSION.upper(),
        TASK_VERSION + " ",
        "task-fnv1a64:f1x7ure0f1x7ure0",
        *(f"task-fnv1a64:{rng.getrandbits(64):016x}" for _ in range(5)),
    ]:
        c.meta_variant("task_version", task_version=v)
    names = json.loads(meta["joint_names"])
    joint_lists = [names[:-1], names + ["panda_joint8"], [], names[::-1]]
    for _ in range(12):
        p = list(names)
        while p == names:
            rng.shuffle(p)
        joint_lists.append(p)
    for i in range(9):
        p = list(names)
        p[i] = p[i].upper() if i % 2 else p[i] + "_"
        joint_lists.append(p)
    for p in joint_lists:
        c.meta_variant("joint_order", joint_names=json.dumps(p))
    for v in [0, 1, 22, 24, 46, 230, 1000]:
        c.meta_variant("obs_dim", obs_dim=str(v))
    for v in [0, 1, 7, 8, 10, 18]:
        c.meta_variant("action_dim", action_dim=str(v))
    for v in [
        0.0,
        0.01,
        1 / 50,
        1 / 120,
        0.001,
        1.0,
        -1 / 60,
        1e300,
        0.0167,
        1 / 60 * 1.001,
    ]:
        c.meta_variant("control_period", control_period_s=repr(v))
    for v in [0.0, 1.0, 7.0, 7.6, -7.5, 75.0, 7.5 * (1 + 1e-6), 1e-300, 1e300]:
        c.meta_variant("action_scale", action_scale=repr(v))
    for v in [0.0, 0.5, 2.0, -1.0, 1e9]:
        c.meta_variant("action_clip", action_clip=repr(v))
    speeds = json.loads(meta["speed_scales"])
    for i in range(9):
        s = list(speeds)
        s[i] = s[i] * 2 + 0.5
        c.meta_variant("speed_scales", speed_scales=json.dumps(s))

    def layout_variant(edit) -> None:
        lay = json.loads(meta["obs_layout"])
        edit(lay)
        c.meta_variant("obs_layout", obs_layout=json.dumps(lay))

    for v in [1.0, 5.5, 10.0, 0.0]:
        layout_variant(lambda lay, v=v: lay.__setitem__("clip", v))
    layout_variant(lambda lay: lay["terms"].reverse())
    layout_variant(lambda lay: lay["terms"].pop())
    layout_variant(lambda lay: lay["terms"][2].__setitem__("name", "to_goal"))
    layout_variant(lambda lay: lay["terms"][1].__setitem__("size", 7))
    for v in [1.0, 0.0, 0.2, "0.1"]:
        layout_variant(lambda lay, v=v: lay["terms"][1].__setitem__("scale", v))
    for j in range(9):
        for bound in ["lower", "upper"]:
            lay = json.loads(meta["obs_layout"])
            lay["terms"][0][bound][j] += rng.choice([0.1, -0.01, 1e-5])
            c.meta_variant("joint_limits", obs_layout=json.dumps(lay))

    # -- the weights and the behaviour on the probe observations
    def weight(m: onnx.ModelProto, value: float, tensor: int, every: bool) -> None:
        t = m.graph.initializer[tensor]
        a = numpy_helper.to_array(t).copy()
        if every:
            a[...] = value
        else:
            a.flat[rng.randrange(a.size)] = value
        t.CopyFrom(numpy_helper.from_array(a, t.name))

    for value, category in [
        (float("nan"), "nan_weights"),
        (float("inf"), "inf_weights"),
        (-float("inf"), "inf_weights"),
    ]:
        for tensor in range(len(c.base.graph.initializer)):
            for every in [True, False]:
                c.variant(category, weight, value, tensor, every)
    nan = onnx.load(str(FIXTURES / "nan_output.onnx"))
    set_meta(nan, task_version=TASK_VERSION)
    c.add("nan_output", nan)

    def overflow(m: onnx.ModelProto) -> None:
        # inf - inf in the last layer: NaN computed from finite weights.
        drop_final_tanh(m, 1.0)
        w = m.graph.initializer[2]
        a = numpy_helper.to_array(w).copy()
        a[0, :] = 3e38
        a[0, ::2] = -3e38
        w.CopyFrom(numpy_helper.from_array(a, w.name))
        b = m.graph.initializer[1]
        b.CopyFrom(numpy_helper.from_array(numpy_helper.to_array(b) * 0 + 10.0, b.name))

    c.variant("nan_output", overflow)

    def unbounded(m: onnx.ModelProto, gain: float, bias: float | None) -> None:
        drop_final_tanh(m, gain)
        if bias is not None:
            set_initializer_value(m, bias, every=False)

    for gain, bias in [
        (50.0, None),
        (1e3, None),
        (1e30, None),
        (1.0, 2.0),
        (1.0, -5.0),
        (1.0, 1e30),
        (1e20, 1e20),
    ]:
        c.variant("out_of_range", unbounded, gain, bias)
    big = onnx.load(str(FIXTURES / "out_of_range.onnx"))
    set_meta(big, task_version=TASK_VERSION)
    c.add("out_of_range", big)
    return c


# ---------------------------------------------------------------------------------------------
# The graph


class Watch:
    """Commands (with their arrival times), the latched active policy, the episode status and
    /diagnostics."""

    def __init__(self, probe: Probe) -> None:
        self.command_times = Topic(
            probe, Float64MultiArray, COMMANDS, keep=lambda _m: time.monotonic()
        )
        self.active = Topic(probe, ActivePolicy, ACTIVE_POLICY, LATCHED)
        self.held_by_watchdog = 0
        self.statuses = EpisodeStatuses(probe, keep=self._status, bound=200)
        self.diagnostics = Diagnostics(probe, bound=200)

    def _status(self, msg):
        self.held_by_watchdog += bool(msg.held_by_watchdog)
        return msg

    def windows(self, start: float, end: float) -> list[int]:
        """Commands received in each ``WINDOW_S`` window of [start, end)."""
        counts = [0] * max(1, int((end - start) // WINDOW_S))
        for t in self.command_times:
            i = int((t - start) // WINDOW_S)
            if 0 <= i < len(counts):
                counts[i] += 1
        return counts


def call_all(probe: Probe, client, paths: list[str], watch: Watch) -> list:
    """Calls swap_policy on every path, ``IN_FLIGHT`` at a time; the responses in order. Fails
    naming the request if one stays unanswered (its answer lost) for ``ANSWER_TIMEOUT_S``, or
    if no command came between two chunks of ``CHUNK`` requests."""
    responses: list = [None] * len(paths)
    waiting: dict[int, tuple[object, float]] = {}
    sent = 0
    commands = len(watch.command_times)
    while sent < len(paths) or waiting:
        if sent % CHUNK == 0 and sent > 0 and not waiting:
            assert probe.spin_until(
                lambda n=commands: len(watch.command_times) > n, ANSWER_TIMEOUT_S
            ), (
                f"no command on /panda_sim/commands during requests {sent - CHUNK}..{sent}"
            )
            commands = len(watch.command_times)
        while sent < len(paths) and len(waiting) < IN_FLIGHT:
            if sent % CHUNK == 0 and sent > 0 and waiting:
                break
            future = client.call_async(SwapPolicy.Request(path=paths[sent]))
            waiting[sent] = (future, time.monotonic())
            sent += 1
        probe.spin_until(lambda: any(f.done() for f, _ in waiting.values()), 0.5)
        for i, (f, _) in list(waiting.items()):
            if f.done():
                responses[i] = f.result()
                del waiting[i]
        oldest = min(waiting, default=None)
        if (
            oldest is not None
            and time.monotonic() - waiting[oldest][1] > ANSWER_TIMEOUT_S
        ):
            answered = [r for r in responses if r is not None]
            longest = max((len(r.message.encode()) for r in answered), default=0)
            pytest.fail(
                f"swap_policy request {oldest} ({paths[oldest]!r}) not answered within "
                f"{ANSWER_TIMEOUT_S} s; {len(answered)} answered so far, the longest "
                f"message {longest} bytes",
                pytrace=False,
            )
    return responses


REFUSAL = "refused; the running policy continues: "


def refusal_problems(
    case: Case, success: bool, message: str, prefix: str = REFUSAL
) -> str | None:
    """Why this answer is not the refusal ``case`` deserves, or None."""
    if success:
        return "accepted"
    if not message.strip():
        return "empty message"
    if not message.startswith(prefix):
        return "not a refusal"
    if case.expected().search(message) is None:
        return f"not /{case.expected().pattern}/"
    if case.path and f"policy {case.path}:" not in message:
        return "the file is not named"
    return None


def test_malformed_policy_files_are_refused_and_the_running_policy_continues(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    folder = tmp_path / "policies"
    folder.mkdir()
    made = time.monotonic()
    campaign = build_campaign(folder, random.Random(17))
    made = time.monotonic() - made
    cases = campaign.cases
    assert len(cases) >= 1000, len(cases)

    watch = Watch(probe)
    policy, sim = start_graph(rust_node, POLICY, stepping="realtime")
    shipped = sha256(SHIPPED)
    assert probe.spin_until(
        lambda: len(watch.command_times) >= 10 and bool(watch.active), 30.0
    ), f"no commands or active policy: {policy.describe()}"
    assert watch.active[-1].content_hash == shipped, watch.active[-1]
    client = probe.client(SwapPolicy, f"/{NODE}/swap_policy")

    started = time.monotonic()
    responses = call_all(probe, client, [c.path for c in cases], watch)
    elapsed = time.monotonic() - started
    policy.assert_running()

    # Every one refused with its category's reason, naming the file.
    wrong = []
    kinds: dict[str, Counter] = defaultdict(Counter)
    for case, r in zip(cases, responses):
        problem = refusal_problems(case, r.success, r.message)
        if problem or r.content_hash:
            wrong.append((case.category, case.path, problem, r.message[:400]))
        # The kind of message: its wording with the file, numbers and quoted values out.
        kinds[case.category][message_kind(r.message, case.path)] += 1
    assert not wrong, (
        f"{len(wrong)} of {len(cases)} not refused as expected: {wrong[:6]}"
    )
    # Categories of distinct checks get distinct kinds of message (the file-level ones share
    # the decoder's, with the file's size).
    main_kind = {cat: k.most_common(1)[0][0] for cat, k in kinds.items()}
    decoder = {"truncated", "random", "mutant", "bit_flip"}
    unreadable = {"no_such_file", "empty_path"}
    metadata = {"missing_metadata", "truncated_decodes"}
    for (a, ka), (b, kb) in itertools.combinations(sorted(main_kind.items()), 2):
        if not any({a, b} <= family for family in (decoder, unreadable, metadata)):
            assert ka != kb, (a, b, ka)
    longest = max(len(r.message.encode()) for r in responses)

    # A handful through the policy_path parameter: refused with the same reasons.
    by_category: dict[str, Case] = {}
    for case in cases:
        by_category.setdefault(case.category, case)
    for cat in [
        "truncated",
        "mutant",
        "joint_order",
        "nan_weights",
        "input_dtype",
        "task_version",
        "directory",
        "no_such_file",
    ]:
        case = by_category[cat]
        r = probe.set_parameter(NODE, "policy_path", case.path, timeout=30.0)
        problem = refusal_problems(
            case, r.successful, r.reason, "parameter 'policy_path': " + REFUSAL
        )
        assert problem is None, (cat, case.path, problem, r.reason)
    end = time.monotonic()

    # The running policy never changed, commands flowed in every window, no watchdog hold.
    assert all(a.content_hash == shipped for a in watch.active), [
        (a.content_hash, a.path) for a in watch.active
    ]
    counts = watch.windows(started, end)
    assert min(counts) >= 1, f"a {WINDOW_S} s window without commands: {counts}"
    assert watch.held_by_watchdog == 0, "the simulator's watchdog held the arm"
    assert probe.spin_until(
        lambda: (
            watch.diagnostics.value(f"{NODE}: policy", "swaps_refused")
            == str(len(cases))
        ),
        10.0,
    ), watch.diagnostics.value(f"{NODE}: policy", "swaps_refused")
    assert watch.diagnostics.value(f"{NODE}: policy", "swaps") == "0"
    policy.assert_running()
    sim.assert_running()

    # A valid file is still accepted and becomes active.
    good = tmp_path / "shipped_copy.onnx"
    shutil.copy(SHIPPED, good)
    r = probe.call(
        SwapPolicy,
        f"/{NODE}/swap_policy",
        SwapPolicy.Request(path=str(good)),
        timeout=30.0,
    )
    assert r.success and r.content_hash == shipped, r.message
    assert probe.spin_until(
        lambda: (
            watch.active[-1].path == str(good)
            and watch.active[-1].content_hash == shipped
        ),
        10.0,
    ), watch.active[-1]
    n = len(watch.command_times)
    assert probe.spin_until(lambda: len(watch.command_times) > n + 10, 10.0)
    policy.assert_running()

    rate = len(cases) / elapsed
    per_window = sorted(counts)
    print(
        f"{len(cases)} bad policies ({len(kinds)} categories, made in {made:.2f} s) refused "
        f"in {elapsed:.1f} s ({rate:.0f}/s); commands per {WINDOW_S} s window: min "
        f"{per_window[0]}, median {per_window[len(per_window) // 2]}; longest answer "
        f"{longest} bytes"
    )
    for cat, k in sorted(kinds.items()):
        print(
            f"  {cat}: {sum(k.values())}, {len(k)} kind(s): {k.most_common(1)[0][0][:110]}"
        )


def message_kind(message: str, path: str) -> str:
    """The wording of a refusal without the file, numbers and quoted values."""
    if path:
        message = message.replace(path, "<file>")
    message = re.sub(r'"(?:[^"\\]|\\.)*"', '"…"', message)
    message = re.sub(r"\[[^\]]*\]", "[…]", message)
    return re.sub(r"-?\b\d[\w.+-]*", "#", message)
