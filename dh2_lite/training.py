"""The training loop: collect episodes, update, evaluate, log, checkpoint, repeat.

One *cycle* collects ``episodes_per_cycle`` episodes (one per environment,
stepped side by side so the actor runs on a batch), stores them, and makes
``updates_per_cycle`` gradient updates. Every ``cycles_per_epoch`` cycles the
deterministic policy is tested on ``eval_episodes`` fixed episodes and one row
is logged. The loop stops at a wall-clock budget (``seconds``), a step budget
(``steps``), or once the test success reaches ``target_success``; budgets
count the whole run, so a resumed run continues towards the same totals.
"""
from __future__ import annotations

import csv
import io
import json
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from dh2_lite.agent import DDPGAgent
from dh2_lite.checkpoint import atomic_write_bytes, load_checkpoint, load_torch, save_checkpoint, save_torch
from dh2_lite.config import ALGORITHMS, TrainConfig
from dh2_lite.demo_buffer import DemoBuffer, mix_batches
from dh2_lite.envs import EnvDimensions, env_dimensions, make_env
from dh2_lite.errors import UserError
from dh2_lite.evaluation import evaluate
from dh2_lite.exploration import explore, linear_epsilon
from dh2_lite.her import HerSampler
from dh2_lite.replay_buffer import EpisodeReplayBuffer
from dh2_lite.toy_envs import BitFlippingEnv

CHECKPOINT_SECONDS = 60.0
"""The replay buffer can be tens of MB, so full checkpoints are written at most this often (and at the end)."""

EVAL_SEED = 1_000_000
"""Test episodes use seeds EVAL_SEED, EVAL_SEED + 1, ...: the same start states at every evaluation."""


def make_task_env(env_id: str, render_mode: str | None = None, width: int = 480, height: int = 480):
    """A Fetch task (``dh2_lite.envs.make_env``) or ``BitFlipping-N``, the N-bit toy."""
    match = re.fullmatch(r"BitFlipping-(\d+)", env_id)
    if match:
        return BitFlippingEnv(int(match.group(1)))
    return make_env(env_id, render_mode=render_mode, width=width, height=height)


def default_device() -> str:
    """CUDA when present, the CPU otherwise."""
    return "cuda" if torch.cuda.is_available() else "cpu"


