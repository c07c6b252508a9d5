"""Simulated seconds per wall second of the PyBullet walker at three levels, in one run.

- ``bare physics``: ``stepSimulation`` and the belt's wrap check only, from the tuned
  launch state (no contact reading; the walker soon stops walking, so this is a rough
  floor of the physics cost);
- ``walking layer``: ``TreadmillWalk.step`` -- the simulator layer's step-to-step map
  (physics plus the contacts read every physics step for heel strikes, knee latches, pin
  holds and fall checks);
- ``env``: ``TreadmillWalker-v0`` steps with the tuned pins as the action (the walking
  layer plus the env's action mapping, observation, reward and info).

The walking layer and the env run the same walk (tuned launch and pins, belt matched to
the walker), so their ratio is the env's overhead; because run-to-run timing here varies
more than that overhead, the env's runs also time the walking layer's ``step`` inside
them, and the share of the env's step time spent outside it is printed as the overhead
proper. The walking layer against the bare physics is the cost of detecting the walking
events. The three alternate for
``--rounds`` rounds and the figures are medians over the rounds (this machine's timing
varies by tens of per cent from second to second). Resets are not timed. Nothing here is
asserted by the tests.

    python benchmarks/bench_bullet.py [--seconds 10] [--rounds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.envs.treadmill_walker import TreadmillWalkerEnv


def bare(sim_seconds: float) -> float:
    w = TreadmillWalk(belt_mode="match")
    try:
        w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
                swing_pins=TUNED_PINS)
        n = int(sim_seconds / w.dt)
        step, update = w.sim.step_simulation, w.treadmill.update
        t0 = time.perf_counter()
        for _ in range(n):
            step()
            update()
        return n * w.dt / (time.perf_counter() - t0)
    finally:
        w.close()


def walking_layer(sim_seconds: float) -> float:
    w = TreadmillWalk(belt_mode="match")
    try:
        simulated, wall = 0.0, 0.0
        while simulated < sim_seconds:
            w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
                    swing_pins=TUNED_PINS)
            t0 = time.perf_counter()
            while True:
                w.command_swing_pins(*TUNED_PINS)   # as the env does with its action
                res = w.step()
                simulated += res.step_time
                if res.event == "fall" or simulated >= sim_seconds:
                    break
            wall += time.perf_counter() - t0
        return simulated / wall
    finally:
        w.close()


def env(sim_seconds: float, split: list | None = None) -> float:
    """Env rate; with ``split`` (a list), also appends the fraction of the env's step time
    spent outside the walking layer's ``step`` -- the env's own overhead, measured inside
    one run and so free of the machine's run-to-run timing noise."""
    e = TreadmillWalkerEnv()
    inner = [0.0]
    walk_step = e._walk.step

    def timed_step(*a, **k):
        t = time.perf_counter()
        try:
            return walk_step(*a, **k)
        finally:
            inner[0] += time.perf_counter() - t

    e._walk.step = timed_step
    try:
        action = (2.0 * np.asarray(TUNED_PINS) / e._travel - 1.0).astype(np.float32)
        simulated, wall = 0.0, 0.0
        while simulated < sim_seconds:
            e.reset(seed=0)
            t0 = time.perf_counter()
            while True:
                _, _, term, _, info = e.step(action)
                simulated += info["step_time"]
                if term or simulated >= sim_seconds:
                    break
            wall += time.perf_counter() - t0
        if split is not None:
            split.append((wall - inner[0]) / inner[0])
        return simulated / wall
    finally:
        e.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds (medians)")
    args = ap.parse_args()
    split: list[float] = []
    rows = np.array([(bare(args.seconds), walking_layer(args.seconds), env(args.seconds, split))
                     for _ in range(args.rounds)])
    b, w, e = np.median(rows, axis=0)
    overhead = np.median(rows[:, 1] / rows[:, 2] - 1.0)
    print(f"medians over {args.rounds} rounds, simulated s per wall s:")
    print(f"  bare physics  : {b:7.2f}")
    print(f"  walking layer : {w:7.2f}  (event detection costs {100 * (b / w - 1):.0f} % over bare)")
    print(f"  env           : {e:7.2f}")
    print(f"env against the walking layer, run against run: {100 * overhead:.1f} % "
          f"(range {100 * (rows[:, 1] / rows[:, 2] - 1).min():.1f} to "
          f"{100 * (rows[:, 1] / rows[:, 2] - 1).max():.1f} %)")
    print(f"env overhead inside the env's own runs (time outside the walking layer's step): "
          f"{100 * np.median(split):.2f} % (range {100 * min(split):.2f} to "
          f"{100 * max(split):.2f} %; target <= 10 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
