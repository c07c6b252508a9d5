"""Walking steps per second of the compiled step map, against the scipy reference path
measured in the same run.

    python benchmarks/bench_step_map.py [--seconds 1] [--rounds 5]

Two workloads: the planar walker on Garcia's gait (gamma = 0.009 rad, toe out of reach)
and the 3D walker's first step from the paper's initial state with the paper's toe
(toe contact + heel strike). Prints steps/s of the compiled kernel alone, of
``AnalyticWalker.step`` (the kernel plus the Python layer that validates input and builds the
result) and of the scipy reference, and the ratios. Timing runs on one core (the numba
code is single-threaded). Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from toe_env.analytic import NO_TOE, PAPER_INITIAL_STATE, PAPER_TOE, AnalyticWalker, AnalyticWalkerParams
from toe_env.analytic.gait import find_gait
from toe_env.analytic.integrator import OUT_SIZE, no_record, walk_step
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
    ap.add_argument("--seconds", type=float, default=1.0, help="time per measurement [s]")
    ap.add_argument("--rounds", type=int, default=5,
                    help="alternating rounds; figures are medians over the rounds")
    args = ap.parse_args()

    p = AnalyticWalkerParams.planar_garcia()
    gait = find_gait(AnalyticWalker(p, 0.009))
    cases = [
        ("planar Garcia gait, no toe", p, 0.009, gait.state, NO_TOE),
        ("3D paper state, paper toe", AnalyticWalkerParams(), math.radians(1.5),
         np.array(PAPER_INITIAL_STATE), PAPER_TOE),
    ]
    print(f"medians over {args.rounds} rounds (kernel, AnalyticWalker.step and scipy measured in turn "
          f"in each round, {args.seconds} s each); ratio range in brackets")
    print(f"{'workload':<28} {'kernel [steps/s]':>16} {'AnalyticWalker.step':>12} {'scipy':>8} "
          f"{'ratio kernel':>19} {'ratio step':>19}")
    for name, params, slope, y0, heights in cases:
        fast, ref = AnalyticWalker(params, slope), ReferenceWalker(params, slope)
        off = fast.offsets(heights)
        kernel = _kernel(fast, np.asarray(y0, float), off)
        fast_step, ref_step = _steps(fast, ref, y0, heights, off)
        rows = []
        for _ in range(args.rounds):
            k_rate = _rate(kernel, args.seconds)
            f_rate = _rate(fast_step, args.seconds)
            r_rate = _rate(ref_step, args.seconds)
            rows.append((k_rate, f_rate, r_rate, k_rate / r_rate, f_rate / r_rate))
        a = np.array(rows)
        med = np.median(a, axis=0)
        print(f"{name:<28} {med[0]:16.0f} {med[1]:12.0f} {med[2]:8.1f} "
              f"{med[3]:6.1f} [{a[:, 3].min():4.0f}-{a[:, 3].max():4.0f}] "
              f"{med[4]:6.1f} [{a[:, 4].min():4.0f}-{a[:, 4].max():4.0f}]")


def _steps(fast: AnalyticWalker, ref: ReferenceWalker, y0, heights, off: np.ndarray):
    """``AnalyticWalker.step`` and the scipy reference's step from ``y0`` with ``heights``
    (``off``: the fast walker's contact offsets [m]), as calls without arguments."""
    return (lambda: fast.step(y0, heights, offsets=off)), (lambda: ref.step(y0, heights))


def _kernel(walker: AnalyticWalker, y0: np.ndarray, offsets: np.ndarray):
    """The compiled step map alone (toe_env.analytic.integrator.walk_step), without the
    Python layer that validates the input and builds the AnalyticStepResult."""
    buffers = (*no_record(), np.zeros(3), 0.0, np.empty(OUT_SIZE))
    return lambda: walk_step(y0, walker.par, offsets, walker.rtol, walker.atol, *buffers)


if __name__ == "__main__":
    main()
