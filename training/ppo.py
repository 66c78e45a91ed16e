"""PPO for the ftc drawer task, in one file (CleanRL's layout).

The environment is ftc-core's batched drawer task as the registered gymnasium
vector env `ftc_gym.PandaDrawerVectorEnv` (training/ftc_py, the same class
third-party trainers use), in gymnasium's SAME_STEP autoreset mode: no task
logic lives here. The actor sees the 23 observations only (the fault is
hidden); the critic also gets the 8 privileged fault features (`env.state()`).
The env's episode rule: success and the time limit are `truncated`, and are
bootstrapped with the value of their final observation (a success is not a
true terminal: see docs/facts.md §8, the agent otherwise learns to hover and
farm the open reward); only a reflex or a physics failure is `terminated`.

    python training/ppo.py --exp-name paper --faults paper --reward paper --max-minutes 15
    python training/ppo.py --smoke                     # CI: a few iterations, < 1 min

Writes runs/<exp-name>/: progress.csv, TensorBoard events, rewards.png,
checkpoints (latest.pt, best.pt, ckpt_<iter>.pt), policy.onnx and best.onnx.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# Idle OpenMP threads must not spin while the Rust simulation owns the cores.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import torch
from ros_bridge import RosBridge
from run_log import Logger, plot_rewards
from torch import nn
from torch.distributions.normal import Normal

REPO = Path(__file__).resolve().parent.parent
# Actions 0..6 move the arm joints, 7 and 8 the fingers (the task's joint order).
ARM_JOINTS = 7


@dataclass
class Args:
    exp_name: str = "ppo"
    """name of the run; outputs go to <run-dir>/<exp-name>/"""
    run_dir: str = str(REPO / "training" / "runs")
    """folder holding the runs"""
    seed: int = 1
    """seed of torch, numpy and the environments"""
    torch_threads: int = 2
    """torch intra-op threads of the network update (fixed, so that runs repeat bit for bit)"""
    rollout_threads: int = 1
    """torch intra-op threads while collecting (batch-128 inference; the simulation uses the cores)"""
    faults: str = "paper"
    """training fault mix: none | paper (authors' mix on panda_joint3) | all | a scenario name"""
    reward: str = "paper"
    """reward variant: paper | grasp"""
    task: str = ""
    """task file (default: the shipped assets/task.yaml); an export carries that file's task version"""
    action_interface: str = "increment"
    """how actions become joint targets: increment (the authors') | residual:<ik mode>:<arm rad>:<finger m>[:<smoothing>]
    (corrections of that IK controller's targets, low-passed by the smoothing factor per step, e.g.
    residual:ik-fault-aware:0.1:0.01:0.5)"""
    history_frames: int = 0
    """the actor's memory: 0, the 23 observation values alone (the authors'); k, its last k frames of
    observation and previous action, newest first (ftc_core::task::ObservationHistory, in the env)"""
    num_envs: int = 128
    """parallel environments"""
    num_steps: int = 32
    """steps per environment per rollout"""
    total_timesteps: int = 5_000_000
    """stop after this many environment steps"""
    max_minutes: float = 15.0
    """stop after this much wall-clock time (0: no limit)"""
    learning_rate: float = 5e-4
    """initial Adam learning rate"""
    kl_target: float = 0.008
    """KL-adaptive learning rate: /1.5 above 2x this, x1.5 below half of it (0: fixed rate)"""
    lr_min: float = 1e-5
    """lower bound of the adaptive learning rate"""
    lr_max: float = 1e-2
    """upper bound of the adaptive learning rate"""
    gamma: float = 0.99
    """discount"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    minibatch_size: int = 2048
    """samples per gradient step"""
    update_epochs: int = 5
    """passes over each rollout"""
    clip_coef: float = 0.2
    """surrogate clipping"""
    vf_coef: float = 2.0
    """value loss coefficient"""
    ent_coef: float = 0.0
    """entropy bonus coefficient"""
    max_grad_norm: float = 1.0
    """gradient clipping (global norm)"""
    norm_obs: bool = True
    """running observation normalisation (baked into the exported ONNX graph)"""
    norm_returns: bool = True
    """scale rewards by the running std of the discounted return"""
    obs_norm_clip: float = 5.0
    """normalised observations are clipped to +-this"""
    init_log_std: float = 0.0
    """initial log standard deviation of the actions"""
    init_log_std_fingers: float = math.nan
    """initial log standard deviation of the two finger actions (default: --init-log-std)"""
    hidden: str = "512,256"
    """hidden layer sizes of actor and critic (ReLU)"""
    checkpoint_every: int = 25
    """iterations between numbered checkpoints (latest.pt is written every 5)"""
    best_window: int = 256
    """best.pt: over at least this many most recent training episodes, the best success rate, ties broken
    by the grasp fraction, then by the faster completion (a saturated success rate alone kept an early iterate)"""
    resume: str = ""
    """checkpoint to resume from (continues its counters; env episodes restart)"""
    init_from: str = ""
    """checkpoint whose weights and observation statistics start this run (fresh optimizer and counters)"""
    smoke: bool = False
    """tiny fast run for CI: 16 envs, 16 steps, 3 iterations"""
    ros: bool = False
    """publish progress over ROS 2 and offer each new best policy to a swap service"""
    ros_progress_topic: str = "/training/progress"
    """progress topic (ftc_interfaces/TrainingProgress, else std_msgs/String JSON)"""
    ros_swap_service: str = "/ppo_policy/swap_policy"
    """SwapPolicy service called with each new best ONNX file (skipped if absent)"""
    progress_bar: bool = True
    """tqdm progress bar (--no-progress-bar: one log line per 10 iterations instead)"""
    ray: str = ""
    """collect the rollouts on Ray actors of this cluster (e.g. auto, 127.0.0.1:6379); learn here"""
    ray_actors: int = 1
    """Ray rollout actors, each holding num_envs / ray_actors environments (one actor: the same run as without Ray)"""
    ray_actor_cpus: float = 1.0
    """CPUs each rollout actor reserves on the cluster"""


def field_docs(cls) -> dict[str, str]:
    """The docstring under each dataclass field (for --help)."""
    tree = ast.parse(inspect.getsource(cls))
    body, docs = tree.body[0].body, {}
    for a, b in itertools.pairwise(body):
        if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant):
            docs[a.target.id] = b.value.value
    return docs


def parse_args(argv=None) -> Args:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    docs = field_docs(Args)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if f.type in ("bool", bool):
            p.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default, help=docs.get(f.name))
        else:
            typ = {"int": int, "float": float, "str": str}[f.type if isinstance(f.type, str) else f.type.__name__]
            p.add_argument(flag, type=typ, default=f.default, help=f"{docs.get(f.name)} (default {f.default})")
    args = Args(**vars(p.parse_args(argv)))
    if args.smoke:
        args = dataclasses.replace(args, num_envs=16, num_steps=16, minibatch_size=128, total_timesteps=16 * 16 * 3,
                                   max_minutes=1.0, checkpoint_every=2, best_window=1, progress_bar=False)
    return args


# ----------------------------------------------------------------------------- networks


class RunningMeanStd(nn.Module):
    """Running mean and variance (parallel Welford), kept as buffers so they are saved and exported."""

    def __init__(self, dim: int, clip: float = 5.0, eps: float = 1e-8):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(dim, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(1e-4, dtype=torch.float64))
        self.clip, self.eps = clip, eps

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        x = x.reshape(-1, self.mean.shape[0]).double()
        bm, bv, bc = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        delta, tot = bm - self.mean, self.count + bc
        m2 = self.var * self.count + bv * bc + delta**2 * self.count * bc / tot
        self.mean += delta * bc / tot
        self.var.copy_(m2 / tot)
        self.count.copy_(tot)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        mean, std = self.mean.float(), torch.sqrt(self.var.float() + self.eps)
        return torch.clamp((x - mean) / std, -self.clip, self.clip)


def mlp(inp: int, hidden: list[int], out: int, out_gain: float) -> nn.Sequential:
    layers, d = [], inp
    for h in hidden:
        layers += [layer_init(nn.Linear(d, h)), nn.ReLU()]
        d = h
    layers.append(layer_init(nn.Linear(d, out), std=out_gain))
    return nn.Sequential(*layers)


def layer_init(layer: nn.Linear, std: float = math.sqrt(2), bias: float = 0.0) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


class Actor(nn.Module):
    """Deterministic policy: observation normalisation, MLP, tanh. This module is what ONNX gets."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int], norm: RunningMeanStd | None):
        super().__init__()
        self.norm = norm if norm is not None else nn.Identity()
        self.net = mlp(obs_dim, hidden, act_dim, out_gain=0.01)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(self.norm(obs)))


