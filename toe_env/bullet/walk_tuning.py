"""Search for a walker geometry, launch state and fixed pin heights that walk robustly.

The objective is robustness, not one launch: a candidate walks from ``--launches`` noisy
hand launches around its launch state (:class:`~toe_env.bullet.walker.LaunchNoise`, the
stated hand-launch errors) on the real 1.6 m treadmill under the belt-speed law, with
the same pin heights on both feet every step, and scores the median number of heel
strikes (capped at ``--steps``) plus a tenth of the mean as a tie-breaker; a walk that
leaves the belt while upright counts as no walk (:func:`counted_steps`). With
``--retracted-weight`` w the same launches are walked again with the pins retracted and
the score loses w times their median, so that the search asks the pins to matter (a
retracted walk that leaves the belt counts as the full cap there). The optimiser
is CMA-ES (the ``cma`` package) over the box :data:`SPACE`, scaled to [0, 1] per
coordinate; each generation draws new launches from a seed derived from ``--seed``, so
a run is reproducible and no candidate is tuned to a fixed handful of launches.

Candidates outside the paper's size (200 mm wide, within 170-230 mm) or with invalid
parameters score -1. Results go to a JSON-lines file, one generation a line (its best
candidate and the distribution's mean), then a final line with the best candidate seen
and the final mean. A generation's best is a lucky draw of launches as much as a good
candidate: re-walk the final mean and the best with more launches before choosing.

Run (one extra worker process; about 40 minutes on one free core)::

    python -m toe_env.bullet.walk_tuning --seed 0 --budget 2400 --out tune.jsonl

Generation k of a run depends only on the seed and the options, not on the machine: the
wall-time budget decides only where a run stops, ``--generations`` stops it at a given
generation, so a run is repeated exactly by giving its number of generations.

This is a tool for the developer, not used by the env.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import statistics
import sys
import time
from typing import Any

import numpy as np

from toe_env.bullet.params import (
    BulletWalkerParams,
    ParameterError,
    SimParams,
    TreadmillParams,
)
from toe_env.bullet.trials import walk_trials
from toe_env.bullet.walk import OFF_BELT_REASONS, TreadmillWalk
from toe_env.bullet.walker import LaunchNoise, LaunchState

# name -> (group, low, high); "walker" fields are those where the paper is silent.
SPACE: dict[str, tuple[str, float, float]] = {
    "hip_half_width": ("walker", 0.035, 0.08),
    "sole_radius": ("walker", 0.06, 0.45),
    "spinning_friction": ("walker", 0.001, 0.03),
    "foot_width": ("walker", 0.01, 0.08),
    "foot_inset": ("walker", 0.0, 0.04),
    "foot_forward": ("walker", -0.01, 0.03),
    "toe_x": ("walker", 0.02, 0.12),
    "arch_y": ("walker", 0.0, 0.06),
    "weight_drop": ("walker", 0.0, 0.12),
    "weight_lateral": ("walker", 0.02, 0.12),
    "thigh_mass": ("walker", 0.01, 0.2),
    "shank_mass": ("walker", 0.01, 0.15),
    "stance_angle": ("launch", -0.45, -0.03),
    "swing_angle": ("launch", 0.0, 0.3),
    "swing_knee": ("launch", 0.0, 0.7),
    "roll": ("launch", -0.2, 0.2),
    "pitch_rate": ("launch", 0.2, 2.5),
    "roll_rate": ("launch", -1.5, 1.5),
    "swing_rate": ("launch", -4.0, 1.0),
    "swing_knee_rate": ("launch", -1.0, 4.0),
    "toe_angle": ("pins", 0.0, 0.3),
    "arch_angle": ("pins", 0.0, 0.3),
    "belt_speed": ("belt", 0.0, 0.8),
}
NAMES = list(SPACE)
WIDTH_RANGE = (0.17, 0.23)
"""Overall width [m] a candidate must keep: the paper's 200 mm, give or take 30 mm."""


def pin_height(radius: float, offset: float, angle: float) -> float:
    """Height [m] of a pin ``offset`` [m] from a runner's lowest point (sole radius
    ``radius``) that first touches the belt when the foot has rolled by ``angle`` [rad]
    towards it (the tip taken as a point).

    As the runner rolls by a, the pin's clearance is c(a) = radius - (radius - h) cos(a)
    - offset sin(a), so the pin touches where h = radius - (radius - offset sin(a)) /
    cos(a). That height grows with a only up to sin(a) = offset / radius, where it is
    radius - sqrt(radius^2 - offset^2), the runner's own height at that offset: a pin on
    this foot can be made to touch first at any angle up to asin(offset / radius), not
    later (beyond it the same height touches first at a smaller angle, and a higher pin
    sits inside the runner's sphere and never touches). Angles past that bound are taken
    as the bound. A flush pin (h = 0) touches as soon as the foot rolls towards it."""
    reach = math.asin(min(offset / radius, 1.0))
    a = min(max(angle, 0.0), reach)
    return max(0.0, radius - (radius - offset * math.sin(a)) / math.cos(a))


