"""Gymnasium 1.x classes over `ftc_env.VecEnv` (ftc-core's batched drawer task).

No task logic here: observations, rewards, resets, faults and the episode rule
all come from the Rust core; this module lays them out as gymnasium defines.

**Episode rule** (stated once, in `ftc_env.VecEnv.step`):

- ``terminated``: the value after is truly zero: a reflex of the simulated
  Franka (the arm stopped) or a non-finite physics state;
- ``truncated``: success (the drawer opened past the threshold) or the time
  limit. A success is not a true terminal: bootstrap from the final
  observation there, or the agent learns to hover and farm the opening reward.

**Info layout** (gymnasium's per-env arrays, each key ``k`` with its mask ``_k``):

- every step: ``reward_terms`` (a dict of the reward's terms, float32 [n]) and
  ``action_clipped`` (some action value was beyond ±1 and was clipped, as the
  task's action mapping does);
- where an episode ended (mask: that env ended): ``success``,
  ``success_strict`` (opened by a true grasp with no reflex), ``opened_by_grasp``
  (≥ 90 % of the drawer's travel with both pads on the bar), ``reflex`` (its
  name, ``""`` for none), ``completion_time_s``, ``drawer_travel_m``,
  ``grasp_travel_fraction``, ``peak_ee_speed``, ``peak_joint_speed_ratio``,
  ``return`` and ``steps``. With ``AutoresetMode.NEXT_STEP`` (the default)
  they are in the ending step's info; with ``SAME_STEP`` they are in
  ``info["final_info"]``, and the ended episode's last observation in
  ``info["final_obs"]`` (object array), both with their masks.

**Privileged critic state**: ``state()`` gives the fault features the actor
never sees (one-hot faulted arm joint and a fault-active flag), float32
[n, 8]; ``state_space`` is one environment's (as skrl reads it).

**Seeds**: ``reset(seed=s)`` starts environment i's k-th episode from
``(s, i, k)``, as the Rust batch does; ``reset(seed=None)`` moves on to fresh
episodes, drawn deterministically from the last seed. ``reset(options=...)``
sets the fault mix: ``{"faults": "permanent", "fault_joint": "panda_joint5",
"fault_model": "locked"}`` (``ftc eval``'s vocabulary).

    envs = PandaDrawerVectorEnv(num_envs=64, faults="paper")
    obs, info = envs.reset(seed=1)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
"""

from __future__ import annotations

from typing import Any, ClassVar

import ftc_env
import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

ENV_ID = "ftc/PandaDrawer-v0"

# The keys of an ended episode's statistics (ftc_env.VecEnv.take_finished), in info.
EPISODE_KEYS = (
    "success",
    "success_strict",
    "opened_by_grasp",
    "reflex",
    "completion_time_s",
    "drawer_travel_m",
    "grasp_travel_fraction",
    "peak_ee_speed",
    "peak_joint_speed_ratio",
    "return",
    "steps",
)
FAULT_OPTIONS = ("faults", "fault_joint", "fault_model")
RENDER_ERROR = ("the ftc drawer env does not render frames: watch the robot with `ftc demo`, or record a "
                "run with `ftc episode --trace` or the node graph's bag recorder")


def _autoreset_name(mode: AutoresetMode) -> str:
    if mode == AutoresetMode.NEXT_STEP:
        return "next_step"
    if mode == AutoresetMode.SAME_STEP:
        return "same_step"
    raise ValueError(f"autoreset_mode must be AutoresetMode.NEXT_STEP or SAME_STEP, got {mode!r}")


def _fresh_seed(seed: int, resets: int) -> int:
    """The episode seed of the `resets`-th unseeded reset after a reset with `seed`."""
    return int(np.random.SeedSequence([seed, resets]).generate_state(1, np.uint64)[0])


def _check_fault_options(options: dict[str, Any] | None) -> dict[str, Any]:
    if not options:
        return {}
    unknown = set(options) - set(FAULT_OPTIONS)
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}: known are {list(FAULT_OPTIONS)}")
    if "faults" not in options and ("fault_joint" in options or "fault_model" in options):
        raise ValueError('fault_joint and fault_model move a scenario\'s faults: give "faults" too')
    return options


