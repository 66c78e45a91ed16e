"""ftc on a Ray cluster: `ftc eval` split over workers, and the trainer's rollouts on Ray actors.

    ray start --head --num-cpus 2                       # a laptop is a cluster of one
    python -m ftc_ray eval --address auto --controller ik-fault-aware --scenarios paper --episodes 100
    python -m ftc_ray report --address auto --episodes 10 --out results/report_ray

The environment and the evaluation are ftc-core's, through the `ftc_env` binding: nothing of the task is
written here.
"""

from ftc_ray.eval import EvalJob, run_eval
from ftc_ray.report import ReportJob, run_report

__all__ = ["EvalJob", "ReportJob", "run_eval", "run_report"]
