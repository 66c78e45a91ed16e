"""The trainer as an rclpy node: progress on /training/progress, each new best offered to /ppo_policy.

``training/ppo.py --ros`` runs on the test's domain next to a running ``ppo_policy`` node (which
starts on the shipped policy) and ``panda_sim``. A one-iteration run of 16 environments × 512
steps ends every episode (500-step time-outs), so the first iteration sets a best; the trainer
exports it with the contract and calls ``/ppo_policy/swap_policy``, and the node — which checks
it like any other file — makes it the active policy. Meanwhile the probe hears the trainer's
``TrainingProgress``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ros_graph import ACTIVE_POLICY, LATCHED, POLICY, SIM, Topic
from ros_harness import REPO, Probe, RustNodeLauncher, ros_env
from ros_interfaces import ActivePolicy, TrainingProgress


def test_the_trainer_publishes_progress_and_swaps_its_best_into_the_policy_node(
    probe: Probe, rust_node: RustNodeLauncher, tmp_path: Path
) -> None:
    active = Topic(probe, ActivePolicy, ACTIVE_POLICY, LATCHED)
    # Latched like the trainer's publisher: a run of one iteration may publish its only progress
    # before this probe and the trainer have discovered each other.
    progress = Topic(probe, TrainingProgress, "/training/progress", LATCHED)
    rust_node(POLICY, "ppo_policy")
    rust_node(SIM, "panda_sim")
    assert probe.spin_until(lambda: bool(active), 20.0), "no ActivePolicy"
    shipped = active[-1]
    assert shipped.path.endswith("default.onnx"), shipped

    env = ros_env(probe.domain)
    cmd = [
        sys.executable,
        "training/ppo.py",
        "--ros",
        "--exp-name",
        "swap",
        "--run-dir",
        str(tmp_path),
        "--num-envs",
        "16",
        "--num-steps",
        "512",
        "--total-timesteps",
        str(16 * 512),
        "--minibatch-size",
        "1024",
        "--update-epochs",
        "1",
        "--best-window",
        "1",
        "--max-minutes",
        "5",
        "--torch-threads",
        "1",
        "--no-progress-bar",
    ]
    trainer = subprocess.Popen(
        cmd,
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        best = (tmp_path / "swap" / "best.onnx").resolve()
        swapped = probe.spin_until(
            lambda: (
                any(Path(a.path).resolve() == best for a in active)
                or trainer.poll() is not None
            ),
            600.0,
        )
        # The last samples (and the swap's ActivePolicy) may come just as the trainer exits.
        probe.spin_until(
            lambda: any(Path(a.path).resolve() == best for a in active), 10.0
        )
    finally:
        try:
            out, _ = trainer.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            trainer.kill()
            out, _ = trainer.communicate()
    assert trainer.returncode == 0, out[-4000:]
    assert swapped, out[-4000:]
    # The trainer waits (bounded) for this subscriber to acknowledge its last progress before
    # it exits; the sample may still sit in the probe's reader, not yet taken by a spin.
    probe.spin_until(lambda: bool(progress), 10.0)
    new = next(a for a in active if Path(a.path).resolve() == best)
    assert (
        new.content_hash.startswith("sha256:")
        and new.content_hash != shipped.content_hash
    )
    assert new.controller == "policy", new
    assert progress, "no TrainingProgress from the trainer"
    assert progress[-1].env_steps == 16 * 512, progress[-1]
    assert 0.0 <= progress[-1].success_rate <= 1.0
    assert "swap_policy" in out and "True" in out, out[-4000:]