def touch_angle(radius: float, offset: float, height: float) -> float:
    """The inverse of :func:`pin_height`: the roll [rad] at which a pin ``height`` [m]
    above the sole plane, ``offset`` [m] from the runner's lowest point, first touches
    (the smaller root of c(a) = 0); ``math.inf`` if it never does."""
    if offset >= radius or height > radius - math.sqrt(radius**2 - offset**2):
        return math.inf
    # (radius - h) cos(a) + offset sin(a) = radius, i.e. A cos(a - phi) = radius
    phi = math.atan2(offset, radius - height)
    return phi - math.acos(min(radius / math.hypot(offset, radius - height), 1.0))


def pins_for(wp: BulletWalkerParams, toe_angle: float, arch_angle: float) -> tuple[float, float]:
    """(toe, arch) heights [m] that make the pins first touch at these foot angles [rad]
    (pitch forward for the toe pin, outward roll for the arch pin; see :func:`pin_height`
    for the largest angle each pin can reach), within the pins' travel."""
    return (min(pin_height(wp.sole_radius, wp.toe_x, toe_angle), wp.toe_travel),
            min(pin_height(wp.sole_radius, wp.arch_y, arch_angle), wp.arch_travel))


def split(x: dict[str, float], base: dict | None = None):
    """A point of :data:`SPACE` -> (walker params, launch state, pin heights, belt speed);
    raises :class:`ParameterError` for an invalid or out-of-size candidate."""
    walker = {**(base or {}), **{k: v for k, v in x.items() if SPACE[k][0] == "walker"}}
    launch: dict[str, Any] = {k: v for k, v in x.items() if SPACE[k][0] == "launch"}
    wp = BulletWalkerParams(**walker)
    if not WIDTH_RANGE[0] <= wp.width <= WIDTH_RANGE[1]:
        raise ParameterError(f"width {wp.width:.3f} m is outside {WIDTH_RANGE} m")
    return wp, LaunchState(**launch), pins_for(wp, x["toe_angle"], x["arch_angle"]), x["belt_speed"]


def counted_steps(outcomes, cap: int, longer_is_better: bool = True) -> list[int]:
    """Heel strikes each walk counts for in the score (capped at ``cap``). A walk that
    leaves the belt while upright (:data:`~toe_env.bullet.walk.OFF_BELT_REASONS`) must
    not happen, so it counts against the candidate whichever way the score reads its
    walks: as 0 steps where longer walks score better (the walks being tuned), as the full
    ``cap`` where shorter ones do (the pins-retracted walks that ``retracted_weight``
    subtracts)."""
    bad = 0 if longer_is_better else cap
    return [bad if o.end in OFF_BELT_REASONS else min(o.steps, cap) for o in outcomes]


def evaluate(x: dict[str, float], launches: int, steps: int, seed: int, slope_deg: float = 5.5,
             retracted: bool = False, noise: LaunchNoise | None = None,
             retracted_weight: float = 0.0) -> dict:
    """Walk ``launches`` noisy launches of candidate ``x``; the trial record. With
    ``retracted_weight`` w > 0 the same launches are also walked with the pins retracted
    and the score loses w times their median."""
    try:
        wp, ls, pins, belt = split(x)
    except ParameterError as exc:
        return {"x": x, "score": -1.0, "steps": [], "reason": str(exc)}
    walk = TreadmillWalk(wp, TreadmillParams(), SimParams(slope_deg=slope_deg), belt_mode="match")
    try:
        starts = (noise or LaunchNoise()).launches(ls, launches, seed)
        out = walk_trials(walk, starts, None if retracted else pins, steps, belt)
        n = counted_steps(out, steps)
        rec: dict[str, Any] = {"x": x, "score": statistics.median(n) + 0.1 * statistics.mean(n),
                               "steps": [o.steps for o in out], "ends": [o.end for o in out],
                               "pins": [round(p, 6) for p in pins]}
        if retracted_weight > 0 and not retracted:
            back = walk_trials(walk, starts, None, steps, belt)
            rec["retracted"] = [o.steps for o in back]
            rec["retracted_ends"] = [o.end for o in back]
            rec["score"] -= retracted_weight * statistics.median(
                counted_steps(back, steps, longer_is_better=False))
        return rec
    finally:
        walk.close()


