"""ftc on a Ray cluster: `ftc eval` split over workers, and the trainer's rollouts on Ray actors.

    ray start --head --num-cpus 2                       # a laptop is a cluster of one
    python -m ftc_ray eval --address auto --controller ik-fault-aware --scenarios paper --episodes 100

The environment and the evaluation are ftc-core's, through the `ftc_env` binding: nothing of the task is
written here.
"""

from ftc_ray.eval import EvalJob, run_eval

__all__ = ["EvalJob", "run_eval"]
