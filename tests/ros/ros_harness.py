"""Harness for ROS 2 integration tests of the Rust nodes, with rclpy as the independent client.

The fixtures are registered by ``conftest.py``; test modules import the helper types from here
(``from ros_harness import Probe, RustNodeLauncher, Target``). Beside it: ``ros_graph.py`` (the
ftc graph's binaries and topics, and observers of them), ``ros_interfaces.py`` (the
``ftc_interfaces`` types, skipping a module without them) and ``policy_files.py`` (policy files
for ``ppo_policy``).

Fixtures:

- ``domain_id``: a ROS_DOMAIN_ID of this test's own, held with a file lock, so parallel tests
  (pytest-xdist workers, concurrent pytest runs on the machine) never hear each other's nodes.
- ``rust_binaries``: builds the workspace's binaries and examples once per session (one
  ``cargo build --workspace``, see ``tests/cargo_artifacts.py``) and gives their paths.
- ``probe``: an rclpy node on the test's domain, with helpers to wait on the ROS graph, collect
  messages, publish to a matched subscriber, call services and get and set parameters.
- ``rust_node``: starts a Rust node binary on the test's domain (ROS_DISTRO=jazzy), waits until
  it appears in the graph (bounded, failing with its stderr), and stops it at the end of the test
  (SIGTERM, then SIGKILL).

Helpers: ``ros_env`` (the environment of a process on the test's domain), ``ros_args``
(``--ros-args -p`` overrides), ``run_in_repo`` (a command run to its end in the repository),
``parameter_value`` (a ROS parameter value of a Python value).

Needs the Python venv with the ROS 2 Jazzy wheels (rclpy) active; the ``ftc_interfaces`` types
need ``scripts/build-interfaces.sh <venv>`` first (tests that need them skip otherwise).

Environment: tests use domains ``FTC_TEST_DOMAIN_BASE`` (default 10) to 101, locked in
``FTC_TEST_LOCK_DIR`` (default the temp dir). ``CARGO`` and ``CARGO_TARGET_DIR`` are honoured;
``FTC_CARGO_PROFILE=release`` builds release.
"""

from __future__ import annotations

import fcntl
import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import rclpy
import rclpy.context
import rclpy.executors
import rclpy.node
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

REPO = Path(__file__).resolve().parents[2]

sys.path.insert(0, str(REPO / "tests"))
import cargo_artifacts  # tests/, shared with training/tests

DOMAIN_MAX = 101

_LOCK_DIR = Path(os.environ.get("FTC_TEST_LOCK_DIR", tempfile.gettempdir()))
_next_candidate = itertools.count()


class DomainLease:
    """A ROS_DOMAIN_ID held by this process: an exclusive lock on a file per domain.

    The lock keeps any other test, xdist worker or concurrent pytest run on this machine (other
    people's too) off the domain while the test runs; it goes when released or when the
    process dies.
    """

    def __init__(self) -> None:
        base = int(os.environ.get("FTC_TEST_DOMAIN_BASE", "10"))
        if not 1 <= base <= DOMAIN_MAX:
            raise RuntimeError(
                f"FTC_TEST_DOMAIN_BASE={base} is outside 1..{DOMAIN_MAX}"
            )
        candidates = list(range(base, DOMAIN_MAX + 1))
        # Rotate so that consecutive tests use different domains: a participant of the last
        # test that was killed hard may linger in DDS discovery for a while.
        start = (next(_next_candidate) * 7 + os.getpid()) % len(candidates)
        for domain in candidates[start:] + candidates[:start]:
            path = _LOCK_DIR / f"ftc-ros-domain-{domain}.lock"
            fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.domain, self._fd = domain, fd
            return
        raise RuntimeError(
            f"every ROS domain in {base}..{DOMAIN_MAX} is in use by other tests"
        )

    def release(self) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)


@pytest.fixture
def domain_id() -> Iterator[int]:
    """A ROS_DOMAIN_ID of this test's own, held until the test's nodes are gone."""
    lease = DomainLease()
    try:
        yield lease.domain
    finally:
        lease.release()


# ---------------------------------------------------------------------------------------------
# Processes of the test: environment, arguments, parameter values


