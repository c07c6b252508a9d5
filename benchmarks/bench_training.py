"""Training throughput: env steps per second while SB3 trains, per algorithm, against a
baseline measured in the same run, and the env's share of each.

For each algorithm a short run of ``agents.train.train`` (the code ``toe-walker train`` and
``compare`` run: hyperparameters from ``agents/hyperparams/<algo>.yml``, one torch thread,
the YAML's ``n_envs`` in a ``DummyVecEnv``, VecNormalize as configured) trains in a
temporary run directory, with one checkpoint (at the end) so checkpoint writing does not
count. Its throughput is ``num_timesteps / wall time`` (setup included: a fraction of a
second; the compiled physics is loaded by a warm-up first).

The baseline is the same run with the hyperparameters of :data:`BASELINES` over the
shipped ones (the settings before the training-speed defaults of docs/agents.md), run
right before it in the same process, so both see the same machine load; an algorithm
without a baseline entry gets none (its defaults did not change). The load average is
printed before and after: the two cores of this machine are often shared, and every
figure scales with the share of a core the process gets.

Right after each training run the same vector env (same ``n_envs``, env kwargs and
VecNormalize) is stepped with seeded uniform random actions for as many env steps: its
throughput is the env-only rate, and the env's share of training is
``(num_timesteps / env-only rate) / training wall time``. The rest is the learner (forward
passes for actions, gradient updates, replay-buffer or rollout-buffer bookkeeping).

SAC and TD3 collect ``learning_starts`` steps (1000 in the YAML) with random actions before
their first update; ``--steps-off-policy`` should be several times that (default 4000) for
the figure to reflect training. ``--cpu N`` pins the process to one core.

Usage::

    python benchmarks/bench_training.py [--env ToeWalkerPlanar-v1] [--algos ppo sac td3]
        [--steps-ppo 16384] [--steps-off-policy 4000] [--cpu 0]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import cast

import numpy as np
import yaml

#: Hyperparameters over the shipped ones that make each algorithm's baseline: PPO's
#: defaults before the training-speed change (4 envs x 256 steps per rollout, minibatches
#: of 64: twice the gradient steps per env step, and a policy forward pass per 4 env steps).
BASELINES: dict[str, dict] = {
    "ppo": {"n_envs": 4, "n_steps": 256, "batch_size": 64},
}


def _conf_file(algo: str, env_id: str, overrides: dict, folder: Path) -> Path:
    """A hyperparameter YAML for ``env_id`` only: the shipped entry with ``overrides``."""
    from agents.train import load_hyperparams

    hp = {**load_hyperparams(algo, env_id), **overrides}
    path = folder / f"{algo}.yml"
    path.write_text(yaml.safe_dump({env_id: hp}))
    return path


def env_only_rate(env_id: str, algo: str, conf_file: Path, n_steps: int, seed: int = 0) -> float:
    """Env steps/s of the vector env ``algo``'s training uses, stepped with random actions."""
    import gymnasium as gym
    from gymnasium import spaces
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import toe_env  # noqa: F401
    from agents.train import load_hyperparams, prepare

    probe = gym.make(env_id)
    n_actions = int(cast(spaces.Box, probe.action_space).shape[0])
    probe.close()
    prep = prepare(load_hyperparams(algo, env_id, conf_file), algo, n_actions)
    venv = make_vec_env(env_id, n_envs=prep.n_envs, seed=seed, env_kwargs=prep.env_kwargs,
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


def measure(env_id: str, algo: str, n_steps: int, overrides: dict, seed: int = 0) -> dict:
    """One training run of ``n_steps`` with ``overrides`` over the shipped hyperparameters:
    n_envs, timesteps, wall seconds, train and env-only steps/s, the env's share."""
    from agents.rundir import read_run_config
    from agents.train import train

    with tempfile.TemporaryDirectory() as tmp:
        conf = _conf_file(algo, env_id, overrides, Path(tmp))
        rd = Path(tmp) / "run"
        t0 = time.perf_counter()
        res = train(env_id, algo, run_dir=rd, n_timesteps=n_steps, seed=seed, conf_file=conf,
                    checkpoint_freq=10 * n_steps, progress=False)
        dt = time.perf_counter() - t0
        n_envs = int(read_run_config(rd)["n_envs"])
        env_rate = env_only_rate(env_id, algo, conf, res.num_timesteps, seed)
    done = res.num_timesteps
    return {"n_envs": n_envs, "steps": done, "seconds": dt, "rate": done / dt,
            "env_rate": env_rate, "share": (done / env_rate) / dt}


def _row(algo: str, label: str, m: dict, speedup: str) -> str:
    return (f"{algo:6} {label:9} {m['n_envs']:6d} {m['steps']:6d} {m['seconds']:8.1f} "
            f"{m['rate']:14.0f} {m['env_rate']:17.0f} {100 * m['share']:9.1f}% {speedup:>8}")


def main(argv=None) -> None:
    from agents.rundir import ALGO_NAMES

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default="ToeWalkerPlanar-v1",
                    choices=("ToeWalker-v1", "ToeWalkerToeOnly-v1", "ToeWalkerPlanar-v1"),
                    help="env id (default %(default)s)")
    ap.add_argument("--algos", nargs="+", default=["ppo", "sac", "td3"], choices=ALGO_NAMES)
    ap.add_argument("--steps-ppo", type=int, default=16384,
                    help="PPO and ARS env steps (default 16384: 8 PPO rollouts)")
    ap.add_argument("--steps-off-policy", type=int, default=4000,
                    help="off-policy env steps (default 4000; learning starts at 1000)")
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    args = ap.parse_args(argv)
    for flag, v in (("--steps-ppo", args.steps_ppo), ("--steps-off-policy", args.steps_off_policy)):
        if v < 1:
            ap.error(f"{flag} must be a positive integer, got {v}")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    print(f"{args.env}, 1 torch thread, load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")
    print(f"{'algo':6} {'setting':9} {'n_envs':>6} {'steps':>6} {'train s':>8} "
          f"{'train steps/s':>14} {'env-only steps/s':>17} {'env share':>10} {'speed-up':>8}")
    measure(args.env, "ppo", 512, {"n_envs": 1, "n_steps": 256, "batch_size": 64})  # warm-up
    for algo in args.algos:
        n = args.steps_ppo if algo in ("ppo", "ars") else args.steps_off_policy
        base = None
        if algo in BASELINES:
            base = measure(args.env, algo, n, BASELINES[algo])
            print(_row(algo, "baseline", base, "1.00x"), flush=True)
        shipped = measure(args.env, algo, n, {})
        speedup = f"{shipped['rate'] / base['rate']:.2f}x" if base else "-"
        print(_row(algo, "shipped", shipped, speedup), flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.1f}; baseline: "
          + "; ".join(f"{a} {o}" for a, o in BASELINES.items() if a in args.algos))


if __name__ == "__main__":
    main()
