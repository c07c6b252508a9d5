"""Walking steps per second of the compiled step map, against the scipy reference path
measured in the same run.

    python benchmarks/bench_step_map.py [--seconds 3]

Two workloads: the planar walker on Garcia's gait (gamma = 0.009 rad, toe out of reach)
and the 3D walker's first step from the paper's initial state with the paper's toe
(toe contact + heel strike). Prints steps/s of each path and the ratio. Timing runs on
one core (numba code here is single-threaded). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from toe_env.analytic import NO_TOE, PAPER_INITIAL_STATE, PAPER_TOE, Walker, WalkerParams
from toe_env.analytic.gait import find_gait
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
    print(f"{'workload':<30} {'fast [steps/s]':>15} {'scipy [steps/s]':>16} {'ratio':>8}")
    for name, params, slope, y0, heights in cases:
        fast, ref = Walker(params, slope), ReferenceWalker(params, slope)
        off = fast.offsets(heights)
        f_rate = _rate(lambda: fast.step(y0, heights, offsets=off), args.seconds)
        r_rate = _rate(lambda: ref.step(y0, heights), args.seconds)
        print(f"{name:<30} {f_rate:15.0f} {r_rate:16.1f} {f_rate / r_rate:8.1f}")


if __name__ == "__main__":
    main()