def ros_env(domain: int) -> dict[str, str]:
    """This process's environment for a ROS 2 process on ``domain`` (ROS_DISTRO=jazzy, which the
    ros2-client nodes need)."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_DISTRO="jazzy")


def ros_args(*params: str) -> list[str]:
    """The command-line overrides ``--ros-args -p name:=value ...`` of ``params``
    (``"name:=value"`` each); no arguments at all for none."""
    if not params:
        return []
    args = ["--ros-args"]
    for p in params:
        args += ["-p", p]
    return args


def run_in_repo(
    cmd: list[str], *, timeout: float, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """Runs ``cmd`` in the repository to its end (bounded by ``timeout`` s), capturing its
    output as text; the exit code is the caller's to check."""
    return subprocess.run(
        cmd,
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def parameter_value(value: bool | float | str) -> ParameterValue:
    """A ROS parameter value of the Python value's type (bool, integer, double or string)."""
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    raise TypeError(f"no ROS parameter type for {value!r}")


# ---------------------------------------------------------------------------------------------
# Building Rust targets


@dataclass(frozen=True)
class Target:
    """A cargo target: package and ``bin`` or ``example`` name."""

    package: str
    name: str
    kind: str = "bin"  # or "example"


class RustBinaries:
    """The workspace's executables, all built by one cargo command on first use
    (``tests/cargo_artifacts.py``: the same features as ``cargo test --workspace``)."""

    def path(self, target: Target) -> Path:
        try:
            return cargo_artifacts.executable(target.package, target.name, target.kind)
        except cargo_artifacts.CargoBuildError as e:
            pytest.fail(str(e), pytrace=False)


@pytest.fixture(scope="session")
def rust_binaries() -> RustBinaries:
    return RustBinaries()


# ---------------------------------------------------------------------------------------------
# The rclpy side


class Probe:
    """An rclpy node on one domain, with bounded waits on the graph and on messages."""

    def __init__(self, domain: int, name: str = "ftc_test_probe") -> None:
        self.domain = domain
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.node.Node(name, context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(left, 0.05))

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def node_names(self) -> list[tuple[str, str]]:
        return self.node.get_node_names_and_namespaces()

    def has_node(self, name: str, namespace: str = "/") -> bool:
        return (name, namespace) in self.node_names()

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def service_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_service_names_and_types())

    def wait_for_node(
        self, name: str, namespace: str = "/", timeout: float = 15.0
    ) -> bool:
        return self.spin_until(lambda: self.has_node(name, namespace), timeout)

    def collect(
        self, msg_type: Any, topic: str, seconds: float, qos: Any = 10
    ) -> list[Any]:
        """Messages on ``topic`` received during ``seconds`` (after the subscription matched)."""
        got: list[Any] = []
        sub = self.node.create_subscription(msg_type, topic, got.append, qos)
        try:
            self.spin_until(lambda: sub.get_publisher_count() > 0, 10.0)
            got.clear()
            self.spin_for(seconds)
            return list(got)
        finally:
            self.node.destroy_subscription(sub)

    def first(
        self, msg_type: Any, topic: str, timeout: float = 10.0, qos: Any = 10
    ) -> Any | None:
        got: list[Any] = []
        sub = self.node.create_subscription(msg_type, topic, got.append, qos)
        try:
            self.spin_until(lambda: bool(got), timeout)
            return got[0] if got else None
        finally:
            self.node.destroy_subscription(sub)

    def publisher(
        self, msg_type: Any, topic: str, qos: Any = 10, timeout: float = 10.0
    ) -> Any:
        """A publisher on ``topic`` that a subscriber has matched; fails the test if none
        does within ``timeout`` s."""
        pub = self.node.create_publisher(msg_type, topic, qos)
        if not self.spin_until(lambda: pub.get_subscription_count() > 0, timeout):
            self.node.destroy_publisher(pub)
            pytest.fail(f"no subscriber of {topic} within {timeout} s", pytrace=False)
        return pub

    def client(self, srv_type: Any, service: str, timeout: float = 15.0) -> Any:
        """A client of ``service``, once the service is available; fails the test if it is
        not within ``timeout`` s. For several calls on one client (``call`` makes one per
        call)."""
        client = self.node.create_client(srv_type, service)
        if not self.spin_until(client.service_is_ready, timeout):
            self.node.destroy_client(client)
            pytest.fail(
                f"service {service} not available within {timeout} s", pytrace=False
            )
        return client

    def call(
        self, srv_type: Any, service: str, request: Any, timeout: float = 10.0
    ) -> Any:
        """Calls ``service`` and returns the response; fails the test on timeout."""
        client = self.client(srv_type, service, timeout)
        try:
            future = client.call_async(request)
            if not self.spin_until(future.done, timeout):
                pytest.fail(
                    f"service {service} did not answer within {timeout} s",
                    pytrace=False,
                )
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameter(
        self,
        node: str,
        name: str,
        value: bool | float | str | ParameterValue,
        timeout: float = 10.0,
    ) -> Any:
        """Sets parameter ``name`` of ``node`` (``"ftc/renamed"``: with its namespace) through
        its ``set_parameters`` service, as ``ros2 param set`` does; the SetParametersResult.
        ``value``: a ParameterValue, or a Python value (see ``parameter_value``)."""
        if not isinstance(value, ParameterValue):
            value = parameter_value(value)
        req = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        resp = self.call(SetParameters, f"/{node}/set_parameters", req, timeout)
        assert len(resp.results) == 1, resp
        return resp.results[0]

    def get_parameter(
        self, node: str, name: str, timeout: float = 10.0
    ) -> ParameterValue:
        """Parameter ``name`` of ``node``, through its ``get_parameters`` service."""
        req = GetParameters.Request(names=[name])
        resp = self.call(GetParameters, f"/{node}/get_parameters", req, timeout)
        assert len(resp.values) == 1, resp
        return resp.values[0]


