"""The gymnasium environments (ftc_gym): registration, check_env, the standard vector wrappers, the
episode rule, the info layout, seeds and options, the privileged state, bad input, and smoke runs of
third-party trainers (skrl, Stable-Baselines3) on the registered id."""

from __future__ import annotations

import warnings
from pathlib import Path

import ftc_gym
import gymnasium as gym
import numpy as np
import pytest
from ftc_gym import ENV_ID, PandaDrawerEnv, PandaDrawerVectorEnv
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import vector as vw

REPO = Path(__file__).resolve().parents[2]
STEPS = 500  # assets/task.yaml timing.episode_steps


def mixed_actions(rng, n: int, hold: int) -> np.ndarray:
    """Envs [0, hold) hold still (they time out); the others thrash (they end in reflexes)."""
    a = rng.uniform(-1, 1, (n, 9)).astype(np.float32)
    a[:hold] = 0.0
    return a


def test_single_env_passes_check_env():
    env = gym.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a checker warning is a failure here
        check_env(env.unwrapped)
    assert isinstance(env.unwrapped, PandaDrawerEnv)


def test_module_form_and_make_vec_build_the_registered_classes():
    env = gym.make("ftc_gym:" + ENV_ID, faults="none")
    assert isinstance(env.unwrapped, PandaDrawerEnv)
    envs = gym.make_vec(ENV_ID, num_envs=3, faults="all", seed=4)
    assert isinstance(envs, PandaDrawerVectorEnv) and envs.num_envs == 3
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (3, 23) and envs.action_space.shape == (3, 9)
    assert ftc_gym.ENV_ID in gym.registry


def test_standard_vector_wrappers_run_and_count_whole_episodes():
    base = PandaDrawerVectorEnv(4, faults="all")
    env = vw.RecordEpisodeStatistics(base)
    env = vw.NormalizeObservation(env)
    env = vw.DtypeObservation(env, np.float64)
    env = vw.FlattenObservation(env)
    env = vw.ClipAction(env)
    env = vw.NormalizeReward(env)
    obs, _ = env.reset(seed=2)
    assert obs.dtype == np.float64 and obs.shape == (4, 23)
    rng = np.random.default_rng(0)
    lengths = []
    for _ in range(STEPS + 2):
        obs, _, term, trunc, info = env.step(mixed_actions(rng, 4, hold=1) * 1.5)
        if "episode" in info:
            ended = info["_episode"]
            assert (ended == (term | trunc)).all()
            np.testing.assert_array_equal(info["episode"]["l"][ended], info["steps"][ended])
            lengths += info["steps"][ended].tolist()
    assert STEPS in lengths, "the holding env timed out after a whole episode"
    assert any(n < STEPS for n in lengths), "a thrashing env ended early"


def test_only_a_reflex_or_physics_failure_is_terminated():
    env = PandaDrawerVectorEnv(4, faults="paper")
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    seen = {"terminated": 0, "time_limit": 0}
    for _ in range(STEPS + 1):
        _, _, term, trunc, info = env.step(mixed_actions(rng, 4, hold=2))
        if "_success" not in info:
            continue
        ended = info["_success"]
        assert (ended == (term | trunc)).all(), "episode statistics come exactly with the ending step"
        for i in np.nonzero(ended)[0]:
            reflex = info["reflex"][i]
            if term[i]:
                seen["terminated"] += 1
                assert reflex != "" and not info["success"][i], "terminated means the arm stopped"
            else:
                assert trunc[i] and reflex == ""
                assert info["success"][i] or info["steps"][i] == STEPS, "truncated: success or the time limit"
                seen["time_limit"] += int(info["steps"][i] == STEPS)
            assert not (info["success_strict"][i] and not info["success"][i])
    assert seen["terminated"] > 0 and seen["time_limit"] >= 2


def test_next_step_reset_step_ignores_the_action_and_ends_nothing():
    env = PandaDrawerVectorEnv(2, faults="none")
    env.reset(seed=9)
    rng = np.random.default_rng(2)
    for _ in range(STEPS):
        _, _, term, trunc, _ = env.step(mixed_actions(rng, 2, hold=0))
        if (term | trunc).any():
            break
    ended = term | trunc
    assert ended.any()
    _, rew, term2, trunc2, _ = env.step(mixed_actions(rng, 2, hold=0))
    assert (rew[ended] == 0).all() and not (term2[ended] | trunc2[ended]).any()