class Agent(nn.Module):
    """Actor (tanh mean, state-independent log-std) and a critic that also sees the privileged fault features."""

    def __init__(self, obs_dim: int, priv_dim: int, act_dim: int, args: Args):
        super().__init__()
        hidden = [int(h) for h in args.hidden.split(",")]
        self.obs_rms = RunningMeanStd(obs_dim, clip=args.obs_norm_clip) if args.norm_obs else None
        self.actor = Actor(obs_dim, act_dim, hidden, self.obs_rms)
        self.critic = mlp(obs_dim + priv_dim, hidden, 1, out_gain=1.0)
        log_std = torch.full((act_dim,), args.init_log_std)
        if not math.isnan(args.init_log_std_fingers):
            log_std[ARM_JOINTS:] = args.init_log_std_fingers
        self.log_std = nn.Parameter(log_std)

    def value(self, obs: torch.Tensor, priv: torch.Tensor) -> torch.Tensor:
        return self.critic(torch.cat([self.actor.norm(obs), priv], -1)).squeeze(-1)

    def dist(self, obs: torch.Tensor) -> Normal:
        mean = self.actor(obs)
        return Normal(mean, self.log_std.exp().expand_as(mean))


# ----------------------------------------------------------------------------- algorithm pieces


def compute_gae(rewards, values, next_values, dones, terminals, gamma: float, lam: float):
    """Generalised advantage estimation over a rollout, arrays [T, N].

    values[t] = V(s_t); next_values[t] = the value of the state after step t:
    V(final_obs_t) where an episode ended at step t (success or time-out:
    bootstrapped), else V(s_{t+1}). dones[t] = 1 where an episode ended at step
    t (the advantage does not flow across it); terminals[t] = 1 where it ended
    in a true terminal (no bootstrap). Returns (advantages, returns).
    """
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    last = np.zeros_like(rewards[0])
    for t in reversed(range(T)):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - terminals[t]) - values[t]
        last = delta + gamma * lam * (1.0 - dones[t]) * last
        adv[t] = last
    return adv, adv + values


