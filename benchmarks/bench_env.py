"""Env steps per second through ``gym.make`` (wrappers included) against the raw step map.

The baseline is the compiled step map alone: ``toe_env.analytic.integrator.walk_step``
called from Python on exactly the states and heights the env's physics sees, with the
contact offsets and output buffers made beforehand. The difference is everything the env
adds: action checks and scaling, offsets, observation, info, reward, the wrappers
``gym.make`` adds (``PassiveEnvChecker``, ``OrderEnforcing``, ``TimeLimit``) and the
resets. The env makes one ``AnalyticWalker.step`` per env step (the Python API over the
same step map, with input validation and an ``AnalyticStepResult``), which is timed alone
on the same inputs too: "env vs AnalyticWalker" is what the env adds to it. There is no
target: the figures say what the env's single step path costs (``docs/env.md``).

The headline "overhead" is measured step by step: in each of ``--repeats`` rounds, every
env step (with the reset that follows it, if any) is timed and then the compiled step map
on that step's inputs, back to back, so both see the same machine state (this machine's
speed drifts by tens of per cent from one second to the next, and under load Python slows
down more than compiled code). It is the median over the rounds of
``sum(t_env) / sum(t_kernel) - 1``; "env cost/step" is the median of
``(sum(t_env) - sum(t_kernel)) / n``. The rates are the best of ``--repeats`` separate
loops of each (env, step map, ``AnalyticWalker.step``), and "best ratio" is the ratio of the best
loop times, ``min t_env / min t_kernel - 1`` (noisier: the two bests come from different
seconds).
The process is single-threaded (the compiled step takes one core).

Scenarios:

- ``planar-gait``: ``ToeWalkerPlanar-v1`` on Garcia's gait at slope 0.009 rad, toe out of
  reach (action +1): every step is a full walking step, truncation every 1,000 steps.
- ``planar-random``: ``ToeWalkerPlanar-v1`` on the same gait with seeded uniform random
  actions in [-1, 1], as in training: the toe height changes every step, the toe touches
  on some steps, and an episode ends at a fall (about every 4 steps) or the step limit.
- ``3d-paper``: ``ToeWalkerToeOnly-v1`` from the paper's initial state
  (``initial_state="paper"``, absolute action and observation, no noise or pushes) with
  the paper's toe; the walker falls in its second step, so a reset comes every two steps
  (a worst case for the env's share: half the env calls are resets, and half the steps
  are short falling steps).
- ``3d-gait``: ``ToeWalkerToeOnly-v1`` on its default gait start with no noise and no
  pushes, relative action 0 (the paper's toe): the gait is unstable (multiplier about
  2.1), so round-off grows into a fall after a few tens of steps; every reset draws a new
  slope and reads its gait off the precomputed family (no Newton).
- ``planar-default``: ``ToeWalkerPlanar-v1`` with its registered defaults, as training
  sees it: every reset draws a new slope from ``slope_range`` and starts on that slope's
  gait; seeded uniform random actions (a fall about every 4 steps).
- ``3d-default``: ``ToeWalker-v1`` with its registered defaults (a new slope every reset,
  1e-3 off its gait, rare pushes) and relative action 0 (the paper's toe, the mid-range
  arch): episodes of about 9 steps.

The step map's inputs are recorded from the env's own run (same seeds, so the same
slopes), with one ``AnalyticWalker`` per slope made beforehand.

Usage::

    python benchmarks/bench_env.py [--steps 3000] [--repeats 5] [--cpu 0]
        [--scenarios NAME ...] [--breakdown]
"""

from __future__ import annotations

import argparse
import os
import time
from typing import cast
from unittest import mock

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import toe_env  # noqa: F401  (registers the ids)
from toe_env.analytic import PAPER_TOE_HEIGHT, AnalyticWalker
from toe_env.analytic import simulator as sim
from toe_env.analytic.integrator import OUT_SIZE, no_record, walk_step
from toe_env.analytic.simulator import contact_offsets
from toe_env.envs.toe_walker import ToeWalkerEnv

SCENARIOS = ("planar-gait", "planar-random", "3d-paper", "3d-gait", "planar-default",
             "3d-default")


def scenario(name: str, n: int):
    """The env, its reset options and the ``n`` actions of the scenario."""
    if name == "planar-default":  # registered defaults: a new slope at every reset
        env = gym.make("ToeWalkerPlanar-v1")
        rng = np.random.default_rng(0)
        shape = cast(spaces.Box, env.action_space).shape
        return env, None, list(rng.uniform(-1.0, 1.0, (n, *shape)).astype(np.float32))
    if name in ("3d-default", "3d-gait"):  # a new slope and its gait at every reset
        env = gym.make("ToeWalker-v1") if name == "3d-default" else \
            gym.make("ToeWalkerToeOnly-v1", init_noise=0.0, push_prob=0.0)
        shape = cast(spaces.Box, env.action_space).shape
        return env, None, list(np.zeros((n, *shape), np.float32))
    if name.startswith("planar"):
        env = gym.make("ToeWalkerPlanar-v1")
        options = {"slope": 0.009}
        if name == "planar-gait":
            actions = np.ones((n, 1), np.float32)
        else:
            actions = np.random.default_rng(0).uniform(-1.0, 1.0, (n, 1)).astype(np.float32)
    else:
        env = gym.make("ToeWalkerToeOnly-v1", initial_state="paper", init_noise=0.0,
                       push_prob=0.0, action_mode="absolute", observation="absolute")
        u = cast(ToeWalkerEnv, env.unwrapped)
        options = {"slope": u.slope_range[0]}
        lo, hi = u.params.toe_height_range()
        actions = np.full((n, 1), 2 * (PAPER_TOE_HEIGHT - lo) / (hi - lo) - 1.0, np.float32)
    return env, options, list(actions)


