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
"vs kernel" compares the env with the compiled step map alone
(``toe_env.analytic.integrator.walk_step`` on the same inputs, offsets precomputed): the
env's cost and ``Walker.step``'s Python layer together.
The process is single-threaded (the compiled step takes one core).

Scenarios:

- ``planar-gait``: ``ToeWalkerPlanar-v0`` on Garcia's gait at slope 0.009 rad, toe out of
  reach (action +1): every step is a full walking step, truncation every 100 steps.
- ``planar-random``: ``ToeWalkerPlanar-v0`` on the same gait with seeded uniform random
  actions in [-1, 1], as in training: the toe height changes every step, the toe touches
  on some steps, and an episode ends at a fall or the step limit.
- ``3d-paper``: ``ToeWalkerToeOnly-v0`` from the paper's initial state with the paper's
  toe; the walker falls in its second step, so a reset comes every two steps (a worst
  case for the env's share: half the env calls are resets).
- ``planar-floor``: the ``planar-gait`` run through a stripped-down env made for the
  measurement only (``floor_envs.FloorEnv``: the same physics calls, action check and
  observation, but toe only, no pushes, no mid-stance decision, no reward options and
  constant info entries), made by ``gym.make`` with the same wrappers: roughly the least
  a Python env step over ``Walker.step`` costs, for comparison with ``planar-gait``.
- ``planar-core``: the same with ``floor_envs.CoreEnv``, which also moves the contact
  offsets, the kernel call and the observation into one compiled call and skips
  ``Walker.step`` altogether: roughly the least any Gymnasium env step costs over the
  compiled kernel. Only its "vs kernel" column is printed (against ``Walker.step`` it
  would only show what it skips).

Usage::

    python benchmarks/bench_env.py [--steps 3000] [--repeats 5] [--cpu 0] [--breakdown]
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)
from toe_env.analytic import PAPER_TOE_HEIGHT, Walker
from toe_env.analytic import simulator as sim
from toe_env.analytic.integrator import OUT_SIZE, no_record, walk_step
from toe_env.analytic.params import contact_offsets

import floor_envs  # the benchmark's own stripped-down envs (this folder)

SCENARIOS = ("planar-gait", "planar-random", "3d-paper", "planar-floor", "planar-core")
#: Scenarios whose env does not go through ``Walker.step``: only "vs kernel" applies.
NO_WALKER_STEP = ("planar-core",)


def scenario(name: str, n: int):
    """The env, its reset options and the ``n`` actions of the scenario."""
    if name in ("planar-gait", "planar-random", "planar-floor", "planar-core"):
        env_id = {"planar-floor": floor_envs.FLOOR_ID,
                  "planar-core": floor_envs.CORE_ID}.get(name, "ToeWalkerPlanar-v0")
        if env_id != "ToeWalkerPlanar-v0":
            floor_envs.check_against(env_id)  # same observations as the real env
        env = gym.make(env_id)
        options = {"slope": 0.009}
        if name != "planar-random":
            actions = np.ones((n, 1), np.float32)
        else:
            actions = np.random.default_rng(0).uniform(-1.0, 1.0, (n, 1)).astype(np.float32)
    else:
        env = gym.make("ToeWalkerToeOnly-v0")
        options = {"slope": env.unwrapped.slope_range[0]}
        lo, hi = env.unwrapped.params.toe_height_range()
        actions = np.full((n, 1), 2 * (PAPER_TOE_HEIGHT - lo) / (hi - lo) - 1.0, np.float32)
    return env, options, list(actions)


def env_loop(env, options, actions, split: list | None = None) -> float:
    """Wall time of ``len(actions)`` env steps (resets included). With ``split``, also
    appends the share of that time spent outside ``Walker.step`` (timed inside the same
    run)."""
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
        for action in actions:
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset(options=options)
        wall = time.perf_counter() - t0
    finally:
        type(u._walker).step = walker_cls_step
    if split is not None:
        split.append((wall - inner[0]) / inner[0] if inner[0] > 0 else float("nan"))
    return wall


def raw_inputs(env, options, actions):
    """The (state, heights) sequence the env's physics sees."""
    u = env.unwrapped
    env.reset(seed=0, options=options)
    seq = []
    for action in actions:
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


def kernel_inputs(params, slope, seq):
    """The compiled step map's arguments for each (state, heights) of ``seq``."""
    walker = Walker(params, slope)
    rec = (*no_record(), np.zeros(3))
    return [(state, walker.par, contact_offsets(params, heights), walker.rtol, walker.atol,
             *rec, np.empty(OUT_SIZE)) for state, heights in seq]


