"""Systematic search for a walker geometry, launch state and pin heights that walk.

Random search over a box of parameters, then a local search (coordinate perturbations
with shrinking steps) around the best. Each trial walks on a stationary belt (a constant
speed belt is an inertial frame, so the gait is the same; see the tests) that is long
enough not to be left, and scores the number of heel strikes before a fall, up to
``--steps``. Results go to a JSON-lines file, one trial a line, best last.

Run (2 workers, about 10 minutes)::

    python -m toe_env.bullet.walk_tuning --trials 400 --local 300 --out tune.jsonl

This is a tool for the developer, not used by the env.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import sys

import numpy as np

from toe_env.bullet.params import ParameterError, SimParams, TreadmillParams, BulletWalkerParams
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchState

# name -> (group, low, high)
SPACE: dict[str, tuple[str, float, float]] = {
    "hip_half_width": ("walker", 0.035, 0.08),
    "sole_radius": ("walker", 0.06, 0.3),
    "spinning_friction": ("walker", 0.001, 0.03),
    "foot_width": ("walker", 0.01, 0.08),
    "foot_inset": ("walker", 0.0, 0.04),
    "foot_forward": ("walker", -0.01, 0.03),
    "weight_drop": ("walker", 0.0, 0.12),
    "weight_lateral": ("walker", 0.02, 0.12),
    "thigh_mass": ("walker", 0.03, 0.2),
    "shank_mass": ("walker", 0.02, 0.15),
    "stance_angle": ("launch", -0.3, -0.03),
    "swing_angle": ("launch", 0.03, 0.3),
    "swing_knee": ("launch", 0.0, 0.7),
    "roll": ("launch", -0.12, 0.12),
    "pitch_rate": ("launch", 0.2, 2.5),
    "roll_rate": ("launch", -1.5, 1.5),
    "swing_rate": ("launch", -4.0, 1.0),
    "swing_knee_rate": ("launch", -1.0, 4.0),
    "toe_angle": ("pins", 0.02, 0.3),
    "arch_angle": ("pins", 0.02, 0.3),
}


def pin_height(radius: float, offset: float, angle: float) -> float:
    """Height [m] of a pin ``offset`` [m] from a runner's lowest point (sole radius
    ``radius``) that touches the belt when the foot has turned by ``angle`` [rad]
    towards it: solves offset * sin(a) + (radius - h) * cos(a) = radius for h."""
    h = radius - (radius - offset * math.sin(angle)) / math.cos(angle)
    return max(0.0, h)


def pins_for(wp: BulletWalkerParams, toe_angle: float, arch_angle: float) -> tuple[float, float]:
    """(toe, arch) heights [m] that make the pins touch at these foot angles [rad]."""
    return (min(pin_height(wp.sole_radius, wp.toe_x, toe_angle), wp.toe_travel),
            min(pin_height(wp.sole_radius, wp.arch_y, arch_angle), wp.arch_travel))


def split(x: dict[str, float]) -> tuple[dict, dict, tuple[float, float]]:
    walker = {k: v for k, v in x.items() if k in SPACE and SPACE[k][0] == "walker"}
    launch = {k: v for k, v in x.items() if k in SPACE and SPACE[k][0] == "launch"}
    return walker, launch, (x.get("toe_angle", 1.0), x.get("arch_angle", 1.0))


def evaluate(x: dict[str, float], steps: int = 20, slope_deg: float = 5.5,
             retracted: bool = False, base: dict | None = None) -> dict:
    """Walk once; return the trial record (x, steps made, time, fall reason)."""
    walker, launch, angles = split(x)
    walker = {**(base or {}), **walker}
    try:
        wp = BulletWalkerParams(**walker)
        ls = LaunchState(**launch)
        pins = pins_for(wp, *angles)
    except ParameterError as exc:
        return {"x": x, "steps": -1, "time": 0.0, "reason": str(exc)}
    tp = TreadmillParams(length=20.0, wrap_distance=5.0)
    walk = TreadmillWalk(wp, tp, SimParams(slope_deg=slope_deg))
    try:
        p = None if retracted else pins
        walk.reset(ls, belt_speed=0.0, stance_pins=p, swing_pins=p)
        if not retracted:
            walk.command_swing_pins(*pins)
        n = 0
        reason = None
        for _ in range(steps):
            r = walk.step()
            if r.event == "fall":
                reason = r.fall_reason
                break
            n += 1
            walk.command_swing_pins(*(pins if not retracted else (wp.toe_travel, wp.arch_travel)))
        return {"x": x, "steps": n, "time": round(walk.time, 4), "reason": reason,
                "pins": [round(pins[0], 5), round(pins[1], 5)]}
    finally:
        walk.close()


def score(rec: dict) -> float:
    """Steps with the pins (capped), plus what the pins add over retracted pins."""
    s = min(rec["steps"], 30) + min(rec["time"], 10.0) * 0.01
    if "retracted" in rec:
        s += 0.5 * max(0, min(rec["steps"], 30) - rec["retracted"])
    return s


def _sample(rng: np.random.Generator) -> dict[str, float]:
    return {k: float(rng.uniform(lo, hi)) for k, (_, lo, hi) in SPACE.items()}



def _perturb(x: dict[str, float], rng: np.random.Generator, scale: float) -> dict[str, float]:
    y = dict(x)
    keys = rng.choice(list(SPACE), size=int(rng.integers(1, 4)), replace=False)
    for k in keys:
        _, lo, hi = SPACE[k]
        y[k] = float(np.clip(y[k] + rng.normal(0, scale * (hi - lo)), lo, hi))
    return y


def _eval_star(args):
    rec = evaluate(*args)
    if rec["steps"] >= 10:
        rec["retracted"] = evaluate(*args, retracted=True)["steps"]
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m toe_env.bullet.walk_tuning", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200, help="random trials")
    ap.add_argument("--local", type=int, default=200, help="local-search trials")
    ap.add_argument("--steps", type=int, default=20, help="heel strikes to aim for")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--slope", type=float, default=5.5, help="slope [deg]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=str, default=None, help="JSON file of a start point x")
    ap.add_argument("--out", type=str, default="tune.jsonl")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    best = None
    with mp.get_context("spawn").Pool(args.workers) as pool, open(args.out, "a") as fh:
        def run(batch):
            nonlocal best
            for rec in pool.map(_eval_star, [(x, args.steps, args.slope) for x in batch]):
                fh.write(json.dumps(rec) + "\n")
                if best is None or score(rec) > score(best):
                    best = rec
                    sys.stdout.write(f"best {rec['steps']} steps (retracted {rec.get('retracted')}),"
                                     f" {rec['time']} s: {rec['reason']}\n")
                    sys.stdout.flush()
            fh.flush()

        if args.start:
            with open(args.start) as f:
                run([json.load(f)])
        for i in range(0, args.trials, 20):
            run([_sample(rng) for _ in range(min(20, args.trials - i))])
        scale = 0.15
        for i in range(0, args.local, 10):
            run([_perturb(best["x"], rng, scale) for _ in range(10)])
            scale = max(0.01, scale * 0.97)
    sys.stdout.write(json.dumps(best) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