def test_same_step_gives_final_obs_and_final_info_and_the_same_episodes():
    same = PandaDrawerVectorEnv(3, faults="all", autoreset_mode=AutoresetMode.SAME_STEP)
    nxt = PandaDrawerVectorEnv(3, faults="all")
    same.reset(seed=3)
    nxt.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(STEPS):
        a = mixed_actions(rng, 3, hold=0)
        o1, _, t1, u1, i1 = same.step(a)
        o2, _, t2, u2, i2 = nxt.step(a)
        np.testing.assert_array_equal(t1, t2)
        np.testing.assert_array_equal(u1, u2)
        ended = t1 | u1
        if not ended.any():
            np.testing.assert_array_equal(o1, o2)
            continue
        assert "success" not in i1, "SAME_STEP puts the ended episode's statistics in final_info"
        np.testing.assert_array_equal(i1["_final_obs"], ended)
        np.testing.assert_array_equal(i1["_final_info"], ended)
        for i in np.nonzero(ended)[0]:
            np.testing.assert_array_equal(i1["final_obs"][i], o2[i])  # NEXT_STEP's last observation
            assert i1["final_info"]["steps"][i] == i2["steps"][i]
            assert i1["final_info"]["reflex"][i] == i2["reflex"][i]
        # NEXT_STEP's reset step returns the first observation SAME_STEP already returned.
        o3 = nxt.step(np.zeros((3, 9), np.float32))[0]
        np.testing.assert_array_equal(o3[ended], o1[ended])
        return
    pytest.fail("no episode ended")


def test_reset_seed_none_moves_on_and_a_seed_repeats():
    env = PandaDrawerVectorEnv(2)
    a, _ = env.reset(seed=11)
    b, _ = env.reset()
    c, _ = env.reset()
    d, _ = env.reset(seed=11)
    np.testing.assert_array_equal(a, d)
    assert not np.array_equal(a, b) and not np.array_equal(b, c)
    one = gym.make(ENV_ID).unwrapped
    x, _ = one.reset(seed=11)
    y, _ = one.reset()
    z, _ = one.reset(seed=11)
    np.testing.assert_array_equal(x, z)
    assert not np.array_equal(x, y)


def test_reset_options_set_the_scenario_and_the_fault():
    env = PandaDrawerVectorEnv(2, faults="none")
    env.reset(seed=1)
    assert not env.state().any(), "no fault: no privileged features"
    env.reset(seed=1, options={"faults": "permanent", "fault_joint": "panda_joint5", "fault_model": "locked"})
    state = env.state()
    assert state.shape == (2, 8) and state.dtype == np.float32
    np.testing.assert_array_equal(state[:, :7], np.tile(np.eye(7, dtype=np.float32)[4], (2, 1)))
    env.step(np.zeros((2, 9), np.float32))
    assert (env.state()[:, 7] == 1).all(), "permanent: the fault is active from the first step on"
    assert env.state_space.shape == (8,) and env.state_space.contains(state[0])
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"fault": "locked"})
    with pytest.raises(ValueError, match="give \"faults\""):
        env.reset(options={"fault_joint": "panda_joint2"})
    with pytest.raises(ValueError, match="randomisation"):
        env.reset(options={"faults": "all", "fault_model": "limp"})


def test_bad_actions_are_errors_and_the_clip_is_reported():
    env = PandaDrawerVectorEnv(2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 9\)"):
        env.step(np.zeros((2, 8), np.float32))
    with pytest.raises(ValueError, match=r"shape \(2, 9\)"):
        env.step(np.zeros(9, np.float32))
    bad = np.zeros((2, 9), np.float32)
    bad[0, 2] = np.inf
    with pytest.raises(ValueError, match=r"actions\[0, 2\] is inf"):
        env.step(bad)
    big = np.zeros((2, 9), np.float32)
    big[1, 0] = 3.0
    info = env.step(big)[4]
    np.testing.assert_array_equal(info["action_clipped"], [False, True])
    assert info["_action_clipped"].all()
    assert set(info["reward_terms"]) >= {"dist", "open", "grasp", "total", "_total"}
    one = gym.make(ENV_ID).unwrapped
    one.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        one.step(np.full(9, np.nan, np.float32))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        one.step(np.zeros(7, np.float32))


def test_skrl_ppo_smoke_run():
    import importlib.util

    spec = importlib.util.spec_from_file_location("skrl_ppo", REPO / "training" / "examples" / "skrl_ppo.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--smoke"])
    assert out["env_steps"] == 4096 and out["episodes"] > 0
    assert 0.0 <= out["window_success_rate"] <= 1.0


def test_stable_baselines3_ppo_smoke_run(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(ENV_ID, n_envs=2, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=128, n_epochs=2, seed=0, device="cpu",
                policy_kwargs={"net_arch": [64, 64]})
    model.learn(total_timesteps=1024)
    assert model.num_timesteps >= 1024
    model.save(tmp_path / "sb3_ppo")
    action, _ = PPO.load(tmp_path / "sb3_ppo", device="cpu").predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 9) and np.isfinite(action).all()