def collect_episodes(envs: list, agent: DDPGAgent, seeds: list[int], noise_std: float, random_eps: float, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Run one exploring episode in each env, side by side.

    Returns:
        episodes: ``observation``/``achieved_goal``/``desired_goal`` (N, T + 1, dim)
            and ``action`` (N, T, A), float32, the layout the buffers store.
        success: (N,) the env's ``is_success`` at the last step.
    """
    horizon = env_dimensions(envs[0]).horizon
    first = [env.reset(seed=seed)[0] for env, seed in zip(envs, seeds)]
    trajectory = {key: [np.stack([o[key] for o in first])] for key in ("observation", "achieved_goal", "desired_goal")}
    actions, success = [], np.zeros(len(envs))
    for _ in range(horizon):
        current = {key: values[-1] for key, values in trajectory.items()}
        action = explore(agent.policy_action(current["observation"], current["desired_goal"]), noise_std, random_eps, rng)
        steps = [env.step(a) for env, a in zip(envs, action)]
        for key in trajectory:
            trajectory[key].append(np.stack([step[0][key] for step in steps]))
        actions.append(action)
        success = np.array([float(step[4].get("is_success", 0.0)) for step in steps])
    episodes = {key: np.stack(values, axis=1).astype(np.float32) for key, values in trajectory.items()}
    episodes["action"] = np.stack(actions, axis=1)
    return episodes, success


@dataclass
class TrainResult:
    """What ``train`` returns: the evaluation rows, the trained agent and why it stopped."""

    history: list[dict]
    agent: DDPGAgent
    out_dir: Path | None
    stopped_because: str
    metadata: dict = field(default_factory=dict)


def _check_arguments(env_id: str, algo: str, demos, seconds, steps, target_success) -> None:
    if algo not in ALGORITHMS:
        raise UserError(f"unknown algorithm '{algo}'; choose one of: {', '.join(ALGORITHMS)}")
    if algo == "dh2" and demos is None:
        raise UserError("--algo dh2 learns from demonstrations: pass --demos FILE (record one with python -m dh2_lite demos --env ENV --episodes 100 --out FILE)")
    if algo != "dh2" and demos is not None:
        raise UserError(f"--demos is only used by --algo dh2, not {algo}; drop --demos or use --algo dh2")
    if seconds is None and steps is None and target_success is None:
        raise UserError("give a budget: --seconds S, --steps N or --target-success X")
    if target_success is not None and not 0 < target_success <= 1:
        raise UserError(f"--target-success must be in (0, 1], got {target_success}")


def _load_demo_buffer(demos, env_id: str, dimensions: EnvDimensions, sampler: HerSampler) -> DemoBuffer:
    from dh2_lite.demo_file import Demonstrations, load_demonstrations

    if not isinstance(demos, Demonstrations):
        demos = load_demonstrations(demos, env_id=env_id, dimensions=dimensions)
    elif demos.env_id != env_id:
        raise UserError(f"demonstrations were recorded on {demos.env_id} but you are training {env_id}; record demos for {env_id}")
    return DemoBuffer(demos.episodes(), sampler)


def _write_metrics(out_dir: Path, history: list[dict]) -> None:
    """metrics.jsonl (one JSON row per evaluation) and metrics.csv, both rewritten atomically."""
    atomic_write_bytes(out_dir / "metrics.jsonl", "".join(json.dumps(row) + "\n" for row in history).encode())
    text = io.StringIO()
    if history:
        writer = csv.DictWriter(text, fieldnames=list(history[0]))
        writer.writeheader()
        writer.writerows(history)
    atomic_write_bytes(out_dir / "metrics.csv", text.getvalue().encode())


def train(
    env_id: str,
    algo: str,
    config: TrainConfig,
    out_dir: str | Path | None = None,
    *,
    seconds: float | None = None,
    steps: int | None = None,
    target_success: float | None = None,
    seed: int = 0,
    demos=None,
    resume: bool = False,
    progress: bool = True,
    device: str | None = None,
) -> TrainResult:
    """Train ``algo`` (``ddpg``, ``ddpg_her`` or ``dh2``) on ``env_id``.

    Args:
        env_id: a Fetch task id or ``BitFlipping-N``.
        config: hyperparameters; on ``resume`` the checkpoint's own config is used.
        out_dir: where ``checkpoint.pt``, ``replay_buffer.pt`` and metrics go
            (None: nothing is written, for notebooks and tests).
        seconds, steps, target_success: stop at whichever comes first.
        demos: a demonstration file path or ``Demonstrations`` (``dh2`` only).
        resume: continue the run saved in ``out_dir``.
    """
    _check_arguments(env_id, algo, demos, seconds, steps, target_success)
    out_dir = Path(out_dir) if out_dir is not None else None
    checkpoint_path = out_dir / "checkpoint.pt" if out_dir else None
    saved = None
    if checkpoint_path is not None and checkpoint_path.exists():
        if not resume:
            raise UserError(f"{out_dir} already holds a run; pass --resume to continue it, or choose another --out (nothing was overwritten)")
        saved = load_checkpoint(checkpoint_path)
        metadata = saved[1]
        if metadata["env_id"] != env_id or metadata["algo"] != algo:
            raise UserError(f"{checkpoint_path} is a {metadata['algo']} run on {metadata['env_id']}, not {algo} on {env_id}; resume it with those, or choose another --out")
        config = TrainConfig.from_dict(metadata["config"])
    config.validate()

    torch.manual_seed(seed)
    torch.set_num_threads(config.torch_threads)
    rng = np.random.default_rng(seed)
    envs = [make_task_env(env_id) for _ in range(config.episodes_per_cycle)]
    eval_env = make_task_env(env_id)
    dimensions = env_dimensions(envs[0])
    reward_function = envs[0].unwrapped.compute_reward
    her_k = 0.0 if algo == "ddpg" else config.her_k
    sampler = HerSampler(reward_function, config.her_strategy, her_k)
    buffer = EpisodeReplayBuffer(config.buffer_size, dimensions.observation_dim, dimensions.goal_dim, dimensions.action_dim, dimensions.horizon, sampler)
    demo_buffer = None
    if algo == "dh2":
        demo_sampler = HerSampler(reward_function, config.her_strategy, config.her_k if config.demo_her else 0.0)
        demo_buffer = _load_demo_buffer(demos, env_id, dimensions, demo_sampler)
    agent = DDPGAgent(dimensions, config, device or default_device())

    history: list[dict] = []
    env_steps = episodes_done = 0
    wall_before = 0.0
    if saved is not None:
        agent_state, metadata = saved
        agent.load_state_dict(agent_state)
        history = metadata["history"]
        env_steps, episodes_done, wall_before = metadata["env_steps"], metadata["episodes"], metadata["wall_seconds"]
        rng.bit_generator.state = metadata["numpy_rng"]
        torch.set_rng_state(agent_state["torch_rng"])
        buffer_state = load_torch(out_dir / "replay_buffer.pt", what="replay buffer")
        buffer.load_state_dict({key: value.numpy() if isinstance(value, torch.Tensor) else value for key, value in buffer_state.items()})
    elif demo_buffer is not None:
        agent.update_normalizers(demo_buffer.storage)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)

    def metadata_now() -> dict:
        return {
            "env_id": env_id, "algo": algo, "seed": seed, "config": config.to_dict(), "dimensions": vars(dimensions),
            "history": history, "env_steps": env_steps, "episodes": episodes_done, "wall_seconds": wall_seconds(),
            "numpy_rng": rng.bit_generator.state,
        }

    def save_everything() -> None:
        if out_dir is None:
            return
        save_torch(buffer.state_dict_tensors(), out_dir / "replay_buffer.pt")
        save_checkpoint(checkpoint_path, {**agent.state_dict(), "torch_rng": torch.get_rng_state()}, metadata_now())

    start = time.perf_counter()

    def wall_seconds() -> float:
        return wall_before + time.perf_counter() - start

    def budget_left() -> str | None:
        if seconds is not None and wall_seconds() >= seconds:
            return "time budget"
        if steps is not None and env_steps >= steps:
            return "step budget"
        if target_success is not None and history and history[-1]["success_rate"] >= target_success:
            return "target success"
        return None

    bar = _progress_bar(progress, seconds, steps, env_steps, wall_before)
    last_save = time.perf_counter()
    stopped_because = budget_left()
    while stopped_because is None:
        epoch_logs, train_success = [], []
        for _ in range(config.cycles_per_epoch):
            epsilon = linear_epsilon(env_steps, config.random_eps_start, config.random_eps_end, config.random_eps_decay_steps)
            seeds = [int(s) for s in rng.integers(0, 2**31 - 1, size=len(envs))]
            episodes, success = collect_episodes(envs, agent, seeds, config.noise_std, epsilon, rng)
            buffer.add_episodes(episodes)
            agent.update_normalizers(episodes)
            env_steps += len(envs) * dimensions.horizon
            episodes_done += len(envs)
            train_success.extend(success)
            for _ in range(config.updates_per_cycle):
                batch = buffer.sample(config.batch_size, rng)
                is_demo = None
                if demo_buffer is not None:
                    batch, is_demo = mix_batches(batch, demo_buffer.sample(config.demo_batch_size, rng))
                epoch_logs.append(agent.update(batch, is_demo))
        result = evaluate(agent.act, eval_env, config.eval_episodes, EVAL_SEED)
        row = {
            "wall_seconds": round(wall_seconds(), 2),
            "env_steps": env_steps,
            "episodes": episodes_done,
            "updates": agent.updates,
            "success_rate": result["success_rate"],
            "train_success_rate": float(np.mean(train_success)),
            "epsilon": round(epsilon, 4),
        }
        for key in ("mean_q", "critic_loss", "actor_loss", "bc_loss"):
            row[key] = float(np.mean([log[key] for log in epoch_logs])) if epoch_logs else math.nan
        history.append(row)
        stopped_because = budget_left()
        if out_dir is not None:
            _write_metrics(out_dir, history)
            if stopped_because is not None or time.perf_counter() - last_save > CHECKPOINT_SECONDS:
                save_everything()
                last_save = time.perf_counter()
        _advance_bar(bar, row, seconds, steps)
    if bar is not None:
        bar.close()
    if out_dir is not None and not history:
        save_everything()
    return TrainResult(history, agent, out_dir, stopped_because, metadata_now())


def _progress_bar(progress: bool, seconds, steps, env_steps: int, wall_before: float):
    if not progress:
        return None
    from tqdm.auto import tqdm

    if steps is not None:
        return tqdm(total=steps, initial=env_steps, unit="step", desc="training")
    if seconds is not None:
        return tqdm(total=round(seconds), initial=round(wall_before), unit="s", desc="training")
    return tqdm(unit="epoch", desc="training")


def _advance_bar(bar, row: dict, seconds, steps) -> None:
    if bar is None:
        return
    if steps is not None:
        bar.update(max(0, min(row["env_steps"], steps) - bar.n))
    elif seconds is not None:
        bar.update(max(0, min(round(row["wall_seconds"]), round(seconds)) - bar.n))
    else:
        bar.update(1)
    bar.set_postfix(success=f"{row['success_rate']:.2f}", q=f"{row['mean_q']:.1f}")