def env_loop(env, options, actions) -> float:
    """Wall time of ``len(actions)`` env steps (resets included)."""
    env.reset(seed=0, options=options)
    t0 = time.perf_counter()
    for action in actions:
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset(options=options)
    return time.perf_counter() - t0


def paired_loop(env, options, actions, calls) -> tuple[float, float]:
    """Each env step (and the reset after it, if any) timed, then the compiled step map on
    the same step's inputs: (total env time, total step-map time)."""
    clock = time.perf_counter
    env.reset(seed=0, options=options)
    t_env = t_kernel = 0.0
    for action, args in zip(actions, calls, strict=True):  # one step-map call per action
        t0 = clock()
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset(options=options)
        t1 = clock()
        walk_step(*args)
        t2 = clock()
        t_env += t1 - t0
        t_kernel += t2 - t1
    return t_env, t_kernel


def raw_inputs(env, options, actions):
    """The (walker, state, heights) sequence the env's physics sees: one ``AnalyticWalker`` per
    slope, made beforehand."""
    u = env.unwrapped
    env.reset(seed=0, options=options)
    seq, walkers = [], {}
    for action in actions:
        if u.slope not in walkers:
            walkers[u.slope] = AnalyticWalker(u.params, u.slope)
        seq.append((walkers[u.slope], u._state.copy(), u._heights))
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset(options=options)
    return seq


def walker_loop(seq) -> float:
    t0 = time.perf_counter()
    for walker, state, heights in seq:
        walker.step(state, heights)
    return time.perf_counter() - t0


def kernel_inputs(seq):
    """The compiled step map's arguments for each (walker, state, heights) of ``seq``."""
    rec = (*no_record(), np.zeros(3), 0.0, np.empty(OUT_SIZE))  # one output buffer, as the env
    return [(state, w.par, contact_offsets(w.params, heights), w.rtol, w.atol, *rec)
            for w, state, heights in seq]


def kernel_loop(calls) -> float:
    t0 = time.perf_counter()
    for args in calls:
        walk_step(*args)
    return time.perf_counter() - t0


def breakdown(n: int, repeats: int) -> None:
    """Where a planar-gait env step's time goes, in µs per step (medians of ``repeats``):
    the compiled step map alone, then the Python around it with the step map replaced by
    a copy of a stored output (warm caches: the same Python runs slower between real
    compiled steps): ``AnalyticWalker.step``'s layer, and the env's whole step through
    ``gym.make`` (which includes that layer)."""
    env, options, actions = scenario("planar-gait", n)
    seq = raw_inputs(env, options, actions)
    calls = kernel_inputs(seq)
    rows = {"step map alone": [kernel_loop(calls) / n for _ in range(repeats)]}
    walk_step(*calls[0])
    stored_out = calls[0][-1].copy()
    walker, state, heights = seq[0]
    with mock.patch.object(sim, "walk_step", lambda *a: a[-1].__setitem__(slice(None), stored_out)):
        rows["AnalyticWalker.step Python layer"] = [
            _per_call(lambda: walker.step(state, heights), n) for _ in range(repeats)]
        rows["env's Python (gym.make)"] = [
            env_loop(env, options, actions) / n for _ in range(repeats)]
    env.close()
    print("planar-gait, per step:")
    for key, vals in rows.items():
        print(f"  {key:<34} {1e6 * float(np.median(vals)):7.2f} us")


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
    ap.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    ap.add_argument("--breakdown", action="store_true",
                    help="only print where a planar-gait step's time goes")
    args = ap.parse_args(argv)
    if args.steps < 100 or args.repeats < 1:
        ap.error("--steps must be >= 100 and --repeats >= 1")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    if args.breakdown:
        breakdown(args.steps, args.repeats)
        return
    print(f"{'scenario':<14} {'env steps/s':>12} {'kernel steps/s':>15} {'overhead':>9} "
          f"{'env cost/step':>14} {'best ratio':>11} {'AnalyticWalker.step/s':>14} "
          f"{'env vs AnalyticWalker':>14}")
    for name in args.scenarios:
        env, options, actions = scenario(name, args.steps)
        seq = raw_inputs(env, options, actions)
        calls = kernel_inputs(seq)
        paired_loop(env, options, actions[:50], calls[:50])  # warm up (numba cache: disk)
        walker_loop(seq[:50])
        t_env, t_walker, t_kernel, paired = [], [], [], []
        for _ in range(args.repeats):
            paired.append(paired_loop(env, options, actions, calls))
            t_env.append(env_loop(env, options, actions))
            t_kernel.append(kernel_loop(calls))
            t_walker.append(walker_loop(seq))
        pe, pk = np.array(paired).T
        overhead = float(np.median(pe / pk - 1.0))
        cost_us = float(np.median(pe - pk)) / args.steps * 1e6
        te, tk, tw = min(t_env), min(t_kernel), min(t_walker)
        print(f"{name:<14} {args.steps / te:12.0f} {len(calls) / tk:15.0f} "
              f"{100 * overhead:8.1f}% {cost_us:11.2f} us {100 * (te / tk - 1.0):10.1f}% "
              f"{len(seq) / tw:14.0f} {100 * (te / tw - 1.0):13.1f}%")
        env.close()


if __name__ == "__main__":
    main()
