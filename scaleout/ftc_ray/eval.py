"""Distributed `ftc eval`: episodes split by seed range over Ray actors.

Each actor holds one `ftc_env.Evaluator` (ftc-core's evaluation through the
PyO3 binding): the controller is built, and a policy file loaded and checked,
once per actor. Episode `i` of every scenario is reset with
`derive_seed(seed, i)` whatever the number of workers, so the joined outcomes
are `ftc eval`'s, episode by episode, and the document has its schema
(`via: "ray"`).

A chunk whose actor dies (its node lost) is sent again to a live actor, and
a replacement actor is started where the cluster has room, so a killed node
loses no episode.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import ray


@dataclass
class EvalJob:
    """What `ftc eval` is asked (its options of the same names)."""

    controller: str = "ik"
    scenarios: str = "all"
    fault_joint: str | None = None
    fault_model: str | None = None
    episodes: int = 100
    seed: int = 0
    task: str | None = None
    chunk: int = 4
    """episodes per Ray task (per scenario)"""
    threads_per_worker: int = 1
    """cores each actor's Rust evaluation uses (its CPU request too)"""


@ray.remote(max_restarts=0)
class EvalWorker:
    """One Evaluator; runs episode ranges."""

    def __init__(self, job: EvalJob):
        # Before the first parallel call: the Rust evaluation's thread pool is sized from this.
        os.environ["RAYON_NUM_THREADS"] = str(job.threads_per_worker)
        import ftc_env

        self.evaluator = ftc_env.Evaluator(job.controller, job.scenarios, job.fault_joint, job.fault_model,
                                           job.task)

    def run(self, seed: int, start: int, count: int) -> tuple[int, str]:
        return start, self.evaluator.run(seed, start, count)


def _absolute(path: str | None) -> str | None:
    """Workers may run elsewhere: files by absolute path (names like `permanent` stay names)."""
    if path and (path.endswith((".onnx", ".yaml", ".yml")) and os.path.exists(path)):
        return os.path.abspath(path)
    return path


def run_eval(job: EvalJob, workers: int | None = None, progress: bool = True,
             on_chunk=None) -> tuple[dict, str]:
    """Runs `job` on the connected Ray cluster; returns `ftc eval --json`'s document (a dict) and its
    Markdown table. `on_chunk(chunks_done)` is called after each finished chunk."""
    job.controller = _absolute(job.controller)
    job.scenarios = ",".join(_absolute(s.strip()) for s in job.scenarios.split(","))
    job.task = _absolute(job.task)
    import ftc_env

    # Here first: a bad controller, scenario or fault is a ValueError with its message, before any actor
    # starts; the driver needs it anyway for the document.
    local = ftc_env.Evaluator(job.controller, job.scenarios, job.fault_joint, job.fault_model, job.task)
    names = local.scenarios
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)) // job.threads_per_worker)
    opts = {"num_cpus": job.threads_per_worker, "scheduling_strategy": "SPREAD"}
    actors = [EvalWorker.options(**opts).remote(job) for _ in range(workers)]
    chunks = [(s, min(job.chunk, job.episodes - s)) for s in range(0, job.episodes, job.chunk)]
    todo = list(reversed(chunks))
    running: dict = {}
    done: dict[int, list] = {}
    retried = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=job.episodes * len(names), unit="episode", dynamic_ncols=True, smoothing=0.05)
    t0 = time.perf_counter()
    idle = list(actors)
    while todo or running:
        while todo and idle:
            a = idle.pop()
            start, count = todo.pop()
            running[a.run.remote(job.seed, start, count)] = (a, (start, count))
        ready, _ = ray.wait(list(running), num_returns=1)
        ref = ready[0]
        actor, chunk = running.pop(ref)
        try:
            start, out = ray.get(ref)
        except (ray.exceptions.RayActorError, ray.exceptions.ActorDiedError,
                ray.exceptions.NodeDiedError, ray.exceptions.WorkerCrashedError):
            retried += 1
            todo.append(chunk)  # its episodes again, on another actor
            actors.remove(actor)
            if not actors and not idle:
                # Every actor gone: start one where the cluster has room now.
                actors.append(EvalWorker.options(**opts).remote(job))
                idle.append(actors[-1])
            continue
        done[start] = json.loads(out)
        idle.append(actor)
        if bar is not None:
            bar.update(chunk[1] * len(names))
            bar.set_postfix(workers=len(actors), retried=retried)
        if on_chunk is not None:
            on_chunk(len(done))
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    per = [[o for s in sorted(done) for o in done[s][k]] for k in range(len(names))]
    joined = json.dumps(per)
    doc = json.loads(local.document(joined, job.seed, wall, "ray"))
    doc["ray"] = {"workers": workers, "threads_per_worker": job.threads_per_worker, "chunk": job.chunk,
                  "chunks_retried": retried, "nodes": len([n for n in ray.nodes() if n.get("Alive")])}
    for a in actors:
        ray.kill(a)
    return doc, local.markdown(joined)
