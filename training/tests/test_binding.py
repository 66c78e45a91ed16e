"""The ftc_env binding: shapes, dtypes, determinism, statistics, constants, errors."""

from pathlib import Path

import ftc_env
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def test_step_shapes_and_dtypes():
    n = 4
    env = ftc_env.VecEnv(n, seed=3, faults="paper", reward="paper")
    obs = env.reset(3)
    assert obs.shape == (n, ftc_env.OBS_DIM) == (n, 23) and obs.dtype == np.float32
    assert env.privileged().shape == (n, 8)
    out = env.step(np.zeros((n, ftc_env.ACTION_DIM), np.float32))
    obs, rew, term, trunc, success, final_obs, priv, terms, reset = out
    assert obs.shape == final_obs.shape == (n, 23)
    assert rew.shape == (n,) and rew.dtype == np.float32
    for flag in (term, trunc, success, reset):
        assert flag.shape == (n,) and flag.dtype == np.bool_
    assert priv.shape == (n, ftc_env.PRIVILEGED_DIM) and priv.dtype == np.float32
    assert terms.shape == (n, len(ftc_env.REWARD_TERMS)) and terms.dtype == np.float32
    np.testing.assert_allclose(terms[:, -1], rew, rtol=1e-6)
    assert np.all(np.abs(obs) <= 5.0)


def test_same_seed_same_actions_same_observations():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (40, 3, 9)).astype(np.float32)
    runs = []
    for _ in range(2):
        env = ftc_env.VecEnv(3, seed=11, faults="all")
        obs = [env.reset(11)]
        for a in actions:
            obs.append(env.step(a)[0])
        runs.append(np.stack(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    other = ftc_env.VecEnv(3, seed=12, faults="all").reset(12)
    assert not np.array_equal(other, runs[0][0])


def test_a_history_stacks_observations_with_the_action_before_each():
    """history_frames=3: each row is 3 frames of (23 observations, the 9 actions before them), newest
    first; a reset fills every frame with its first observation and zero actions."""
    plain = ftc_env.VecEnv(2, seed=5, faults="none")
    env = ftc_env.VecEnv(2, seed=5, faults="none", history_frames=3)
    assert env.history_frames == 3 and env.info()["obs_dim"] == 96 and env.info()["observation_dim"] == 23
    first, obs0 = env.reset(5), plain.reset(5)
    frames = first.reshape(2, 3, 32)
    for f in range(3):
        np.testing.assert_array_equal(frames[:, f, :23], obs0)
        assert not frames[:, f, 23:].any()
    a = np.full((2, 9), 0.5, np.float32)
    a[:, 0] = 3.0  # stored clipped to action_clip, as the mapping reads it
    obs1 = plain.step(a)[0]
    frames = env.step(a)[0].reshape(2, 3, 32)
    np.testing.assert_array_equal(frames[:, 0, :23], obs1)
    np.testing.assert_array_equal(frames[:, 0, 23:], np.clip(a, -1.0, 1.0))
    np.testing.assert_array_equal(frames[:, 1, :23], obs0)
    assert not frames[:, 1, 23:].any()
    with pytest.raises(ValueError, match="history_frames"):
        ftc_env.VecEnv(1, history_frames=65)


def test_episodes_end_and_report_statistics():
    env = ftc_env.VecEnv(2, seed=0, faults="permanent")
    env.reset(0)
    steps = env.info()["episode_steps"]
    trunc_seen = np.zeros(2, bool)
    for _ in range(steps):
        _, _, term, trunc, _, _, _, _, _ = env.step(np.zeros((2, 9), np.float32))
        assert not term.any(), "holding still triggers no reflex"
        trunc_seen |= trunc
    assert trunc_seen.all(), "a zero policy never opens the drawer: both time out"
    f = env.take_finished()
    for key in ("env", "success", "success_strict", "reflex", "completion_time_s", "grasp_travel_fraction", "opened_by_grasp",
                "peak_ee_speed", "peak_joint_speed_ratio", "return", "steps"):
        assert np.shape(f[key]) == (2,), key
    assert not f["success"].any() and np.isnan(f["completion_time_s"]).all()
    assert (f["steps"] == steps).all()
    assert env.take_finished()["env"].size == 0


def test_constants_and_task_version():
    info = ftc_env.task_info()
    assert info["obs_dim"] == 23 and info["action_dim"] == 9
    assert info["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1",
                                                                            "panda_finger_joint2"]
    assert abs(info["control_dt_s"] - 1 / 60) < 1e-12 and info["episode_steps"] == 500
    assert info["action_scale"] == 7.5 and info["obs_clip"] == 5.0 and info["obs_velocity_scale"] == 0.1
    assert len(info["joint_lower"]) == len(info["joint_upper"]) == 9
    version = info["task_version"]
    prefix = "task-model-fnv1a64:"
    assert version.startswith(prefix) and len(version) == len(prefix) + 16
    int(version[len(prefix):], 16)
    assert ftc_env.task_version() == version
    assert ftc_env.VecEnv(1).info()["task_version"] == version
    grasp = ftc_env.task_info(reward="grasp")
    assert grasp["reward_variant"] == "grasp" and grasp["task_version"] == version


def test_task_version_follows_the_model_not_the_file_bytes(tmp_path):
    """A comment keeps the version; a changed drive gain changes it (ftc-core hashes the parsed
    task and both URDFs)."""
    for f in ("panda.urdf", "cabinet.urdf", "franka_limits.yaml"):
        (tmp_path / f).write_bytes((REPO / "assets" / f).read_bytes())
    text = (REPO / "assets" / "task.yaml").read_text()
    commented = tmp_path / "task.yaml"
    commented.write_text("# a note that changes nothing\n" + text)
    assert ftc_env.task_version(commented) == ftc_env.task_version()
    assert "action_scale: 7.5" in text
    edited = tmp_path / "edited.yaml"
    edited.write_text(text.replace("action_scale: 7.5", "action_scale: 5.0"))
    assert ftc_env.task_version(edited) != ftc_env.task_version()


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="reward"):
        ftc_env.VecEnv(1, reward="nope")
    with pytest.raises(ValueError):
        ftc_env.VecEnv(1, faults="no_such_scenario")
    with pytest.raises(ValueError):
        ftc_env.VecEnv(0)
    env = ftc_env.VecEnv(2)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((3, 9), np.float32))
    with pytest.raises(ValueError, match="contiguous"):
        env.step(np.zeros((2, 18), np.float32)[:, ::2])
    nan = np.zeros((2, 9), np.float32)
    nan[1, 4] = np.nan
    before = env.observe()
    with pytest.raises(ValueError, match=r"actions\[1, 4\] is NaN: actions must be finite"):
        env.step(nan)
    np.testing.assert_array_equal(env.observe(), before)
    with pytest.raises(ValueError, match="autoreset"):
        ftc_env.VecEnv(1, autoreset="later")
    with pytest.raises(ValueError, match="randomisation"):
        ftc_env.VecEnv(1, faults="paper", fault_joint="panda_joint5")
    with pytest.raises(ValueError, match="panda_joint9"):
        ftc_env.VecEnv(1, faults="permanent", fault_joint="panda_joint9")