class ReturnScaler:
    """Divides rewards by the running std of each env's discounted return (reset at episode ends)."""

    def __init__(self, num_envs: int, gamma: float):
        self.rms = RunningMeanStd(1)
        self.ret = np.zeros(num_envs)
        self.gamma = gamma

    def __call__(self, reward: np.ndarray, done: np.ndarray) -> np.ndarray:
        self.ret = self.ret * self.gamma + reward
        self.rms.update(torch.from_numpy(self.ret))
        self.ret[done] = 0.0
        return reward / math.sqrt(float(self.rms.var) + 1e-8)


def explained_variance(y_pred: np.ndarray, y: np.ndarray) -> float:
    var_y = np.var(y)
    return float("nan") if var_y == 0 else float(1 - np.var(y - y_pred) / var_y)


# ----------------------------------------------------------------------------- export


def git_commit() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=REPO, capture_output=True, text=True, check=False).stdout
        return rev.stdout.strip() + ("-dirty" if dirty.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def policy_contract(args: Args, info: dict, trained_with: dict) -> dict[str, str]:
    """The policy contract for the ONNX metadata_props (every value a string), as ftc-policy defines
    it (`ftc_env.policy_contract`, from Rust: the layout, scales and versions are written once there).
    Refused if the task file changed since `info` (the task the policy was trained on) was taken."""
    from ftc_env import policy_contract as contract_of_task

    meta = dict(contract_of_task(json.dumps(trained_with), reward=args.reward, task=args.task or None,
                                 action_interface=args.action_interface,
                                 history_frames=args.history_frames))
    if meta["task_version"] != info["task_version"]:
        raise RuntimeError(f"the task file changed since this policy was trained ({info['task_version']} then, "
                           f"{meta['task_version']} now); its contract would be false "
                           "(see training/restamp_for_evaluation.py)")
    return meta


def export_onnx(actor: Actor, path: Path, metadata: dict[str, str], obs_dim: int) -> float:
    """Exports the deterministic actor to `path` (input `obs` [B, obs_dim]: 23, or the history's frames × 32, output `action` [B, 9]),
    writes `metadata` into metadata_props and checks onnxruntime against torch.
    Returns the largest absolute difference on random inputs."""
    import onnx
    import onnxruntime as ort

    actor = actor.eval()
    path.parent.mkdir(parents=True, exist_ok=True)
    dummy = torch.zeros(1, obs_dim)
    with warnings.catch_warnings():  # the TorchScript exporter is deprecated, but gives the plain Gemm graph
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(actor, (dummy,), str(path), dynamo=False, opset_version=17, input_names=["obs"],
                          output_names=["action"], dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}})
    model = onnx.load(str(path))
    del model.metadata_props[:]
    for k, v in metadata.items():
        model.metadata_props.add(key=k, value=v)
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    g = torch.Generator().manual_seed(0)
    worst = 0.0
    for b in (1, 64):
        x = torch.randn(b, obs_dim, generator=g) * 2
        with torch.no_grad():
            ref = actor(x).numpy()
        got = sess.run(["action"], {"obs": x.numpy()})[0]
        worst = max(worst, float(np.abs(got - ref).max()))
    if worst > 1e-5:
        raise RuntimeError(f"ONNX export of {path} differs from torch by {worst}")
    return worst


