"""Distributed `ftc eval`: episodes split by seed range over Ray actors.

Each actor holds one `ftc_env.Evaluator` (ftc-core's evaluation through the
PyO3 binding): the controller is built, and a policy file loaded and checked,
once per actor. Episode `i` of every scenario is reset with
`derive_seed(seed, i)` whatever the number of workers, so the joined outcomes
are `ftc eval`'s, episode by episode, and the document has its schema
(`via: "ray"`).

A chunk whose actor dies (its node lost) is sent again to a live actor
(`ftc_ray.chunks`), so a killed node loses no episode.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

import ray

from ftc_ray.chunks import run_chunks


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


def live_nodes() -> int:
    """The cluster's live nodes."""
    return len([n for n in ray.nodes() if n.get("Alive")])


def absolute(path: str | None) -> str | None:
    """Workers may run elsewhere: files by absolute path (names like `permanent` stay names)."""
    if path and (path.endswith((".onnx", ".yaml", ".yml")) and os.path.exists(path)):
        return os.path.abspath(path)
    return path


def run_eval(job: EvalJob, workers: int | None = None, progress: bool = True,
             on_chunk=None) -> tuple[dict, str]:
    """Runs `job` on the connected Ray cluster; returns `ftc eval --json`'s document (a dict) and its
    Markdown table. `on_chunk(chunks_done)` is called after each finished chunk."""
    job.controller = absolute(job.controller)
    job.scenarios = ",".join(absolute(s.strip()) for s in job.scenarios.split(","))
    job.task = absolute(job.task)
    import ftc_env

    # Here first: a bad controller, scenario or fault is a ValueError with its message, before any actor
    # starts; the driver needs it anyway for the document.
    local = ftc_env.Evaluator(job.controller, job.scenarios, job.fault_joint, job.fault_model, job.task)
    names = local.scenarios
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)) // job.threads_per_worker)
    opts = {"num_cpus": job.threads_per_worker, "scheduling_strategy": "SPREAD"}
    chunks = [(s, min(job.chunk, job.episodes - s)) for s in range(0, job.episodes, job.chunk)]
    done: dict[int, list] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=job.episodes * len(names), unit="episode", dynamic_ncols=True, smoothing=0.05)

    def finished(chunk: tuple, out: tuple[int, str], live: int, retried: int) -> None:
        start, outcomes = out
        done[start] = json.loads(outcomes)
        if bar is not None:
            bar.update(chunk[1] * len(names))
            bar.set_postfix(workers=live, retried=retried)
        if on_chunk is not None:
            on_chunk(len(done))

    t0 = time.perf_counter()
    retried = run_chunks(lambda: EvalWorker.options(**opts).remote(job),
                         lambda actor, chunk: actor.run.remote(job.seed, *chunk), chunks, workers, finished)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    per = [[o for s in sorted(done) for o in done[s][k]] for k in range(len(names))]
    joined = json.dumps(per)
    doc = json.loads(local.document(joined, job.seed, wall, "ray"))
    doc["ray"] = {"workers": workers, "threads_per_worker": job.threads_per_worker, "chunk": job.chunk,
                  "chunks_retried": retried, "nodes": live_nodes()}
    return doc, local.markdown(joined)
