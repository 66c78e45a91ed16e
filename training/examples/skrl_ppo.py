"""skrl's PPO on the registered gymnasium env, with training/ppo.py's settings.

What a third-party user writes: nothing of the task here, only skrl's own
classes on `gym.make_vec("ftc/PandaDrawer-v0")`. The actor sees the 23
observations; the critic also reads the privileged fault features through the
env's `state()`/`state_space`, as skrl reads them. Truncated episodes (success,
time limit) are bootstrapped from their final observation (skrl's
`time_limit_bootstrap` with the env's NEXT_STEP autoreset).

    python training/examples/skrl_ppo.py --timesteps 600000 --seed 1
    python training/examples/skrl_ppo.py --smoke      # CI: a few thousand steps

Prints, and writes as JSON with --json, the training success, the mean
episode return and drawer travel over the last 256 ended episodes (ppo.py's
`window/*` columns).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import deque

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import ftc_gym
import gymnasium as gym
import numpy as np
import torch
from skrl.agents.torch.ppo import PPO, PPO_CFG
from skrl.envs.wrappers.torch import wrap_env
from skrl.memories.torch import RandomMemory
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
from skrl.resources.preprocessors.torch import RunningStandardScaler
from skrl.resources.schedulers.torch import KLAdaptiveLR
from skrl.trainers.torch import SequentialTrainer
from skrl.utils import set_seed
from torch import nn


def mlp(inp: int, hidden: list[int], out: int) -> nn.Sequential:
    layers, d = [], inp
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU()]
        d = h
    return nn.Sequential(*layers, nn.Linear(d, out))


class Policy(GaussianMixin, Model):
    """The actor: the observations only (the fault is hidden from it)."""

    def __init__(self, observation_space, action_space, device, hidden):
        Model.__init__(self, observation_space=observation_space, action_space=action_space, device=device)
        GaussianMixin.__init__(self, clip_actions=False, clip_log_std=True, min_log_std=-20, max_log_std=2)
        self.net = mlp(self.num_observations, hidden, self.num_actions)
        self.log_std = nn.Parameter(torch.zeros(self.num_actions))

    def compute(self, inputs, role=""):
        return self.net(inputs["observations"]), {"log_std": self.log_std}


class Value(DeterministicMixin, Model):
    """The critic: observations and the privileged fault state."""

    def __init__(self, observation_space, state_space, action_space, device, hidden):
        Model.__init__(self, observation_space=observation_space, state_space=state_space,
                       action_space=action_space, device=device)
        DeterministicMixin.__init__(self, clip_actions=False)
        self.net = mlp(self.num_observations + self.num_states, hidden, 1)

    def compute(self, inputs, role=""):
        return self.net(torch.cat([inputs["observations"], inputs["states"]], dim=-1)), {}


class EpisodeLog(gym.vector.VectorWrapper):
    """Keeps the ended episodes' success flags (the env's per-env info layout)."""

    def __init__(self, env, window: int):
        super().__init__(env)
        self.success: deque[bool] = deque(maxlen=window)
        self.strict: deque[bool] = deque(maxlen=window)
        self.returns: deque[float] = deque(maxlen=window)
        self.travel: deque[float] = deque(maxlen=window)
        self.episodes = 0

    def step(self, actions):
        obs, rew, term, trunc, info = self.env.step(actions)
        if "_success" in info:
            ended = info["_success"]
            self.success.extend(info["success"][ended].tolist())
            self.strict.extend(info["success_strict"][ended].tolist())
            self.returns.extend(info["return"][ended].tolist())
            self.travel.extend(info["drawer_travel_m"][ended].tolist())
            self.episodes += int(ended.sum())
        return obs, rew, term, trunc, info


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--timesteps", type=int, default=600_000, help="environment steps in all")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--num-envs", type=int, default=128)
    p.add_argument("--faults", default="paper", help="the env's fault mix (none | paper | all | a scenario)")
    p.add_argument("--reward", default="paper")
    p.add_argument("--hidden", default="512,256")
    p.add_argument("--torch-threads", type=int, default=2)
    p.add_argument("--json", default="", help="write the result here")
    p.add_argument("--smoke", action="store_true", help="16 envs, 4096 steps")
    a = p.parse_args(argv)
    if a.smoke:
        a.num_envs, a.timesteps, a.hidden = 16, 4096, "64,64"
    torch.set_num_threads(a.torch_threads)
    set_seed(a.seed)  # also skrl's env seed: the wrapper's first reset uses it
    hidden = [int(h) for h in a.hidden.split(",")]
    log = EpisodeLog(gym.make_vec(ftc_gym.ENV_ID, num_envs=a.num_envs, seed=a.seed, faults=a.faults,
                                  reward=a.reward), window=256)
    env = wrap_env(log, wrapper="gymnasium")
    device = env.device
    rollouts = 32 if not a.smoke else 16
    models = {
        "policy": Policy(env.observation_space, env.action_space, device, hidden),
        "value": Value(env.observation_space, env.state_space, env.action_space, device, hidden),
    }
    cfg = PPO_CFG(
        rollouts=rollouts,
        learning_epochs=5,
        mini_batches=max(1, rollouts * a.num_envs // 2048),
        discount_factor=0.99,
        gae_lambda=0.95,
        learning_rate=5e-4,
        learning_rate_scheduler=KLAdaptiveLR,
        learning_rate_scheduler_kwargs={"kl_threshold": 0.008, "min_lr": 1e-5, "max_lr": 1e-2},
        observation_preprocessor=RunningStandardScaler,
        observation_preprocessor_kwargs={"size": env.observation_space, "device": device},
        value_preprocessor=RunningStandardScaler,
        value_preprocessor_kwargs={"size": 1, "device": device},
        grad_norm_clip=1.0,
        ratio_clip=0.2,
        value_clip=0.0,
        entropy_loss_scale=0.0,
        value_loss_scale=2.0,
        time_limit_bootstrap=True,
    )
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    memory = RandomMemory(memory_size=rollouts, num_envs=a.num_envs, device=device)
    agent = PPO(models=models, memory=memory, observation_space=env.observation_space,
                state_space=env.state_space, action_space=env.action_space, device=device, cfg=cfg)
    trainer = SequentialTrainer(env=env, agents=agent,
                                cfg={"timesteps": a.timesteps // a.num_envs, "headless": True,
                                     "disable_progressbar": a.smoke, "close_environment_at_exit": False})
    t0 = time.perf_counter()
    trainer.train()
    wall = time.perf_counter() - t0
    out = {
        "library": "skrl", "seed": a.seed, "num_envs": a.num_envs, "env_steps": a.timesteps // a.num_envs * a.num_envs,
        "faults": a.faults, "episodes": log.episodes, "window": len(log.success),
        "window_success_rate": float(np.mean(log.success)) if log.success else float("nan"),
        "window_success_strict_rate": float(np.mean(log.strict)) if log.strict else float("nan"),
        "window_return": float(np.mean(log.returns)) if log.returns else float("nan"),
        "window_drawer_travel_m": float(np.mean(log.travel)) if log.travel else float("nan"),
        "wall_s": wall, "env_steps_per_s": a.timesteps / wall,
    }
    print(json.dumps(out))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    return out


if __name__ == "__main__":
    main()
