"""Walking steps per second of the compiled step map, against the scipy reference path
measured in the same run.

    python benchmarks/bench_step_map.py [--seconds 3]

Two workloads: the planar walker on Garcia's gait (gamma = 0.009 rad, toe out of reach)
and the 3D walker's first step from the paper's initial state with the paper's toe
(toe contact + heel strike). Prints steps/s of the compiled kernel alone, of
``Walker.step`` (the kernel plus the Python layer that validates input and builds the
result) and of the scipy reference, and the ratios. Timing runs on one core (the numba
code is single-threaded). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from toe_env.analytic import NO_TOE, PAPER_INITIAL_STATE, PAPER_TOE, Walker, WalkerParams
from toe_env.analytic.gait import find_gait
from toe_env.analytic.integrator import MAX_EVENTS, walk_step
from toe_env.analytic.reference import ReferenceWalker


def _rate(fn, seconds: float) -> float:
    fn()  # warm-up (compilation, caches)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="time per measurement [s]")
    args = ap.parse_args()

    p = WalkerParams.planar_garcia()
    gait = find_gait(Walker(p, 0.009))
    cases = [
        ("planar Garcia gait, no toe", p, 0.009, gait.state, NO_TOE),
        ("3D paper state, paper toe", WalkerParams(), math.radians(1.5),
         np.array(PAPER_INITIAL_STATE), PAPER_TOE),
    ]
    print(f"{'workload':<30} {'kernel [steps/s]':>16} {'Walker.step':>12} {'scipy':>8} "
          f"{'ratio kernel':>13} {'ratio step':>11}")
    for name, params, slope, y0, heights in cases:
        fast, ref = Walker(params, slope), ReferenceWalker(params, slope)
        off = fast.offsets(heights)
        kernel = _kernel(fast, np.asarray(y0, float), off)
        k_rate = _rate(kernel, args.seconds)
        f_rate = _rate(lambda: fast.step(y0, heights, offsets=off), args.seconds)
        r_rate = _rate(lambda: ref.step(y0, heights), args.seconds)
        print(f"{name:<30} {k_rate:16.0f} {f_rate:12.0f} {r_rate:8.1f} "
              f"{k_rate / r_rate:13.1f} {f_rate / r_rate:11.1f}")


def _kernel(walker: Walker, y0: np.ndarray, offsets: np.ndarray):
    """The compiled step map alone (toe_env.analytic.integrator.walk_step), without the
    Python layer that validates the input and builds the StepResult."""
    buffers = (np.empty(0), np.empty((0, 6)), np.zeros(1, dtype=np.int64), np.empty((0, 3)),
               np.empty((0, 3)), np.empty(MAX_EVENTS, dtype=np.int64), np.empty(MAX_EVENTS),
               np.empty((MAX_EVENTS, 6)), np.empty((MAX_EVENTS, 6)), np.zeros(8), np.zeros(3))
    return lambda: walk_step(y0, walker.par, offsets, walker.rtol, walker.atol, *buffers)


if __name__ == "__main__":
    main()
