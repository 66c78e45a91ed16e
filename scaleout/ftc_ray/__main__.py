"""`python -m ftc_ray eval ...`: `ftc eval` over a Ray cluster (same options, same JSON schema)."""

from __future__ import annotations

import argparse
import json
import sys
import time

import ray

from ftc_ray.eval import EvalJob, run_eval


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
    e.add_argument("--chunk", type=int, default=4, help="episodes per Ray task")
    e.add_argument("--workers", type=int, default=None, help="actors (default: the cluster's CPUs)")
    e.add_argument("--threads-per-worker", type=int, default=1)
    e.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    if a.episodes < 1 or a.chunk < 1:
        p.error("--episodes and --chunk must be ≥ 1")
    ray.init(address=None if a.address == "local" else a.address, log_to_driver=False,
             include_dashboard=False if a.address == "local" else None)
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


if __name__ == "__main__":
    sys.exit(main())
