"""A thin `gymnasium.vector.VectorEnv` over `ftc_env.VecEnv` (ftc-core's batched drawer task).

No task logic here: observations, rewards, resets and faults all come from the
Rust core. Episodes reset in the same step they end (`AutoresetMode.SAME_STEP`);
the last observation of an ended episode is in ``infos["final_obs"]``.

    env = FtcVectorEnv(num_envs=64, faults="paper", reward="paper")
    obs, info = env.reset(seed=1)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
"""

from __future__ import annotations

from typing import Any, ClassVar

import ftc_env
import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space


class FtcVectorEnv(VectorEnv):
    """`num_envs` drawer environments; `terminated` = success, `truncated` = time-out or physics failure."""

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int, seed: int = 0, faults: str = "paper", reward: str = "paper"):
        self.env = ftc_env.VecEnv(num_envs, seed=seed, faults=faults, reward=reward)
        self.info_ = self.env.info()
        self.num_envs = num_envs
        clip = float(self.info_["obs_clip"])
        self.single_observation_space = gym.spaces.Box(-clip, clip, (self.info_["obs_dim"],), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.info_["action_dim"],), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seed = seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._seed = int(seed)
        obs = self.env.reset(self._seed)
        return obs, {"privileged": self.env.privileged()}

    def step(self, actions):
        actions = np.ascontiguousarray(actions, dtype=np.float32)
        obs, rew, success, timeout, failed, final_obs, priv, terms = self.env.step(actions)
        infos = {
            "final_obs": final_obs,
            "privileged": priv,
            "reward_terms": terms,
            "failed": failed,
            "episode": self.env.take_finished(),
        }
        return obs, rew, success, timeout | failed, infos
