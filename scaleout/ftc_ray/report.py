"""Distributed `ftc report`: the fault matrix's episodes over Ray actors, the report built as ftc-core builds it.

Each actor holds one `ftc_env.ReportPlan` (the matrix of `ftc report`'s options, from ftc-core) and builds a
controller, or loads and checks a policy file, the first time it runs one of its chunks. A chunk is a range
of one cell's episodes for one controller; episode `i` of a cell is reset with `derive_seed(seed, i)` however
the chunks fall, so the joined outcomes are `ftc report`'s, episode by episode. The driver joins them into
the report with ftc-core's code (`ReportPlan.report`: the feasibility ceiling, the rows, the comparisons with
the yardstick, the Markdown, CSV and JSON), so the tables are `ftc report`'s; only the header's timing line
and the JSON's `via`, `ray` and timing fields say where it ran.
"""

from __future__ import annotations

import json
import os
import time
from collections import defaultdict
from dataclasses import dataclass

import ray

from ftc_ray.chunks import run_chunks
from ftc_ray.eval import absolute, live_nodes

# `ftc report --controllers`'s default.
DEFAULT_CONTROLLERS = ("policies/default.onnx,ik,ik-closed-loop,ik-fault-aware,ik-fault-aware-oracle,ik-qp,"
                       "ik-qp-fault-aware,ik-qp-fault-aware-oracle")


@dataclass
class ReportJob:
    """What `ftc report` is asked (its options of the same names)."""

    controllers: str = DEFAULT_CONTROLLERS
    joints: str = "all"
    models: str = "paper,locked,limp,weak"
    episodes: int = 20
    paper_episodes: int | None = None
    seed: int = 0
    task: str | None = None
    chunk: int = 4
    """episodes per Ray task (of one cell, for one controller)"""
    threads_per_worker: int = 1
    """cores each actor's Rust evaluation uses (its CPU request too)"""

    def plan(self, check_controllers: bool):
        import ftc_env

        return ftc_env.ReportPlan(self.controllers, self.joints, self.models, self.episodes, self.paper_episodes,
                                  self.seed, self.task, check_controllers)


@ray.remote(max_restarts=0)
class ReportWorker:
    """One ReportPlan; runs ranges of a cell's episodes."""

    def __init__(self, job: ReportJob):
        # Before the first parallel call: the Rust evaluation's thread pool is sized from this.
        os.environ["RAYON_NUM_THREADS"] = str(job.threads_per_worker)
        self.plan = job.plan(check_controllers=False)

    def run(self, controller: int, cell: int, start: int, count: int) -> tuple[str, float]:
        t0 = time.perf_counter()
        out = self.plan.run(controller, cell, start, count)
        return out, time.perf_counter() - t0


def run_report(job: ReportJob, workers: int | None = None, progress: bool = True, command: str = "",
               machine: str = "not stated") -> tuple[str, str, dict]:
    """Runs `job` on the connected Ray cluster; returns `ftc report`'s Markdown, CSV and JSON (a dict)."""
    job.controllers = ",".join(absolute(c.strip()) for c in job.controllers.split(","))
    job.task = absolute(job.task)
    # Here first: a bad controller, joint, model or task file is a ValueError with ftc report's message,
    # before any actor starts; the driver needs the plan anyway for the report.
    local = job.plan(check_controllers=True)
    names, counts = local.controllers, local.cell_episodes
    if workers is None:
        workers = max(1, int(ray.cluster_resources().get("CPU", 1)) // job.threads_per_worker)
    chunks = [(c, k, s, min(job.chunk, n - s)) for c in range(len(names)) for k, n in enumerate(counts)
              for s in range(0, n, job.chunk)]
    done: dict[tuple[int, int], dict[int, list]] = defaultdict(dict)
    busy_s = [0.0] * len(names)
    total = len(names) * sum(counts)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="episode", dynamic_ncols=True, smoothing=0.05)

    def finished(chunk: tuple, out: tuple[str, float], live: int, retried: int) -> None:
        c, k, start, count = chunk
        outcomes, seconds = out
        done[(c, k)][start] = json.loads(outcomes)
        busy_s[c] += seconds
        if bar is not None:
            bar.update(count)
            bar.set_postfix(workers=live, retried=retried)

    opts = {"num_cpus": job.threads_per_worker, "scheduling_strategy": "SPREAD"}
    t0 = time.perf_counter()
    retried = run_chunks(lambda: ReportWorker.options(**opts).remote(job),
                         lambda actor, chunk: actor.run.remote(*chunk), chunks, workers, finished)
    wall = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    joined = [[[o for s in sorted(done[(c, k)]) for o in done[(c, k)][s]] for k in range(len(counts))]
              for c in range(len(names))]
    nodes = live_nodes()
    preamble = (f"Command: `{command}`\n\nMachine: {machine}. Wall clock {wall:.0f} s for {total} episodes "
                f"({total / wall:.1f} episodes/s over Ray, {workers} workers on {nodes} node{'' if nodes == 1 else 's'}).\n")
    # A controller's wall time: its chunks' time on the actors, shared by the workers.
    md, csv, doc = local.report(json.dumps(joined), [s / workers for s in busy_s], preamble)
    doc = json.loads(doc)
    doc.update({"command": command, "machine": machine, "wall_s": wall, "complete": True, "via": "ray",
                "ray": {"workers": workers, "threads_per_worker": job.threads_per_worker, "chunk": job.chunk,
                        "chunks_retried": retried, "nodes": nodes}})
    return md, csv, doc
