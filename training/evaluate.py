"""Evaluates a policy (a ppo.py checkpoint or an ONNX file) on the paper's five fault scenarios.

Each scenario runs `--episodes` episodes (one per environment, fixed seeds, the
same initial poses in every scenario) through the `ftc_env` binding with the
deterministic action (tanh mean). Prints, per scenario: success %, mean
completion time of the successes, grasp fraction (fraction of the successes
whose drawer travel was >= 90 % with both fingers around the handle), mean
peak end-effector speed, and the paper's numbers beside them.

    python training/evaluate.py policies/default.onnx
    python training/evaluate.py runs/paper_s1/checkpoints/best.pt --json out.json
    python training/evaluate.py runs/paper_s1/checkpoints/ckpt_*.pt --episodes 50   # a learning curve
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

PAPER = {  # success %, completion time s (paper.tex, Table "Task completion performance")
    "no_fault": (98.0, 3.54),
    "permanent": (96.0, 4.62),
    "intermittent": (96.0, 3.77),
    "works_first_half": (96.0, 4.11),
    "works_second_half": (82.0, 8.02),
}


def load_policy(path: str):
    """A function obs [B, 23] float32 -> action [B, 9], and a dict describing the policy."""
    if path.endswith(".onnx"):
        import onnxruntime as ort

        sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        meta = sess.get_modelmeta().custom_metadata_map
        return (lambda obs: sess.run(["action"], {"obs": obs})[0]), {"kind": "onnx", "metadata": meta}
    import torch

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from ppo import build_agent_from_checkpoint

    torch.set_num_threads(2)
    ck = torch.load(path, weights_only=False)
    actor = build_agent_from_checkpoint(ck).actor

    def act(obs):
        with torch.no_grad():
            return actor(torch.from_numpy(obs)).numpy()

    return act, {"kind": "checkpoint", "state": ck["state"], "args": ck["args"]}


def run_scenario(policy, scenario: str, episodes: int, seed: int, reward: str = "paper") -> dict:
    """`episodes` first episodes of `episodes` environments under `scenario`."""
    import ftc_env

    env = ftc_env.VecEnv(episodes, seed=seed, faults=scenario, reward=reward)
    obs = env.reset(seed)
    first: dict[int, dict] = {}
    for _ in range(env.info()["episode_steps"] + 1):
        obs = env.step(np.ascontiguousarray(policy(obs), dtype=np.float32))[0]
        f = env.take_finished()
        for j, i in enumerate(f["env"]):
            if int(i) not in first:
                first[int(i)] = {k: v[j] for k, v in f.items()}
        if len(first) == episodes:
            break
    eps = [first[i] for i in sorted(first)]
    ok = np.array([bool(e["success"]) for e in eps])
    ct = np.array([e["completion_time_s"] for e in eps])
    grasp = np.array([bool(e["opened_by_grasp"]) for e in eps])
    return {
        "scenario": scenario,
        "episodes": len(eps),
        "success_pct": 100.0 * ok.mean(),
        "completion_time_s": float(ct[ok].mean()) if ok.any() else float("nan"),
        "grasp_fraction": float(grasp[ok].mean()) if ok.any() else float("nan"),
        "peak_ee_speed_mps": float(np.mean([e["peak_ee_speed"] for e in eps])),
        "peak_joint_speed_ratio": float(np.mean([e["peak_joint_speed_ratio"] for e in eps])),
        "failed_physics": int(sum(1 for e in eps if int(e["steps"]) < 500 and not e["success"])),
    }


def evaluate(path: str, episodes: int = 100, seed: int = 20240, scenarios=None) -> list[dict]:
    import ftc_env

    policy, _ = load_policy(path)
    return [run_scenario(policy, s, episodes, seed) for s in (scenarios or ftc_env.PAPER_SCENARIOS)]


def table(rows: list[dict]) -> str:
    lines = [
        "| scenario | success % | paper % | completion s | paper s | grasp fraction | peak EE speed m/s |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p = PAPER.get(r["scenario"], (float("nan"), float("nan")))
        lines.append(f"| {r['scenario']} | {r['success_pct']:.1f} | {p[0]:.0f} | {r['completion_time_s']:.2f} | "
                     f"{p[1]:.2f} | {r['grasp_fraction']:.2f} | {r['peak_ee_speed_mps']:.2f} |")
    mean_s = np.mean([r["success_pct"] for r in rows])
    lines.append(f"| mean | {mean_s:.1f} | 93.6 | | | | |")
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("policies", nargs="+", help="checkpoint (.pt) or ONNX (.onnx) files")
    p.add_argument("--episodes", type=int, default=100, help="episodes per scenario (default 100)")
    p.add_argument("--seed", type=int, default=20240, help="environment seed (default 20240)")
    p.add_argument("--scenarios", default="", help="comma-separated scenario names (default: the paper's five)")
    p.add_argument("--json", default="", help="write the results to this JSON file")
    a = p.parse_args(argv)
    scen = [s for s in a.scenarios.split(",") if s] or None
    results = {}
    for path in a.policies:
        rows = evaluate(path, a.episodes, a.seed, scen)
        results[path] = rows
        if len(a.policies) == 1:
            print(table(rows))
        else:
            _, desc = load_policy(path)
            st = desc.get("state", {})
            succ = " ".join(f"{r['success_pct']:5.1f}" for r in rows)
            grasp = " ".join(f"{r['grasp_fraction']:.2f}" for r in rows)
            print(f"{Path(path).name}: steps {st.get('global_step', '?')} wall {st.get('wall_s', float('nan')):.0f}s"
                  f" | success {succ} | mean {np.mean([r['success_pct'] for r in rows]):.1f} | grasp {grasp}",
                  flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
