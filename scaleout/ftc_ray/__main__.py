"""`python -m ftc_ray eval|report ...`: `ftc eval` and `ftc report` over a Ray cluster (same options, same
outputs)."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import ray

from ftc_ray.eval import EvalJob, run_eval
from ftc_ray.report import DEFAULT_CONTROLLERS, ReportJob, run_report


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ftc_ray", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("eval", help="ftc eval, episodes split by seed range over Ray workers")
    e.add_argument("--address", default="auto", help="Ray cluster address (auto: the running local one; "
                   "local: start one in this process)")
    e.add_argument("--controller", default="ik", help="an IK mode or a policy file (*.onnx)")
    e.add_argument("--scenarios", default="all", help="all | paper | a comma-separated list of names/files")
    e.add_argument("--fault-joint", default=None, help="move the faults to this joint, a list, or all")
    e.add_argument("--fault-model", default=None, help="paper | locked | limp | weak | weak:S | stuck_at:V")
    e.add_argument("--episodes", type=int, default=100, help="episodes per scenario")
    e.add_argument("--seed", type=int, default=0, help="base seed (episode i: derive_seed(seed, i))")
    e.add_argument("--task", default=None, help="task file (default: the shipped assets/task.yaml)")
    e.add_argument("--json", default=None, help="write ftc eval's JSON document here")
    e.add_argument("--md", default=None, help="write the Markdown table here")
    r = sub.add_parser("report", help="ftc report, each cell's episodes split by seed range over Ray workers")
    r.add_argument("--controllers", default=DEFAULT_CONTROLLERS, help="comma-separated IK modes and policy files")
    r.add_argument("--joints", default="all", help="all (the seven arm joints) or a comma-separated list")
    r.add_argument("--models", default="paper,locked,limp,weak",
                   help="comma-separated fault models: paper | locked | limp | weak | weak:S | stuck_at:V")
    r.add_argument("--episodes", type=int, default=20, help="episodes per cell")
    r.add_argument("--paper-episodes", type=int, default=None,
                   help="episodes per headline cell (default: --episodes)")
    r.add_argument("--seed", type=int, default=0, help="base seed (episode i: derive_seed(seed, i))")
    r.add_argument("--task", default=None, help="task file (default: the shipped assets/task.yaml)")
    r.add_argument("--out", default="results/report", help="output path without extension (.md, .csv, .json)")
    r.add_argument("--machine", default="not stated", help="the machine, in words, for the report's header")
    for q in (e, r):
        if q is r:
            q.add_argument("--address", default="auto", help="Ray cluster address (auto | local | HOST:PORT)")
        q.add_argument("--chunk", type=int, default=4, help="episodes per Ray task")
        q.add_argument("--workers", type=int, default=None, help="actors (default: the cluster's CPUs)")
        q.add_argument("--threads-per-worker", type=int, default=1)
        q.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.chunk < 1 or (a.command == "report" and a.paper_episodes is not None and a.paper_episodes < 1):
        p.error("--episodes, --paper-episodes and --chunk must be ≥ 1")
    ray.init(address=None if a.address == "local" else a.address, log_to_driver=False,
             include_dashboard=False if a.address == "local" else None)
    if a.command == "report":
        return report(a, argv)
    job = EvalJob(controller=a.controller, scenarios=a.scenarios, fault_joint=a.fault_joint,
                  fault_model=a.fault_model, episodes=a.episodes, seed=a.seed, task=a.task, chunk=a.chunk,
                  threads_per_worker=a.threads_per_worker)
    t0 = time.perf_counter()
    try:
        doc, table = run_eval(job, workers=a.workers, progress=not a.no_progress)
    except ValueError as e:  # a bad controller, scenario, fault or task file: ftc eval's message
        print(f"python -m ftc_ray eval: {e}", file=sys.stderr)
        return 2
    print(table, end="")
    n = a.episodes * len(doc["scenarios"])
    r = doc["ray"]
    print(f"{n} episodes in {doc['wall_s']:.1f} s ({doc['episodes_per_s']:.1f} episodes/s, ray: {r['workers']} "
          f"workers on {r['nodes']} nodes, {r['chunks_retried']} chunks retried; {time.perf_counter() - t0:.1f} s "
          "with start-up)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(doc, f, indent=2)
    if a.md:
        with open(a.md, "w") as f:
            f.write(table)
    return 0


def report(a: argparse.Namespace, argv) -> int:
    job = ReportJob(controllers=a.controllers, joints=a.joints, models=a.models, episodes=a.episodes,
                    paper_episodes=a.paper_episodes, seed=a.seed, task=a.task, chunk=a.chunk,
                    threads_per_worker=a.threads_per_worker)
    command = shlex.join(["python", "-m", "ftc_ray", *(sys.argv[1:] if argv is None else argv)])
    try:
        md, csv, doc = run_report(job, workers=a.workers, progress=not a.no_progress, command=command,
                                  machine=a.machine)
    except ValueError as e:  # a bad controller, joint, model or task file: ftc report's message
        print(f"python -m ftc_ray report: {e}", file=sys.stderr)
        return 2
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{out}.md").write_text(md)
    Path(f"{out}.csv").write_text(csv)
    Path(f"{out}.json").write_text(json.dumps(doc, indent=2))
    print(md, end="")
    print(f"wrote {out}.{{md,csv,json}}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
