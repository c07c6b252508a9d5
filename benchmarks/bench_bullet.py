"""Simulated seconds per wall second: raw PyBullet physics vs. through the env.

Both runs use the same walker, launch state and settings (1 kHz, 150 solver
iterations). "raw" steps the physics only (stepSimulation and the belt's wrap check,
no contact reading, no events); "env" runs TreadmillWalker-v0 steps (contacts read every
physics step for heel strikes, knee latches, pin holds, fall checks). The ratio is the
env's overhead. Nothing here is asserted by the tests.

    python benchmarks/bench_bullet.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.envs.treadmill_walker import TreadmillWalkerEnv


def raw(sim_seconds: float) -> float:
    w = TreadmillWalk(belt_mode="fixed")
    try:
        w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS, swing_pins=TUNED_PINS)
        n = int(sim_seconds / w.dt)
        step, update = w.sim.step_simulation, w.treadmill.update
        t0 = time.perf_counter()
        for _ in range(n):
            step()
            update()
        return n * w.dt / (time.perf_counter() - t0)
    finally:
        w.close()


def env(sim_seconds: float) -> float:
    e = TreadmillWalkerEnv()
    try:
        action = 2.0 * np.asarray(TUNED_PINS) / e._travel - 1.0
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
        return simulated / wall
    finally:
        e.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    args = ap.parse_args()
    r = raw(args.seconds)
    e = env(args.seconds)
    print(f"raw physics : {r:7.2f} simulated s / wall s")
    print(f"through env : {e:7.2f} simulated s / wall s")
    print(f"ratio env/raw = {e / r:.3f}  (overhead {100 * (1 - e / r):.1f} %, target <= 10 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
