"""Training throughput: env steps per second while SB3 trains, per algorithm, and the env's
share of it.

For each algorithm a short run of ``agents.train.train`` (the code ``toe-walker train`` and
``compare`` run: hyperparameters from ``agents/hyperparams/<algo>.yml``, one torch thread,
the YAML's ``n_envs`` in a ``DummyVecEnv``, VecNormalize as configured) trains on
``ToeWalkerPlanar-v0`` in a temporary run directory, with one checkpoint (at the end) so
checkpoint writing does not count. Its throughput is ``num_timesteps / wall time`` (setup
included: a fraction of a second; the compiled physics is loaded by a warm-up first).

Right after, in the same process, the same vector env (same ``n_envs``, env kwargs and
VecNormalize) is stepped with seeded uniform random actions for as many env steps: its
throughput is the env-only rate, and the env's share of training is
``(num_timesteps / env-only rate) / training wall time``. The rest is the learner (forward
passes for actions, gradient updates, replay-buffer or rollout-buffer bookkeeping).

SAC and TD3 collect ``learning_starts`` steps (1000 in the YAML) with random actions before
their first update; ``--steps-off-policy`` should be several times that (default 4000) for
the figure to reflect training. The process is single-threaded (``torch.set_num_threads(1)``;
``--cpu N`` pins it to one core).

Usage::

    python benchmarks/bench_training.py [--algos ppo sac td3] [--steps-ppo 8192]
        [--steps-off-policy 4000] [--n-envs N] [--cpu 0]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import cast

import numpy as np

ENV = "ToeWalkerPlanar-v0"


def env_only_rate(algo: str, n_envs: int | None, n_steps: int, seed: int = 0) -> float:
    """Env steps/s of the vector env ``algo``'s training uses, stepped with random actions."""
    import gymnasium as gym
    from gymnasium import spaces
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import toe_env  # noqa: F401
    from agents.train import load_hyperparams, prepare

    probe = gym.make(ENV)
    n_actions = int(cast(spaces.Box, probe.action_space).shape[0])
    probe.close()
    hp = load_hyperparams(algo, ENV)
    if n_envs is not None:
        hp["n_envs"] = n_envs
    prep = prepare(hp, algo, n_actions)
    venv = make_vec_env(ENV, n_envs=prep.n_envs, seed=seed, env_kwargs=prep.env_kwargs,
                        vec_env_cls=DummyVecEnv)
    if prep.normalize is not None:
        venv = VecNormalize(venv, **prep.normalize)
    rng = np.random.default_rng(seed)
    n_calls = max(n_steps // prep.n_envs, 1)
    actions = rng.uniform(-1.0, 1.0, (n_calls, prep.n_envs, n_actions)).astype(np.float32)
    venv.reset()
    t0 = time.perf_counter()
    for a in actions:
        venv.step(a)
    dt = time.perf_counter() - t0
    venv.close()
    return n_calls * prep.n_envs / dt


def train_rate(algo: str, n_steps: int, n_envs: int | None, seed: int = 0):
    """(num_timesteps, wall seconds, n_envs) of a short training run."""
    from agents.train import read_run_config, train

    with tempfile.TemporaryDirectory() as tmp:
        rd = Path(tmp) / algo
        t0 = time.perf_counter()
        res = train(ENV, algo, run_dir=rd, n_timesteps=n_steps, seed=seed, n_envs=n_envs,
                    checkpoint_freq=10 * n_steps, progress=False)
        dt = time.perf_counter() - t0
        used_envs = int(read_run_config(rd)["n_envs"])
    return res.num_timesteps, dt, used_envs


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--algos", nargs="+", default=["ppo", "sac", "td3"],
                    choices=["ppo", "sac", "td3"])
    ap.add_argument("--steps-ppo", type=int, default=8192, help="PPO env steps (default 8192)")
    ap.add_argument("--steps-off-policy", type=int, default=4000,
                    help="SAC/TD3 env steps (default 4000; learning starts at 1000)")
    ap.add_argument("--n-envs", type=int, default=None,
                    help="override the YAML's n_envs (default: the YAML's)")
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    args = ap.parse_args(argv)
    for flag, v in (("--steps-ppo", args.steps_ppo), ("--steps-off-policy", args.steps_off_policy),
                    ("--n-envs", args.n_envs)):
        if v is not None and v < 1:
            ap.error(f"{flag} must be a positive integer, got {v}")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    import torch

    torch.set_num_threads(1)
    print(f"{ENV}, 1 torch thread, load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")
    print(f"{'algo':5} {'n_envs':>6} {'steps':>6} {'train s':>8} {'train steps/s':>14} "
          f"{'env-only steps/s':>17} {'env share':>10}")
    env_only_rate(args.algos[0], args.n_envs, 200)  # warm-up: loads the compiled physics
    for algo in args.algos:
        n = args.steps_ppo if algo == "ppo" else args.steps_off_policy
        done, dt, n_envs = train_rate(algo, n, args.n_envs)
        env_rate = env_only_rate(algo, args.n_envs, done)
        share = (done / env_rate) / dt
        print(f"{algo:5} {n_envs:6d} {done:6d} {dt:8.1f} {done / dt:14.0f} {env_rate:17.0f} "
              f"{100 * share:9.1f}%", flush=True)


if __name__ == "__main__":
    main()