# The ended episodes' statistics the summary reads (the env's info["final_info"] keys).
EPISODE_FIELDS = ("success", "success_strict", "opened_by_grasp", "completion_time_s", "peak_ee_speed",
                  "peak_joint_speed_ratio", "return", "steps", "drawer_travel_m")


def episode_summary(eps: list[dict]) -> dict[str, float]:
    """Means over finished episodes (NaN when none finished)."""
    if not eps:
        keys = ["count", "success_rate", "success_strict_rate", "completion_time_s", "grasp_fraction",
                "peak_ee_speed", "peak_joint_speed_ratio", "return", "length", "drawer_travel_m"]
        return {f"episode/{k}": (0 if k == "count" else float("nan")) for k in keys}
    cat = {k: np.concatenate([e[k] for e in eps]) for k in eps[0]}
    ok = cat["success"]
    nan = float("nan")
    return {
        "episode/count": int(ok.size),
        "episode/success_rate": float(ok.mean()) if ok.size else nan,
        "episode/success_strict_rate": float(cat["success_strict"].mean()) if ok.size else nan,
        "episode/completion_time_s": float(cat["completion_time_s"][ok].mean()) if ok.any() else nan,
        "episode/grasp_fraction": float(cat["opened_by_grasp"][ok].mean()) if ok.any() else nan,
        "episode/peak_ee_speed": float(cat["peak_ee_speed"].mean()) if ok.size else nan,
        "episode/peak_joint_speed_ratio": float(cat["peak_joint_speed_ratio"].mean()) if ok.size else nan,
        "episode/return": float(cat["return"].mean()) if ok.size else nan,
        "episode/length": float(cat["steps"].mean()) if ok.size else nan,
        "episode/drawer_travel_m": float(cat["drawer_travel_m"].mean()) if ok.size else nan,
    }


# ----------------------------------------------------------------------------- training


def best_key(window: dict) -> list[float]:
    """What makes a window of episodes better than another, compared in order: strict success rate (a grasp,
    no reflex), the paper's success rate, fraction of the successes opened by a true grasp, shorter mean
    completion time (NaN, i.e. no success, counts lowest)."""
    grasp, t = window["episode/grasp_fraction"], window["episode/completion_time_s"]
    strict = window.get("episode/success_strict_rate", math.nan)
    return [
        -1.0 if math.isnan(strict) else strict,
        window["episode/success_rate"],
        -1.0 if math.isnan(grasp) else grasp,
        -math.inf if math.isnan(t) else -t,
    ]


def save_checkpoint(path: Path, agent, optimizer, ret_scaler, state: dict, args: Args, info: dict) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save({
        "agent": agent.state_dict(), "optimizer": optimizer.state_dict(),
        "ret_rms": ret_scaler.rms.state_dict(), "state": state, "args": dataclasses.asdict(args), "info": info,
        "torch_rng": torch.get_rng_state(),
    }, tmp)
    os.replace(tmp, path)


def build_agent_from_checkpoint(ckpt: dict) -> Agent:
    """An Agent with a checkpoint's weights (used by evaluate.py and the exporter)."""
    args = Args(**{k: v for k, v in ckpt["args"].items() if k in {f.name for f in dataclasses.fields(Args)}})
    info = ckpt["info"]
    agent = Agent(info["obs_dim"], info["privileged_dim"], info["action_dim"], args)
    agent.load_state_dict(ckpt["agent"])
    return agent.eval()


