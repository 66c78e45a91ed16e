"""PPO pieces: GAE by hand, the ONNX export round trip and its contract, a smoke run."""

import json
import subprocess
from pathlib import Path

import cargo_artifacts
import numpy as np
import onnx
import onnxruntime as ort
import ppo
import pytest
import torch


def test_gae_matches_a_hand_computed_example():
    g, lam = 0.9, 0.5
    # One env, 3 steps. Step 1 ends the episode by success (bootstrapped with
    # V(final_obs) = 4); step 2 starts a new one, and the rollout ends after it
    # (bootstrapped with V(s_3) = 5).
    r = np.array([[1.0], [2.0], [3.0]])
    v = np.array([[0.5], [1.0], [2.0]])
    nv = np.array([[1.0], [4.0], [5.0]])  # V(s1), V(final_obs_1), V(s3)
    done = np.array([[0.0], [1.0], [0.0]])
    term = np.zeros_like(done)
    adv, ret = ppo.compute_gae(r, v, nv, done, term, g, lam)
    d2 = 3 + 0.9 * 5 - 2  # 5.5
    d1 = 2 + 0.9 * 4 - 1  # 4.6
    d0 = 1 + 0.9 * 1 - 0.5  # 1.4
    a1 = d1  # the episode ended: nothing flows back from step 2
    a0 = d0 + g * lam * a1
    np.testing.assert_allclose(adv[:, 0], [a0, a1, d2])
    np.testing.assert_allclose(ret, adv + v)
    # A true terminal (physics failure) at step 1 drops the bootstrap.
    adv_t, _ = ppo.compute_gae(r, v, nv, done, done, g, lam)
    np.testing.assert_allclose(adv_t[1, 0], 2 - 1)
    np.testing.assert_allclose(adv_t[0, 0], d0 + g * lam * (2 - 1))


def test_running_mean_std_matches_numpy():
    rms = ppo.RunningMeanStd(3)
    x = np.random.default_rng(0).normal(2.0, 3.0, (500, 3))
    for chunk in np.split(x, 5):
        rms.update(torch.from_numpy(chunk))
    np.testing.assert_allclose(rms.mean.numpy(), x.mean(0), rtol=1e-3)
    np.testing.assert_allclose(rms.var.numpy(), x.var(0), rtol=1e-3)


@pytest.fixture
def agent():
    torch.manual_seed(0)
    a = ppo.Agent(23, 8, 9, ppo.Args())
    a.obs_rms.update(torch.randn(1000, 23) * 3 + 1)
    return a