class PandaDrawerVectorEnv(VectorEnv):
    """`num_envs` drawer environments stepped together in Rust, with the project's episode rule."""

    metadata: ClassVar[dict] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        seed: int = 0,
        faults: str = "paper",
        reward: str = "paper",
        task: str | None = None,
        fault_joint: str | None = None,
        fault_model: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        action_interface: str = "increment",
        history_frames: int = 0,
    ):
        # Accepted and kept (Stable-Baselines3's make_vec_env asks for "rgb_array" by default); render()
        # says there is nothing to render.
        self.render_mode = render_mode
        mode = AutoresetMode(autoreset_mode)
        self.env = ftc_env.VecEnv(num_envs, seed=seed, faults=faults, reward=reward, task=task,
                                  autoreset=_autoreset_name(mode), fault_joint=fault_joint,
                                  fault_model=fault_model, action_interface=action_interface,
                                  history_frames=history_frames)
        # How actions become joint targets: `increment` or `residual:<ik mode>:<arm rad>:<finger m>`.
        self.action_interface = self.env.action_interface
        # The policy's memory: 0, the 23 observation values; k, the last k frames of observation and
        # previous action (32 values each), newest first.
        self.history_frames = self.env.history_frames
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.task_info = self.env.info()
        self.num_envs = num_envs
        clip = float(self.task_info["obs_clip"])
        self.action_clip = float(self.task_info["action_clip"])
        self.single_observation_space = gym.spaces.Box(-clip, clip, (self.task_info["obs_dim"],), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.task_info["action_dim"],), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.single_state_space = gym.spaces.Box(0.0, 1.0, (self.task_info["privileged_dim"],), np.float32)
        self.state_space = self.single_state_space
        self.term_names = list(self.task_info["reward_terms"])
        self._seed, self._resets = int(seed), 0
        self._all = np.ones(num_envs, dtype=bool)
        self._state = self.env.privileged()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Resets every environment (see the module docs for seeds and options); info is empty."""
        opts = _check_fault_options(options)
        if opts:
            self.env.set_faults(opts["faults"], opts.get("fault_joint"), opts.get("fault_model"))
        if seed is not None:
            self._seed, self._resets = int(seed), 0
            episode_seed = self._seed
        else:
            self._resets += 1
            episode_seed = _fresh_seed(self._seed, self._resets)
        obs = self.env.reset(episode_seed)
        self._state = self.env.privileged()
        return obs, {}

    def state(self) -> np.ndarray:
        """The privileged critic state now: float32 [num_envs, 8] (after the last step and any reset)."""
        return self._state

    def step(self, actions):
        a = np.asarray(actions)
        if a.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, got {a.shape}")
        if not np.issubdtype(a.dtype, np.number):
            raise ValueError(f"actions must be numbers, got dtype {a.dtype}")
        a = np.ascontiguousarray(a, dtype=np.float32)
        obs, rew, terminated, truncated, _success, final_obs, priv, terms, _reset = self.env.step(a)
        self._state = priv
        ended = terminated | truncated
        info: dict[str, Any] = {
            "reward_terms": {name: terms[:, k] for k, name in enumerate(self.term_names)},
            "_reward_terms": self._all,
            "action_clipped": np.any(np.abs(a) > self.action_clip, axis=1),
            "_action_clipped": self._all,
        }
        for name in self.term_names:
            info["reward_terms"]["_" + name] = self._all
        episode = self._episode_info(ended) if ended.any() else {}
        if self.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP and ended.any():
            fo = np.full(self.num_envs, None, dtype=object)
            for i in np.nonzero(ended)[0]:
                fo[i] = final_obs[i]
            info["final_obs"], info["_final_obs"] = fo, ended
            info["final_info"], info["_final_info"] = episode, ended
        else:
            info.update(episode)
        return obs, rew, terminated, truncated, info

    def _episode_info(self, ended: np.ndarray) -> dict[str, Any]:
        """The ended episodes' statistics in per-env layout, masked by `ended`."""
        f = self.env.take_finished()
        idx = f["env"]
        out: dict[str, Any] = {}
        for key in EPISODE_KEYS:
            col = np.asarray(f[key])
            if key == "reflex":
                arr = np.full(self.num_envs, "", dtype=object)
            else:
                arr = np.zeros(self.num_envs, dtype=col.dtype)
            arr[idx] = col
            out[key], out["_" + key] = arr, ended.copy()
        return out

    def render(self):
        raise NotImplementedError(RENDER_ERROR)

    def close_extras(self, **kwargs):
        self.env = None


class PandaDrawerEnv(gym.Env):
    """One drawer environment (a batch of one in Rust), for `check_env`, `gym.make` and single-env libraries.

    Same episode rule, seeds and options as `PandaDrawerVectorEnv`; info holds
    the same keys unbatched (the episode's statistics in the step that ends it).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, *, faults: str = "paper", reward: str = "paper", task: str | None = None,
                 fault_joint: str | None = None, fault_model: str | None = None, render_mode: str | None = None,
                 action_interface: str = "increment", history_frames: int = 0):
        self._vec = PandaDrawerVectorEnv(1, faults=faults, reward=reward, task=task, fault_joint=fault_joint,
                                         fault_model=fault_model, render_mode=render_mode,
                                         action_interface=action_interface, history_frames=history_frames)
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space
        self.state_space = self._vec.single_state_space
        self.task_info = self._vec.task_info
        self.render_mode = render_mode
        self._ended = True

    def render(self):
        raise NotImplementedError(RENDER_ERROR)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # Each episode's seed comes from np_random: reset(seed=s) repeats, reset() moves on.
        obs, _ = self._vec.reset(seed=int(self.np_random.integers(2**63)), options=options)
        self._ended = False
        return obs[0], {}

    def state(self) -> np.ndarray:
        """The privileged critic state now: float32 [8]."""
        return self._vec.state()[0]

    def step(self, action):
        if self._ended:
            raise RuntimeError("step() after the episode ended: call reset() first")
        a = np.asarray(action)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        obs, rew, terminated, truncated, info = self._vec.step(a[None])
        self._ended = bool(terminated[0] or truncated[0])
        one = {k: (v[0] if not isinstance(v, dict) else {t: x[0] for t, x in v.items() if not t.startswith("_")})
               for k, v in info.items() if not k.startswith("_")}
        return obs[0], float(rew[0]), bool(terminated[0]), bool(truncated[0]), one