def to_unit(x: dict[str, float]) -> np.ndarray:
    return np.array([(x[k] - SPACE[k][1]) / (SPACE[k][2] - SPACE[k][1]) for k in NAMES])


def from_unit(u) -> dict[str, float]:
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return {k: float(SPACE[k][1] + ui * (SPACE[k][2] - SPACE[k][1])) for k, ui in zip(NAMES, u, strict=True)}


def current() -> dict[str, float]:
    """The point of :data:`SPACE` of today's defaults and :mod:`toe_env.bullet.tuned`."""
    from toe_env.bullet.tuned import TUNED_ANGLES, TUNED_BELT_SPEED, TUNED_LAUNCH

    wp = BulletWalkerParams()
    x = {k: float(getattr(wp, k)) for k in NAMES if SPACE[k][0] == "walker"}
    x.update({k: float(getattr(TUNED_LAUNCH, k)) for k in NAMES if SPACE[k][0] == "launch"})
    x.update(toe_angle=TUNED_ANGLES[0], arch_angle=TUNED_ANGLES[1], belt_speed=TUNED_BELT_SPEED)
    return {k: float(min(max(v, SPACE[k][1]), SPACE[k][2])) for k, v in x.items()}


def _eval_star(args):
    return evaluate(*args)


def main(argv: list[str] | None = None) -> int:
    import cma

    ap = argparse.ArgumentParser(prog="python -m toe_env.bullet.walk_tuning", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--launches", type=int, default=4, help="noisy launches per candidate")
    ap.add_argument("--steps", type=int, default=60, help="heel strikes a walk is capped at")
    ap.add_argument("--popsize", type=int, default=8, help="CMA-ES population size")
    ap.add_argument("--sigma", type=float, default=0.1, help="CMA-ES initial step (unit box)")
    ap.add_argument("--budget", type=float, default=2400.0, help="wall-time budget [s]")
    ap.add_argument("--generations", type=int, default=None,
                    help="stop after this many generations (for an exact rerun; default: none)")
    ap.add_argument("--workers", type=int, default=1, choices=(0, 1),
                    help="extra worker processes (0 or 1)")
    ap.add_argument("--slope", type=float, default=5.5, help="slope [deg]")
    ap.add_argument("--retracted-weight", type=float, default=0.0,
                    help="also walk each candidate's launches with the pins retracted and"
                         " subtract this times their median from the score (default 0)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=str, default=None,
                    help="JSON file of a start point x (default: today's tuned walk)")
    ap.add_argument("--out", type=str, default="tune.jsonl")
    args = ap.parse_args(argv)
    for flag in ("launches", "steps", "popsize"):
        if getattr(args, flag) < 1:
            ap.error(f"--{flag} must be >= 1")
    x0 = current()
    if args.start:
        with open(args.start) as f:
            x0 = {**x0, **json.load(f)}
    es = cma.CMAEvolutionStrategy(to_unit(x0), args.sigma,
                                  {"popsize": args.popsize, "bounds": [0, 1], "seed": args.seed + 1,
                                   "verbose": -9})
    seeds = np.random.SeedSequence(args.seed)
    best = None
    t_end = time.monotonic() + args.budget
    pool = mp.get_context("spawn").Pool(args.workers) if args.workers else None
    try:
        with open(args.out, "a") as fh:
            gen = 0
            while time.monotonic() < t_end and not es.stop() and (
                    args.generations is None or gen < args.generations):
                gen += 1
                seed = int(seeds.spawn(1)[0].generate_state(1)[0])
                us = es.ask()
                jobs = [(from_unit(u), args.launches, args.steps, seed, args.slope, False, None,
                         args.retracted_weight) for u in us]
                if pool is not None:  # half in the worker, half here
                    half = len(jobs) // 2
                    pending = pool.map_async(_eval_star, jobs[:half])
                    recs = [evaluate(*j) for j in jobs[half:]]
                    recs = pending.get() + recs
                else:
                    recs = [evaluate(*j) for j in jobs]
                es.tell(us, [-r["score"] for r in recs])
                top = max(recs, key=lambda r: r["score"])
                fh.write(json.dumps({"generation": gen, "seed": seed, **top,
                                     "mean": from_unit(es.mean)}) + "\n")
                fh.flush()
                if best is None or top["score"] > best["score"]:
                    best = top
                sys.stdout.write(f"gen {gen}: best {top['score']:.1f} {top['steps']}"
                                 f" (overall {best['score']:.1f})\n")
                sys.stdout.flush()
            fh.write(json.dumps({"best": best, "mean": from_unit(es.mean)}) + "\n")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    sys.stdout.write(json.dumps(best) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