@pytest.fixture
def probe(domain_id: int) -> Iterator[Probe]:
    """An rclpy node on the test's domain."""
    p = Probe(domain_id)
    try:
        yield p
    finally:
        p.close()


# ---------------------------------------------------------------------------------------------
# The Rust side


@dataclass
class RustProcess:
    """A running Rust node binary."""

    popen: subprocess.Popen[bytes]
    node_name: str
    namespace: str
    domain: int
    stdout_path: Path
    stderr_path: Path
    cmd: list[str] = field(default_factory=list)

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def stdout(self) -> str:
        return self.stdout_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def assert_running(self) -> None:
        """Fails the test, with the command and its stderr, unless the process is alive and
        has not panicked."""
        assert self.alive(), self.describe()
        assert "panicked" not in self.stderr(), self.describe()

    def stop(self, timeout: float = 10.0) -> int:
        """SIGTERM, then SIGKILL after ``timeout``; returns the exit code."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(timeout=timeout)
        return self.popen.returncode

    def describe(self) -> str:
        code = self.popen.poll()
        state = "still running" if code is None else f"exited with {code}"
        tail = self.stderr()[-3000:] or "(no stderr)"
        return f"`{' '.join(self.cmd)}` (domain {self.domain}) {state}; stderr:\n{tail}"


class RustNodeLauncher:
    """Starts Rust node binaries on one domain and stops them all at teardown."""

    def __init__(self, binaries: RustBinaries, probe: Probe, tmp_path: Path) -> None:
        self.binaries = binaries
        self.probe = probe
        self.tmp_path = tmp_path
        self.processes: list[RustProcess] = []

    def __call__(
        self,
        target: Target,
        node_name: str,
        *,
        namespace: str = "/",
        args: tuple[str, ...] | list[str] = (),
        env: dict[str, str] | None = None,
        wait: bool = True,
        timeout: float = 20.0,
    ) -> RustProcess:
        exe = self.binaries.path(target)
        full_env = ros_env(self.probe.domain)
        full_env.setdefault("RUST_LOG", "warn")
        full_env.setdefault("RUST_BACKTRACE", "1")
        if env:
            full_env.update(env)
        n = len(self.processes)
        out = self.tmp_path / f"{target.name}-{n}.stdout"
        err = self.tmp_path / f"{target.name}-{n}.stderr"
        cmd = [str(exe), *args]
        with out.open("wb") as fo, err.open("wb") as fe:
            popen = subprocess.Popen(
                cmd, env=full_env, stdout=fo, stderr=fe, stdin=subprocess.DEVNULL
            )
        proc = RustProcess(
            popen, node_name, namespace, self.probe.domain, out, err, cmd
        )
        self.processes.append(proc)
        if wait:
            appeared = self.probe.spin_until(
                lambda: not proc.alive() or self.probe.has_node(node_name, namespace),
                timeout,
            )
            if not proc.alive():
                pytest.fail(
                    f"node {namespace} {node_name} died at start: {proc.describe()}",
                    pytrace=False,
                )
            if not appeared:
                proc.stop()
                pytest.fail(
                    f"node {node_name} (namespace {namespace}) did not appear in the graph within "
                    f"{timeout} s; graph has {self.probe.node_names()}; {proc.describe()}",
                    pytrace=False,
                )
        return proc

    def stop_all(self) -> None:
        for proc in self.processes:
            proc.stop()


@pytest.fixture
def rust_node(
    rust_binaries: RustBinaries, probe: Probe, tmp_path: Path
) -> Iterator[RustNodeLauncher]:
    """Starts Rust node binaries on the test's domain; all are stopped after the test."""
    launcher = RustNodeLauncher(rust_binaries, probe, tmp_path)
    try:
        yield launcher
    finally:
        launcher.stop_all()