def kernel_loop(calls) -> float:
    t0 = time.perf_counter()
    for args in calls:
        walk_step(*args)
    return time.perf_counter() - t0


def breakdown(n: int, repeats: int) -> None:
    """Where a planar-gait env step's time goes, in µs per step (medians of ``repeats``):

    - the compiled kernel, timed inside the env loop and inside the raw loop;
    - ``Walker.step``'s Python layer, with the kernel replaced by a copy of a stored output;
    - the env's own Python through ``gym.make``, with ``Walker.step`` replaced by a stored
      result (warm caches: the same Python runs slower between real compiled steps).
    """
    env, options, actions = scenario("planar-gait", n)
    params, slope, seq = raw_inputs(env, options, actions)
    inner = [0.0]
    kernel = sim.walk_step

    def timed_kernel(*a):
        t = time.perf_counter()
        code = kernel(*a)
        inner[0] += time.perf_counter() - t
        return code

    rows = {"kernel in the env loop": [], "kernel in the raw loop": []}
    sim.walk_step = timed_kernel
    try:
        for _ in range(repeats):
            for key, run in (("kernel in the env loop", lambda: env_loop(env, options, actions)),
                             ("kernel in the raw loop", lambda: raw_loop(params, slope, seq))):
                inner[0] = 0.0
                run()
                rows[key].append(inner[0] / n)
    finally:
        sim.walk_step = kernel

    walker = Walker(params, slope)
    stored = np.empty(OUT_SIZE)
    state, heights = seq[0]
    kernel(state, walker.par, contact_offsets(params, heights), walker.rtol, walker.atol,
           *no_record(), np.zeros(3), stored)
    sim.walk_step = lambda *a: a[-1].__setitem__(slice(None), stored)
    try:
        rows["Walker.step Python layer"] = [
            _per_call(lambda: walker.step(state, heights), n) for _ in range(repeats)]
    finally:
        sim.walk_step = kernel

    result = walker.step(state, heights)
    real_step = sim.Walker.step
    sim.Walker.step = lambda self, *a, **k: result
    try:
        env.reset(seed=0, options=options)
        rows["env's own Python (gym.make)"] = [
            env_loop(env, options, actions) / n for _ in range(repeats)]
    finally:
        sim.Walker.step = real_step
    env.close()
    print("planar-gait, per step:")
    for key, vals in rows.items():
        print(f"  {key:<30} {1e6 * float(np.median(vals)):7.2f} us")


def _per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this core")
    ap.add_argument("--breakdown", action="store_true",
                    help="only print where a planar-gait step's time goes")
    args = ap.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    if args.breakdown:
        breakdown(args.steps, args.repeats)
        return
    print(f"{'scenario':<14} {'env steps/s':>12} {'raw steps/s':>12} {'overhead':>9} "
          f"{'env cost/step':>14} {'in-run':>9} {'kernel steps/s':>15} {'vs kernel':>10}")
    for name in SCENARIOS:
        env, options, actions = scenario(name, args.steps)
        params, slope, seq = raw_inputs(env, options, actions)
        calls = kernel_inputs(params, slope, seq)
        env_loop(env, options, actions[:50])  # warm up (numba compile is cached on disk)
        raw_loop(params, slope, seq[:50])
        kernel_loop(calls[:50])
        t_env, t_raw, t_kernel, split = [], [], [], []
        for _ in range(args.repeats):
            t_env.append(env_loop(env, options, actions))
            t_raw.append(raw_loop(params, slope, seq))
            t_kernel.append(kernel_loop(calls))
            env_loop(env, options, actions, split)
        env_rate = args.steps / min(t_env)
        raw_rate = len(seq) / min(t_raw)
        te, tr = np.array(t_env), np.array(t_raw)
        overhead = float(np.median(te / tr - 1.0))
        cost_us = float(np.median(te - tr)) / args.steps * 1e6
        vs_kernel = float(np.median(te / np.array(t_kernel) - 1.0))
        if name in NO_WALKER_STEP:
            walker_cols = f"{'-':>9} {'-':>14} {'-':>9}"
        else:
            walker_cols = (f"{100 * overhead:8.1f}% {cost_us:11.1f} us "
                           f"{100 * float(np.median(split)):8.1f}%")
        print(f"{name:<14} {env_rate:12.0f} {raw_rate:12.0f} {walker_cols} "
              f"{len(calls) / min(t_kernel):15.0f} {100 * vs_kernel:9.1f}%")
        env.close()


if __name__ == "__main__":
    main()