class Rollout:
    """Environments and the rollout loop: `num_steps` steps of every environment with the agent's
    stochastic policy, the values and the bootstrap values of ended episodes. It runs in the trainer's
    process, or inside a Ray actor (`--ray`), which gets the agent's weights each iteration.

    Actions are sampled from torch's global generator: seeded with `--seed` before the agent is built (in
    the trainer, and in an actor that builds its own copy), so one actor samples what the trainer would."""

    def __init__(self, args: Args, num_envs: int, seed: int):
        from ftc_gym import PandaDrawerVectorEnv
        from gymnasium.vector import AutoresetMode

        self.args = args
        self.env = PandaDrawerVectorEnv(num_envs, seed=seed, faults=args.faults, reward=args.reward,
                                        task=args.task or None, autoreset_mode=AutoresetMode.SAME_STEP,
                                        action_interface=args.action_interface,
                                        history_frames=args.history_frames)
        self.info = self.env.task_info
        self.seed = seed
        self.obs = self.priv = None

    def reset(self, iteration: int) -> None:
        # Environment episodes restart on resume, from a seed that depends on the iteration.
        self.obs, _ = self.env.reset(seed=self.seed + 7919 * iteration)
        self.priv = self.env.state()

    def collect(self, agent: Agent) -> dict:
        """One rollout: arrays [T, n, ...] of this slice's environments (rewards unscaled), the value of
        the state after the last step, the ended episodes' statistics and the time spent."""
        T, n = self.args.num_steps, self.env.num_envs
        obs_dim, priv_dim, act_dim = self.info["obs_dim"], self.info["privileged_dim"], self.info["action_dim"]
        term_names = self.info["reward_terms"]
        b = {
            "obs": np.zeros((T, n, obs_dim), np.float32), "priv": np.zeros((T, n, priv_dim), np.float32),
            "act": np.zeros((T, n, act_dim), np.float32), "logp": np.zeros((T, n), np.float32),
            "rew": np.zeros((T, n), np.float64), "val": np.zeros((T, n), np.float32),
            "next_val": np.zeros((T, n), np.float32), "done": np.zeros((T, n), np.float32),
            "term": np.zeros((T, n), np.float32), "terms": np.zeros((T, n, len(term_names)), np.float64),
        }
        eps: list[dict] = []
        t_sim = t_inf = 0.0
        obs, priv, env = self.obs, self.priv, self.env
        for t in range(T):
            t0 = time.perf_counter()
            with torch.no_grad():
                o, p = torch.from_numpy(obs), torch.from_numpy(priv)
                dist = agent.dist(o)
                action = dist.sample()
                b["logp"][t] = dist.log_prob(action).sum(-1).numpy()
                b["val"][t] = agent.value(o, p).numpy()
            b["obs"][t], b["priv"][t], b["act"][t] = obs, priv, action.numpy()
            t1 = time.perf_counter()
            obs, rew, terminated, truncated, step_info = env.step(b["act"][t])
            t2 = time.perf_counter()
            done = terminated | truncated
            terms = step_info["reward_terms"]
            b["done"][t], b["term"][t], b["rew"][t] = done, terminated, rew
            b["terms"][t] = np.stack([terms[k] for k in term_names], axis=1)
            if done.any():
                idx = np.nonzero(done)[0]
                with torch.no_grad():  # bootstrap value of the episode's last state (its fault features: priv_t)
                    final_obs = np.stack(step_info["final_obs"][idx])
                    b["next_val"][t, idx] = agent.value(torch.from_numpy(final_obs),
                                                        torch.from_numpy(b["priv"][t, idx])).numpy()
                ended = step_info["final_info"]
                eps.append({"t": t, "env": idx, **{k: ended[k][idx] for k in EPISODE_FIELDS}})
            priv = env.state()
            t_sim += t2 - t1
            t_inf += (t1 - t0) + (time.perf_counter() - t2)
        with torch.no_grad():
            b["last_val"] = agent.value(torch.from_numpy(obs), torch.from_numpy(priv)).numpy()
        self.obs, self.priv = obs, priv
        b.update(eps=eps, t_sim=t_sim, t_inf=t_inf)
        return b


def ray_rollouts(args: Args, info: dict):
    """`--ray`: `ray_actors` Ray actors, each a `Rollout` of num_envs / ray_actors environments and its own copy
    of the agent; returns a function that runs one rollout on all of them with the given weights."""
    import ray

    if args.num_envs % args.ray_actors:
        raise SystemExit(f"--num-envs {args.num_envs} must be a multiple of --ray-actors {args.ray_actors}")
    if not ray.is_initialized():
        ray.init(address=args.ray, log_to_driver=False)
    if __name__ != "__main__":  # imported (tests): send this module's classes by value, workers need not import it
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    per = args.num_envs // args.ray_actors

    @ray.remote
    class RolloutActor:
        def __init__(self, args: Args, k: int):
            torch.set_num_threads(args.rollout_threads)
            torch.manual_seed(args.seed)  # the trainer's generator state before its agent was built
            self.agent = Agent(info["obs_dim"], info["privileged_dim"], info["action_dim"], args)
            # Actor k's environments: the trainer's seed for the first, others apart.
            self.rollout = Rollout(args, per, args.seed + 1_000_003 * k)

        def reset(self, iteration: int) -> None:
            self.rollout.reset(iteration)

        def collect(self, weights: dict) -> dict:
            self.agent.load_state_dict(weights)
            return self.rollout.collect(self.agent)

    # Idle OpenMP threads of an actor must not spin while the learner updates (as in this process).
    opts = {"num_cpus": args.ray_actor_cpus, "scheduling_strategy": "SPREAD",
            "runtime_env": {"env_vars": {"OMP_WAIT_POLICY": "PASSIVE"}}}
    actors = [RolloutActor.options(**opts).remote(args, k) for k in range(args.ray_actors)]

    def reset(iteration: int) -> None:
        ray.get([a.reset.remote(iteration) for a in actors])

    def collect(agent: Agent) -> dict:
        weights = ray.put({k: v.detach().clone() for k, v in agent.state_dict().items()})
        parts = ray.get([a.collect.remote(weights) for a in actors])
        out = {k: np.concatenate([p[k] for p in parts], axis=1) for k in parts[0]
               if k not in ("eps", "t_sim", "t_inf", "last_val")}
        out["last_val"] = np.concatenate([p["last_val"] for p in parts])
        out["eps"] = [{**e, "env": e["env"] + k * per} for k, p in enumerate(parts) for e in p["eps"]]
        out["eps"].sort(key=lambda e: e["t"])
        out["t_sim"] = max(p["t_sim"] for p in parts)
        out["t_inf"] = max(p["t_inf"] for p in parts)
        return out

    return reset, collect


