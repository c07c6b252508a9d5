"""Env steps per second through ``gym.make`` (wrappers included) against the raw step map.

For each scenario the raw loop calls ``Walker.step`` on exactly the states and heights the
env's physics sees (and nothing else), so the difference is the env's own cost: action
checks and scaling, observation, info, reward, the wrappers ``gym.make`` adds
(``PassiveEnvChecker``, ``OrderEnforcing``, ``TimeLimit``) and the resets.
The two loops alternate ``--repeats`` times, so that each pair sees the same machine
state; rates are the best of the repeats, the overhead is the median over the pairs of
``t_env / t_raw - 1`` (less sensitive to other load on the machine than the ratio of the
best rates), and the env's own cost per step is the median of ``(t_env - t_raw) / n``.
"in-run" is the share of the env loop's time spent outside ``Walker.step``, timed inside
the same run (free of run-to-run timing noise; it counts the resets as env time).
The process is single-threaded (the compiled step takes one core).

Scenarios:

- ``planar-gait``: ``ToeWalkerPlanar-v0`` on Garcia's gait at slope 0.009 rad, toe out of
  reach (action +1): every step is a full walking step, truncation every 100 steps.
- ``3d-paper``: ``ToeWalkerToeOnly-v0`` from the paper's initial state with the paper's
  toe; the walker falls in its second step, so a reset comes every two steps.

Usage::

    python benchmarks/bench_env.py [--steps 3000] [--repeats 5] [--cpu 0]
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)
from toe_env.analytic import PAPER_TOE_HEIGHT, Walker


def scenario(name: str):
    if name == "planar-gait":
        env = gym.make("ToeWalkerPlanar-v0")
        options = {"slope": 0.009}
        action = np.array([1.0], np.float32)
    else:
        env = gym.make("ToeWalkerToeOnly-v0")
        options = {"slope": env.unwrapped.slope_range[0]}
        lo, hi = env.unwrapped.params.toe_height_range()
        action = np.array([2 * (PAPER_TOE_HEIGHT - lo) / (hi - lo) - 1.0], np.float32)
    return env, options, action


def env_loop(env, options, action, n: int, split: list | None = None) -> float:
    """Wall time of ``n`` env steps (resets included). With ``split``, also appends the
    share of that time spent outside ``Walker.step`` (timed inside the same run)."""
    env.reset(seed=0, options=options)
    u = env.unwrapped
    inner = [0.0]
    walker_cls_step = type(u._walker).step

    def timed(self, *a, **k):
        t = time.perf_counter()
        try:
            return walker_cls_step(self, *a, **k)
        finally:
            inner[0] += time.perf_counter() - t

    if split is not None:
        type(u._walker).step = timed
    try:
        t0 = time.perf_counter()
        for _ in range(n):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset(options=options)
        wall = time.perf_counter() - t0
    finally:
        type(u._walker).step = walker_cls_step
    if split is not None:
        split.append((wall - inner[0]) / inner[0])
    return wall


def raw_inputs(env, options, action, n: int):
    """The (state, heights) sequence the env's physics sees, and the reset points."""
    u = env.unwrapped
    env.reset(seed=0, options=options)
    seq = []
    for _ in range(n):
        seq.append((u._state.copy(), u._heights))
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset(options=options)
    return u.params, options["slope"], seq


def raw_loop(params, slope, seq) -> float:
    walker = Walker(params, slope)
    t0 = time.perf_counter()
    for state, heights in seq:
        walker.step(state, heights)
    return time.perf_counter() - t0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    args = ap.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    print(f"{'scenario':<12} {'env steps/s':>12} {'raw steps/s':>12} {'overhead':>9} "
          f"{'env cost/step':>14} {'in-run':>9}")
    for name in ("planar-gait", "3d-paper"):
        env, options, action = scenario(name)
        params, slope, seq = raw_inputs(env, options, action, args.steps)
        env_loop(env, options, action, 50)  # warm up (numba compile is cached on disk)
        raw_loop(params, slope, seq[:50])
        t_env, t_raw, split = [], [], []
        for _ in range(args.repeats):
            t_env.append(env_loop(env, options, action, args.steps))
            t_raw.append(raw_loop(params, slope, seq))
            env_loop(env, options, action, args.steps, split)
        env_rate = args.steps / min(t_env)
        raw_rate = len(seq) / min(t_raw)
        te, tr = np.array(t_env), np.array(t_raw)
        overhead = float(np.median(te / tr - 1.0))
        cost_us = float(np.median(te - tr)) / args.steps * 1e6
        print(f"{name:<12} {env_rate:12.0f} {raw_rate:12.0f} {100 * overhead:8.1f}% "
              f"{cost_us:11.1f} us {100 * float(np.median(split)):9.1f}%")
        env.close()


if __name__ == "__main__":
    main()
