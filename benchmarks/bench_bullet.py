"""Speed of the PyBullet walker at today's settings against the finer ones, side by side.

Both settings walk the same noisy hand launches around the tuned launch
(:class:`~toe_env.bullet.walker.LaunchNoise`, ``--seed``) with the tuned pins on the 1.6 m
treadmill under the belt-speed law, through the walking layer
(``TreadmillWalk.step``: physics, contacts, events, belt law, fall checks):

- ``default``: :class:`~toe_env.bullet.params.SimParams` () -- 2 ms, 50 solver iterations;
- ``precise``: :data:`~toe_env.bullet.params.PRECISE_SIM` -- 1 ms, 150 iterations, the
  settings before the speed-up.

Speed is simulated seconds per CPU second of this process (``time.process_time``: one
core, and far less disturbed than wall time when other jobs share the machine); wall
time is printed beside it. The two settings alternate launch by launch so that a slow
spell of the machine hits both. Beside the speed, the gait's statistics under each
setting -- steps per walk, and the step time, step length and speed of every step after
the first two -- with their spread, so one can see that the faster settings keep the
gait within its launch-to-launch noise. Resets are not timed. The machine's load average
at the start and the end is printed too (wall time means little under load). Nothing
here is asserted by the tests.

    python benchmarks/bench_bullet.py [--launches 10] [--steps 60] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from toe_env.bullet.params import PRECISE_SIM, SimParams
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchNoise

SETTINGS = {"default": SimParams(), "precise": PRECISE_SIM}


def walk_timed(walk: TreadmillWalk, launch, max_steps: int) -> tuple[list, float, float]:
    """(step results, CPU seconds, wall seconds) of one walk from ``launch``."""
    walk.rebuild()
    walk.reset(launch, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS, swing_pins=TUNED_PINS)
    c0, w0 = time.process_time(), time.perf_counter()
    out = walk.walk(max_steps)
    return out, time.process_time() - c0, time.perf_counter() - w0


def _load() -> str:
    """The 1-minute load average, or "n/a" where the system has none (Windows)."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except (AttributeError, OSError):
        return "n/a"


def _stat(values: list[float], scale: float = 1.0, fmt: str = "{:.3f}") -> str:
    if not values:
        return "-"
    a = np.asarray(values) * scale
    return f"{fmt.format(a.mean())} ± {fmt.format(a.std())}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--launches", type=int, default=10, help="noisy launches per setting")
    ap.add_argument("--steps", type=int, default=60, help="steps a walk is capped at")
    ap.add_argument("--seed", type=int, default=0, help="seed of the launches")
    args = ap.parse_args()
    load_start = _load()
    launches = LaunchNoise().launches(TUNED_LAUNCH, args.launches, args.seed)
    walks = {name: TreadmillWalk(sim=sp, belt_mode="match") for name, sp in SETTINGS.items()}
    acc: dict[str, dict[str, Any]] = {
        name: {"sim": 0.0, "cpu": 0.0, "wall": 0.0, "steps": [], "ends": [], "time": [],
               "length": [], "speed": []}
        for name in SETTINGS
    }
    try:
        for launch in launches:
            for name, walk in walks.items():
                out, cpu, wall = walk_timed(walk, launch, args.steps)
                a = acc[name]
                a["sim"] += walk.time
                a["cpu"] += cpu
                a["wall"] += wall
                strikes = [r for r in out if r.event == "heel_strike"]
                a["steps"].append(len(strikes))
                a["ends"].append(out[-1].fall_reason if out[-1].event == "fall" else "step_limit")
                for r in strikes[2:]:
                    a["time"].append(r.step_time)
                    a["length"].append(r.step_length)
                    a["speed"].append(r.speed)
    finally:
        for walk in walks.values():
            walk.close()
    print(f"{args.launches} noisy launches (seed {args.seed}), tuned pins, belt law, at most"
          f" {args.steps} steps; load average (1 min) {load_start} at the start, {_load()} at"
          f" the end, on {os.cpu_count()} cores")
    print(f"{'':9s} {'sim s/CPU s':>11s} {'sim s/wall s':>12s} {'median steps':>12s}"
          f" {'step time [s]':>15s} {'step length [mm]':>16s} {'speed [m/s]':>13s}")
    for name, a in acc.items():
        print(f"{name:9s} {a['sim'] / a['cpu']:11.2f} {a['sim'] / a['wall']:12.2f}"
              f" {np.median(a['steps']):12.1f} {_stat(a['time']):>15s}"
              f" {_stat(a['length'], 1000, '{:.1f}'):>16s} {_stat(a['speed']):>13s}")
    for name, a in acc.items():
        print(f"{name:9s} steps per walk: {a['steps']}")
    d, p = acc["default"], acc["precise"]
    print(f"speed ratio default / precise: {(d['sim'] / d['cpu']) / (p['sim'] / p['cpu']):.2f} x"
          f" (CPU time), {(d['sim'] / d['wall']) / (p['sim'] / p['wall']):.2f} x (wall time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