def train(args: Args) -> dict:

    torch.set_num_threads(args.torch_threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)
    run = Path(args.run_dir) / args.exp_name
    (run / "checkpoints").mkdir(parents=True, exist_ok=True)

    if args.ray:
        from ftc_env import task_info

        info = task_info(reward=args.reward, task=args.task or None, history_frames=args.history_frames)
    else:
        local = Rollout(args, args.num_envs, args.seed)
        info = local.info
    obs_dim, act_dim, priv_dim = info["obs_dim"], info["action_dim"], info["privileged_dim"]
    term_names = info["reward_terms"]
    agent = Agent(obs_dim, priv_dim, act_dim, args)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    ret_scaler = ReturnScaler(args.num_envs, args.gamma)
    state = {"iteration": 0, "global_step": 0, "lr": args.learning_rate, "wall_s": 0.0, "best_success": -1.0}
    if args.init_from:
        agent.load_state_dict(torch.load(args.init_from, weights_only=False)["agent"])
    if args.resume:
        ck = torch.load(args.resume, weights_only=False)
        agent.load_state_dict(ck["agent"])
        optimizer.load_state_dict(ck["optimizer"])
        ret_scaler.rms.load_state_dict(ck["ret_rms"])
        state = ck["state"]
        torch.set_rng_state(ck["torch_rng"])
    state.setdefault("command", command_line(args))
    # The code this run trains with is the tree at its start: taken now, not at export (a tree edited
    # while it trained would stamp a commit it did not run). A resumed run keeps its first commit.
    state.setdefault("git_commit", git_commit())
    for g in optimizer.param_groups:
        g["lr"] = state["lr"]
    (run / "args.json").write_text(json.dumps(dataclasses.asdict(args), indent=2))
    logger = Logger(run, resume=bool(args.resume))
    ros = RosBridge(args) if args.ros else None
    shuffle = torch.Generator().manual_seed(args.seed + 1_000_003 * state["iteration"])

    if args.ray:
        reset_rollouts, collect = ray_rollouts(args, info)
    else:
        reset_rollouts, collect = local.reset, local.collect
    reset_rollouts(state["iteration"])
    T, N = args.num_steps, args.num_envs
    batch = T * N
    b_rew = np.zeros((T, N), np.float32)

    iters_total = max(1, args.total_timesteps // batch)
    start_iter = state["iteration"]
    wall0 = time.perf_counter() - state["wall_s"]
    window: list[dict] = []
    bar = None
    if args.progress_bar:
        from tqdm import tqdm

        bar = tqdm(total=iters_total * batch, initial=state["global_step"], unit="step", unit_scale=True,
                   dynamic_ncols=True, smoothing=0.1)
    best_path, final = run / "checkpoints" / "best.pt", {}
    stop = {"now": False}  # SIGTERM / SIGINT: finish the iteration, then save and export as at the end
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.update(now=True))
    for iteration in range(start_iter, iters_total):
        t_it = time.perf_counter()
        # ---- rollout (here, or on the Ray actors)
        torch.set_num_threads(args.rollout_threads)
        r = collect(agent)
        b_obs, b_priv, b_act, b_logp = r["obs"], r["priv"], r["act"], r["logp"]
        b_val, b_next_val, b_done, b_term, b_terms = r["val"], r["next_val"], r["done"], r["term"], r["terms"]
        eps = [{k: v for k, v in e.items() if k != "t"} for e in r["eps"]]
        t_sim, t_inf = r["t_sim"], r["t_inf"]
        t0 = time.perf_counter()
        for t in range(T):  # the running return's scale, step by step as the episodes ran
            b_rew[t] = ret_scaler(r["rew"][t], b_done[t] > 0) if args.norm_returns else r["rew"][t]
        last_val = r["last_val"]
        nv = np.concatenate([b_val[1:], last_val[None]], 0)
        next_values = np.where(b_done > 0, b_next_val, nv)
        adv, ret = compute_gae(b_rew, b_val, next_values, b_done, b_term, args.gamma, args.gae_lambda)
        t_inf += time.perf_counter() - t0

        # ---- update
        t_up0 = time.perf_counter()
        torch.set_num_threads(args.torch_threads)
        f_obs = torch.from_numpy(b_obs.reshape(batch, obs_dim))
        f_priv = torch.from_numpy(b_priv.reshape(batch, priv_dim))
        f_act = torch.from_numpy(b_act.reshape(batch, act_dim))
        f_logp = torch.from_numpy(b_logp.reshape(batch))
        f_adv = torch.from_numpy(adv.reshape(batch))
        f_ret = torch.from_numpy(ret.reshape(batch))
        mb = min(args.minibatch_size, batch)
        clipfracs, kls, pg_losses, v_losses, ents = [], [], [], [], []
        for _epoch in range(args.update_epochs):
            perm = torch.randperm(batch, generator=shuffle)
            epoch_kls = []
            for s in range(0, batch - mb + 1, mb):
                i = perm[s:s + mb]
                dist = agent.dist(f_obs[i])
                newlogp = dist.log_prob(f_act[i]).sum(-1)
                entropy = dist.entropy().sum(-1).mean()
                logratio = newlogp - f_logp[i]
                ratio = logratio.exp()
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - logratio).mean()
                    clipfracs.append(((ratio - 1.0).abs() > args.clip_coef).float().mean().item())
                a = f_adv[i]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((agent.value(f_obs[i], f_priv[i]) - f_ret[i]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
                epoch_kls.append(approx_kl.item())
                pg_losses.append(pg_loss.item())
                v_losses.append(v_loss.item())
                ents.append(entropy.item())
            kls += epoch_kls
            if args.kl_target > 0:  # KL-adaptive learning rate (skrl's KLAdaptiveLR), once per epoch
                kl = float(np.mean(epoch_kls))
                if kl > 2.0 * args.kl_target:
                    state["lr"] = max(args.lr_min, state["lr"] / 1.5)
                elif kl < 0.5 * args.kl_target:
                    state["lr"] = min(args.lr_max, state["lr"] * 1.5)
                for g in optimizer.param_groups:
                    g["lr"] = state["lr"]
        if agent.obs_rms is not None:  # new statistics for the next rollout (fixed within one)
            agent.obs_rms.update(torch.from_numpy(b_obs))
        t_up = time.perf_counter() - t_up0

        # ---- bookkeeping
        state["iteration"] = iteration + 1
        state["global_step"] += batch
        state["wall_s"] = time.perf_counter() - wall0
        t_total = time.perf_counter() - t_it
        window = (window + eps)
        while len(window) > 1 and sum(e["env"].size for e in window[1:]) >= args.best_window:
            window.pop(0)
        win = episode_summary(window)
        row = {"iteration": iteration + 1, "global_step": state["global_step"]}
        row.update({f"reward/{k}": float(b_terms[..., j].mean()) for j, k in enumerate(term_names)})
        row.update(episode_summary(eps))
        row["window/success_rate"] = win["episode/success_rate"]
        row["window/success_strict_rate"] = win["episode/success_strict_rate"]
        row["window/return"] = win["episode/return"]
        row["window/drawer_travel_m"] = win["episode/drawer_travel_m"]
        row["window/grasp_fraction"] = win["episode/grasp_fraction"]
        row["window/completion_time_s"] = win["episode/completion_time_s"]
        row.update({
            "loss/policy": float(np.mean(pg_losses)), "loss/value": float(np.mean(v_losses)),
            "loss/entropy": float(np.mean(ents)), "loss/approx_kl": float(np.mean(kls)),
            "loss/clipfrac": float(np.mean(clipfracs)),
            "loss/explained_variance": explained_variance(b_val.ravel(), ret.ravel()),
            "policy/lr": state["lr"], "policy/action_std": float(agent.log_std.detach().exp().mean()),
            "time/sps": batch / t_total, "time/sim_s": t_sim, "time/inference_s": t_inf, "time/update_s": t_up,
            "time/sim_frac": t_sim / t_total, "time/inference_frac": t_inf / t_total,
            "time/update_frac": t_up / t_total, "time/wall_s": state["wall_s"],
        })
        logger.write(row)
        if ros is not None:
            ros.publish(row)
        ws = win["episode/success_rate"]
        n_win = sum(e["env"].size for e in window)
        key = best_key(win)
        best = state.setdefault("best_key", [-1.0, state["best_success"], -1.0, -math.inf])  # older checkpoints
        if len(best) == 3:  # a checkpoint from before the strict rate led the key
            best = state["best_key"] = [-1.0, *best]
        if n_win >= args.best_window and not math.isnan(ws) and key > best:
            state["best_success"], state["best_key"] = ws, key
            save_checkpoint(best_path, agent, optimizer, ret_scaler, state, args, info)
            if ros is not None:
                p = run / "best.onnx"
                export_onnx(agent.actor, p, policy_contract(args, info, trained_with(args, state)), obs_dim)
                ros.swap(p)
        if (iteration + 1) % 5 == 0 or iteration + 1 == iters_total:
            save_checkpoint(run / "checkpoints" / "latest.pt", agent, optimizer, ret_scaler, state, args, info)
        if (iteration + 1) % args.checkpoint_every == 0:
            save_checkpoint(run / "checkpoints" / f"ckpt_{iteration + 1:05d}.pt", agent, optimizer, ret_scaler,
                            state, args, info)
        if bar is not None:
            bar.update(batch)
            bar.set_postfix(succ=f"{ws:.2f}", grasp=f"{win['episode/grasp_fraction']:.2f}",
                            sps=f"{row['time/sps']:.0f}", kl=f"{row['loss/approx_kl']:.4f}", lr=f"{state['lr']:.1e}")
        elif (iteration + 1) % 10 == 0 or args.smoke:
            print(f"it {iteration + 1} step {state['global_step']} succ {ws:.3f} "
                  f"strict {win['episode/success_strict_rate']:.3f} "
                  f"grasp {win['episode/grasp_fraction']:.2f} sps {row['time/sps']:.0f} "
                  f"sim {row['time/sim_frac']:.2f} inf {row['time/inference_frac']:.2f} "
                  f"upd {row['time/update_frac']:.2f} wall {state['wall_s']:.0f}s", flush=True)
        final = row
        if stop["now"] or (args.max_minutes > 0 and state["wall_s"] > 60 * args.max_minutes):
            break
    if bar is not None:
        bar.close()
    save_checkpoint(run / "checkpoints" / "latest.pt", agent, optimizer, ret_scaler, state, args, info)
    err = export_onnx(agent.actor, run / "policy.onnx", policy_contract(args, info, trained_with(args, state)), obs_dim)
    if best_path.exists():
        best = build_agent_from_checkpoint(torch.load(best_path, weights_only=False))
        best_state = torch.load(best_path, weights_only=False)["state"]
        export_onnx(best.actor, run / "best.onnx", policy_contract(args, info, trained_with(args, best_state)), obs_dim)
    plot_rewards(logger.csv_path, run / "rewards.png")
    logger.close()
    if ros is not None:
        ros.close()
    print(f"done: {state['global_step']} steps in {state['wall_s']:.0f} s; onnx max |ort - torch| = {err:.2e}; "
          f"outputs in {run}")
    return final


def export_checkpoint(ckpt_path: str, onnx_path: str) -> float:
    """Exports a checkpoint's deterministic actor with its contract (see export_onnx)."""
    ck = torch.load(ckpt_path, weights_only=False)
    agent = build_agent_from_checkpoint(ck)
    args = Args(**{k: v for k, v in ck["args"].items() if k in {f.name for f in dataclasses.fields(Args)}})
    meta = policy_contract(args, ck["info"], trained_with(args, ck["state"]))
    return export_onnx(agent.actor, Path(onnx_path), meta, ck["info"]["obs_dim"])


def trained_with(args: Args, state: dict) -> dict:
    return {"reward": args.reward, "faults": args.faults, "action_interface": args.action_interface,
            "env_steps": int(state["global_step"]),
            "iterations": int(state["iteration"]), "seed": args.seed, "num_envs": args.num_envs,
            "git_commit": state.get("git_commit") or git_commit(), "wall_s": round(float(state["wall_s"]), 1),
            "command": state.get("command") or command_line(args)}


def command_line(args: Args) -> str:
    """The ppo.py command that reproduces `args` (the flags that differ from the defaults)."""
    parts = ["python", "training/ppo.py"]
    for f in dataclasses.fields(Args):
        v = getattr(args, f.name)
        same = v == f.default or (isinstance(v, float) and math.isnan(v) and math.isnan(f.default))
        if not same and f.name not in ("resume", "run_dir"):
            flag = "--" + f.name.replace("_", "-")
            parts += [flag] if v is True else [f"--no-{flag[2:]}"] if v is False else [flag, str(v)]
    return " ".join(parts)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "export":  # python training/ppo.py export CKPT OUT.onnx
        print(f"exported; max |ort - torch| = {export_checkpoint(sys.argv[2], sys.argv[3]):.2e}")
    else:
        train(parse_args())