def test_onnx_round_trip_and_contract(agent, tmp_path):
    import ftc_env

    info = ftc_env.task_info()
    meta = ppo.policy_contract(ppo.Args(), info, {"reward": "paper", "faults": "paper", "env_steps": 0, "seed": 1})
    path = tmp_path / "p.onnx"
    err = ppo.export_onnx(agent.actor, path, meta, 23)
    assert err < 1e-5
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (inp,), (out,) = sess.get_inputs(), sess.get_outputs()
    assert inp.name == "obs" and inp.shape[1] == 23 and out.name == "action" and out.shape[1] == 9
    x = np.random.default_rng(1).normal(0, 2, (1, 23)).astype(np.float32)
    with torch.no_grad():
        ref = agent.actor(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(sess.run(["action"], {"obs": x})[0], ref, atol=1e-5)
    props = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert props["contract_version"] == "ftc-policy/1"
    assert props["task_version"] == ftc_env.task_version()
    assert props["obs_dim"] == "23" and props["action_dim"] == "9"
    assert json.loads(props["joint_names"])[2] == "panda_joint3"
    assert float(props["action_scale"]) == 7.5
    assert json.loads(props["speed_scales"]) == [1.0] * 7 + [0.1] * 2
    assert abs(float(props["control_period_s"]) - 1 / 60) < 1e-12
    layout = json.loads(props["obs_layout"])
    assert layout["clip"] == 5.0 and sum(t["size"] for t in layout["terms"]) == 23
    assert json.loads(props["trained_with"])["faults"] == "paper"


def test_smoke_run_writes_outputs_and_repeats(tmp_path):
    rows = []
    for name in ("a", "b"):
        args = ppo.parse_args(["--smoke", "--exp-name", name, "--run-dir", str(tmp_path)])
        rows.append(ppo.train(args))
        run = tmp_path / name
        for f in ("progress.csv", "policy.onnx", "rewards.png", "checkpoints/latest.pt"):
            assert (run / f).exists(), f
    for k in ("loss/policy", "loss/value", "reward/total", "loss/approx_kl"):
        assert rows[0][k] == rows[1][k], k


REPO = Path(__file__).resolve().parents[2]


def ftc_binary() -> Path:
    """The `ftc` CLI, built with the workspace like the ROS tests build their binaries."""
    return cargo_artifacts.executable("ftc-cli", "ftc")


def test_a_smoke_policy_passes_the_rust_runtime_checks(tmp_path):
    """What the trainer exports loads in ftc-policy (the runtime the policy node uses): contract,
    task version, shapes, probe; and runs a whole episode in the Rust core."""
    args = ppo.parse_args(["--smoke", "--exp-name", "rt", "--run-dir", str(tmp_path)])
    ppo.train(args)
    policy = tmp_path / "rt" / "policy.onnx"
    proc = subprocess.run(
        [str(ftc_binary()), "episode", "--controller", str(policy), "--scenario", "permanent"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    # 0: opened, 1: not opened (a smoke policy is barely trained); anything else is a refusal.
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    assert "drawer" in proc.stdout and "permanent" in proc.stdout, proc.stdout + proc.stderr


def test_a_residual_smoke_policy_runs_in_rust_on_its_base_ik(tmp_path):
    """A residual policy (`--action-interface residual:...`) exports its interface and its base's IK
    settings in the contract, and the Rust runtime runs it on that base: an episode in the core."""
    interface = "residual:ik-fault-aware:0.05:0.005"
    args = ppo.parse_args(["--smoke", "--exp-name", "res", "--run-dir", str(tmp_path), "--faults", "all",
                           "--action-interface", interface])
    ppo.train(args)
    policy = tmp_path / "res" / "policy.onnx"
    meta = {p.key: p.value for p in onnx.load(str(policy)).metadata_props}
    assert meta["action_interface"] == interface
    assert meta["residual_base_config"].startswith("ik-config-fnv1a64:")
    assert json.loads(meta["trained_with"])["action_interface"] == interface
    proc = subprocess.run(
        [str(ftc_binary()), "episode", "--controller", str(policy), "--scenario", "no_fault"],
        cwd=REPO, capture_output=True, text=True, timeout=600, check=False,
    )
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    assert "drawer" in proc.stdout, proc.stdout + proc.stderr


def test_a_memory_smoke_policy_exports_its_history_and_runs_in_rust(tmp_path):
    """A policy with memory (`--history-frames 4`) trains on the env's history (4 frames of 23
    observations and 9 previous actions), exports that input length and `history_frames` in its
    contract, and the Rust runtime runs it (its controller keeps the same history): an episode in the
    core, on the QP base the shipped policy corrects, through its low-pass."""
    interface = "residual:ik-qp-fault-aware:0.05:0.005:0.5"
    args = ppo.parse_args(["--smoke", "--exp-name", "mem", "--run-dir", str(tmp_path), "--faults", "all",
                           "--action-interface", interface, "--history-frames", "4"])
    ppo.train(args)
    policy = tmp_path / "mem" / "policy.onnx"
    model = onnx.load(str(policy))
    meta = {p.key: p.value for p in model.metadata_props}
    assert (meta["history_frames"], meta["obs_dim"]) == ("4", str(4 * (23 + 9)))
    assert meta["action_interface"] == interface
    assert model.graph.input[0].type.tensor_type.shape.dim[1].dim_value == 128
    proc = subprocess.run(
        [str(ftc_binary()), "episode", "--controller", str(policy), "--scenario", "permanent"],
        cwd=REPO, capture_output=True, text=True, timeout=600, check=False,
    )
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    assert "drawer" in proc.stdout, proc.stdout + proc.stderr


def test_ship_policy_refuses_a_policy_from_a_dirty_tree(tmp_path):
    import ship_policy

    args = ppo.parse_args(["--smoke", "--exp-name", "dirty", "--run-dir", str(tmp_path)])
    ppo.train(args)
    path = tmp_path / "dirty" / "best.onnx"
    if not path.exists():
        path = tmp_path / "dirty" / "policy.onnx"
    model = onnx.load(str(path))
    for p in model.metadata_props:
        if p.key == "trained_with":
            tw = json.loads(p.value)
            tw["git_commit"] = "0123456789abcdef0123456789abcdef01234567-dirty"
            p.value = json.dumps(tw)
    onnx.save(model, str(tmp_path / "dirty" / "best.onnx"))
    before = sorted((ppo.REPO / "policies").iterdir())
    with pytest.raises(SystemExit, match="not a clean commit"):
        ship_policy.ship(tmp_path / "dirty", "should_not_exist", "best", None)
    assert sorted((ppo.REPO / "policies").iterdir()) == before


def test_ship_policy_names_the_command_that_trained_the_run():
    """Regression: a run of ppo.py by hand was recorded as made by train_default.sh."""
    import ship_policy

    trained_with = {"seed": 1, "command": "python training/ppo.py --exp-name paper_s1 --faults paper"}
    by_hand = ship_policy.train_command(Path("training/runs/paper_s1"), "c22bcae35d3e", trained_with)
    assert by_hand == "git checkout c22bcae35d3e && .venv/bin/python training/ppo.py --exp-name paper_s1 --faults paper"
    by_script = ship_policy.train_command(Path("training/runs/default_s1"), "c22bcae35d3e", trained_with)
    assert by_script == "git checkout c22bcae35d3e && SEED=1 training/train_default.sh"
