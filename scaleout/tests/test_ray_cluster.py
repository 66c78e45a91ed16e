"""ftc_ray on a real two-node Ray cluster on this machine (`ray start --head` and a second
`ray start --address`, one CPU each, loopback ports): distributed eval equals in-process `ftc eval`
episode by episode, a distributed report equals `ftc report` row by row, a killed node loses no
episode, and a 2-actor training smoke run exports a valid policy."""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import build_products
import cargo_artifacts
import pytest

REPO = Path(__file__).resolve().parents[2]
RAY = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
if RAY is None:
    build_products.missing("the ray command (requirements.txt)", "scripts/setup-python.sh")
build_products.require_module("ftc_env", "the ftc_env extension", "training/build.sh .venv")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def descendants(pid: int) -> list[int]:
    """Every process below `pid`, from /proc (Linux)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


class Cluster:
    """A head node and one worker node, each `--num-cpus 1`, in their own temp dir and process groups."""

    def __init__(self, tmp: Path):
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        # RAY_AUTH_MODE explicit: with it unset, `ray start --head` turns token auth on whenever a
        # ~/.ray/auth_token exists (any earlier local `ray.init()` writes one), and this driver, started
        # without it, is then refused (InvalidAuthToken). A loopback test cluster runs without tokens.
        self.env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled",
                    "PYTHONPATH": os.pathsep.join(
            [str(REPO / "scaleout"), os.environ.get("PYTHONPATH", "")])}
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []
        self.start_node(head=True)
        self.start_node(head=False)

    def start_node(self, head: bool) -> subprocess.Popen:
        args = [RAY, "start", "--block", "--num-cpus", "1", "--disable-usage-stats",
                "--node-ip-address", "127.0.0.1"]
        if head:
            args += ["--head", "--port", str(self.port), "--include-dashboard", "false",
                     "--temp-dir", str(self.tmp / "ray")]
        else:
            args += ["--address", self.address]
        log = open(self.tmp / f"node{len(self.procs)}.log", "w")  # noqa: SIM115 (kept open with the node)
        p = subprocess.Popen(args, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def wait_nodes(self, n: int, timeout: float = 180.0) -> None:
        import ray

        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if len([x for x in ray.nodes() if x.get("Alive")]) >= n:
                return
            time.sleep(0.5)
        raise TimeoutError(f"{n} Ray nodes did not come up in {timeout} s (logs in {self.tmp})")

    def kill_worker_node(self) -> None:
        # The node's whole process tree at once, its actors' worker processes included: killing the
        # process group alone left a running actor alive until it noticed its raylet gone, and with
        # short chunks its chunk often finished first, so nothing was lost and nothing retried.
        tree = descendants(self.procs[1].pid)
        os.killpg(self.procs[1].pid, signal.SIGKILL)
        for pid in tree:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    import ray

    # Ray's sockets live under its temp dir, and AF_UNIX paths must stay under 108 bytes: a short one.
    c = Cluster(Path(tempfile.mkdtemp(prefix="ftcray", dir="/tmp")))
    auth = os.environ.get("RAY_AUTH_MODE")
    os.environ["RAY_AUTH_MODE"] = "disabled"  # this driver as the nodes (see Cluster)
    try:
        # The head must be up before a driver connects.
        t0 = time.monotonic()
        while True:
            try:
                ray.init(address=c.address, log_to_driver=False)
                break
            except ConnectionError:
                if time.monotonic() - t0 > 180:  # a loaded 2-core box starts a head slowly
                    raise
                time.sleep(1)
        c.wait_nodes(2)
        yield c
    finally:
        ray.shutdown()
        c.stop()
        shutil.rmtree(c.tmp, ignore_errors=True)
        if auth is None:
            os.environ.pop("RAY_AUTH_MODE", None)
        else:
            os.environ["RAY_AUTH_MODE"] = auth


def in_process(tmp_path: Path, controller: str, scenarios: str, episodes: int, seed: int) -> dict:
    ftc = cargo_artifacts.executable("ftc-cli", "ftc")
    out = tmp_path / "local.json"
    subprocess.run([str(ftc), "eval", "--controller", controller, "--scenarios", scenarios, "--episodes",
                    str(episodes), "--seed", str(seed), "--json", str(out)], check=True, capture_output=True,
                   timeout=600)
    return json.loads(out.read_text())


def outcomes(doc: dict) -> list[list[dict]]:
    return [row["outcomes"] for row in doc["scenarios"]]


def test_distributed_eval_equals_in_process_episode_by_episode(cluster, tmp_path):
    from ftc_ray import EvalJob, run_eval

    job = EvalJob(controller="ik-fault-aware", scenarios="no_fault,permanent", episodes=6, seed=17, chunk=2)
    doc, table = run_eval(job, progress=False)
    local = in_process(tmp_path, "ik-fault-aware", "no_fault,permanent", 6, 17)
    assert doc["via"] == "ray" and doc["ray"]["nodes"] == 2 and doc["ray"]["workers"] == 2
    assert outcomes(doc) == outcomes(local), "every episode's outcome equals the in-process run's"
    strip = ("outcomes",)
    for a, b in zip(doc["scenarios"], local["scenarios"], strict=True):
        assert {k: v for k, v in a.items() if k not in strip} == {k: v for k, v in b.items() if k not in strip}
    assert set(doc) - {"ray", "via"} == set(local), "the same document schema as ftc eval --json (--graph has via too)"
    assert "| scenario (ik-fault-aware)" in table


def test_distributed_report_equals_ftc_report(cluster, tmp_path):
    from ftc_ray import ReportJob, run_report

    opts = {"controllers": "ik-fault-aware,ik-qp-fault-aware-oracle", "joints": "panda_joint3,panda_joint5",
            "models": "paper", "episodes": 2, "paper_episodes": 3, "seed": 11}
    md, csv, doc = run_report(ReportJob(**opts, chunk=2), progress=False, command="ray test", machine="this box")
    ftc = cargo_artifacts.executable("ftc-cli", "ftc")
    out = tmp_path / "local"
    args = [str(ftc), "report", "--out", str(out)]
    for k, v in opts.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    subprocess.run(args, check=True, capture_output=True, timeout=600)
    local = json.loads((tmp_path / "local.json").read_text())
    assert csv == (tmp_path / "local.csv").read_text(), "every (controller, cell) row as ftc report's, to the byte"
    for key in ("cells", "feasibility", "headline_feasibility", "yardstick", "rule", "models"):
        assert doc[key] == local[key], key
    assert doc["via"] == "ray" and doc["ray"]["nodes"] == 2 and doc["ray"]["chunks_retried"] == 0
    assert set(local) <= set(doc), "ftc report's JSON keys, and the Ray ones"
    # The Markdown differs only in its header (command, machine, timing) and the controllers' wall times.
    timing = re.compile(r"^(Command: .*|Machine: .*|\| `[^`]+` \| \d+ \| [\d.]+ \| [\d.]+ \||\| controller \| episodes \| .*)$")

    def tables(text: str) -> list[str]:
        return [line for line in text.splitlines() if not timing.match(line)]

    assert tables(md) == tables((tmp_path / "local.md").read_text())
    assert "over Ray, 2 workers on 2 nodes" in md and "episodes/s (over Ray)" in md


def test_a_bad_report_option_is_refused_before_any_actor_starts():
    from ftc_ray import ReportJob, run_report

    with pytest.raises(ValueError, match="invalid IK mode: nope"):
        run_report(ReportJob(controllers="ik,nope"), progress=False)
    with pytest.raises(ValueError, match="panda_joint9"):
        run_report(ReportJob(joints="panda_joint9"), progress=False)
    with pytest.raises(ValueError, match="fault model"):
        run_report(ReportJob(models="sticky"), progress=False)


def test_ray_rollouts_train_as_the_local_trainer_and_export_a_valid_policy(cluster, tmp_path):
    sys.path.insert(0, str(REPO / "training"))
    import ftc_env
    import onnxruntime as ort
    import ppo

    rows = {}
    for name, extra in (("local", []), ("ray1", ["--ray", cluster.address]),
                        ("ray2", ["--ray", cluster.address, "--ray-actors", "2"])):
        args = ppo.parse_args(["--smoke", "--exp-name", name, "--run-dir", str(tmp_path), *extra])
        rows[name] = ppo.train(args)
    for k in ("loss/policy", "loss/value", "reward/total", "loss/approx_kl"):
        assert rows["ray1"][k] == rows["local"][k], f"one Ray actor runs the local trainer's run: {k}"
    assert rows["ray2"]["global_step"] == rows["local"]["global_step"]
    policy = tmp_path / "ray2" / "policy.onnx"
    sess = ort.InferenceSession(str(policy), providers=["CPUExecutionProvider"])
    out = sess.run(None, {"obs": __import__("numpy").zeros((1, 23), "float32")})[0]
    assert out.shape == (1, 9)
    assert sess.get_modelmeta().custom_metadata_map["contract_version"] == ftc_env.CONTRACT_VERSION


def test_a_killed_node_loses_no_episode(cluster, tmp_path):
    from ftc_ray import EvalJob, run_eval

    def kill_after_two(done: int) -> None:
        if done == 2:  # mid-campaign: both workers busy, one on the node that dies
            cluster.kill_worker_node()

    job = EvalJob(controller="ik", scenarios="no_fault", episodes=16, seed=3, chunk=1)
    doc, _ = run_eval(job, progress=False, on_chunk=kill_after_two)
    local = in_process(tmp_path, "ik", "no_fault", 16, 3)
    assert outcomes(doc) == outcomes(local), "all 16 episodes, each as in-process"
    assert doc["ray"]["chunks_retried"] >= 1, "the killed node's chunk ran again elsewhere"


def test_a_bad_controller_or_scenario_is_refused_before_any_actor_starts():
    from ftc_ray import EvalJob, run_eval

    with pytest.raises(ValueError, match="invalid IK mode: nope"):
        run_eval(EvalJob(controller="nope"), progress=False)
    with pytest.raises(ValueError, match="no_such_scenario"):
        run_eval(EvalJob(scenarios="no_such_scenario"), progress=False)
