# Progress of a training run, published once per iteration.

# PPO iteration (update) number, from 0.
uint32 iteration
# Environment steps collected so far, over all environments.
uint64 env_steps
# Mean undiscounted episode return of episodes finished in this iteration.
float64 mean_return
# Fraction of episodes finished in this iteration that succeeded, in [0, 1].
float64 success_rate
# Wall-clock time since training began, in s.
float64 wall_time_s
