"""Which falls could a height policy have reacted to? Falls on the held-out set, by the
number of steps between the last push and the fall.

A policy deciding at the heel strike sets the heights of the foot that lands next; the
env pushes the hip just after the decision (docs/env.md, "Disturbances"). A push at the
start of stance k therefore meets heights chosen before it (those of stance k, chosen at
strike k - 1, and those of stance k + 1, chosen at strike k, before the push): the first
heights that can answer it are those of stance k + 2. A fall in the pushed stance (lag
0) or in the next one (lag 1) came before any answer of a strike policy; only heights
that were robust in advance could have avoided it. A policy deciding at mid-stance
(``decision="mid_stance"``) sees the pushed stance before it sets the heights of stance
k + 1: for it only lag 0 is out of reach.

:func:`push_margin` is the other half: the largest single push, forward or backward, that
the walker stands from a gait on a fixed toe (``python -m agents.headroom --margins
--slope RAD --toe M ...``).

``python -m agents.headroom --policy hand-tuned-per-slope --runs-root RUNS`` prints, per
policy, the held-out mean steps and the count of falls by lag: ``0``, ``1``, ``2``,
``>=3`` steps after the last push, ``no push`` (a fall before any push: the start's
noise) and ``limit`` (episodes that reached the step limit). Each episode is the same as
in ``toe-walker evaluate`` (same conditions, same policy calls).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams, FootHeights
from toe_env.analytic.dynamics import apply_hip_push
from toe_env.analytic.gait import gait_state

from .conditions import DEFAULT_ENV, ConditionSet, evaluation_set
from .evaluate import make_env, policy_env_kwargs, rollout
from .policies.base import Policy
from .policies.registry import load_policy

#: The columns of the table, in order.
LAG_LABELS = ("0", "1", "2", ">=3", "no push", "limit")


def lag_label(steps_since_push: int | None) -> str:
    """The table's column of a fall ``steps_since_push`` steps after the last push
    (None: no push came before it)."""
    if steps_since_push is None:
        return "no push"
    if steps_since_push < 0:
        raise ValueError(f"steps since the last push must be >= 0, got {steps_since_push}")
    return str(steps_since_push) if steps_since_push < 3 else ">=3"


def fall_lags(env_id: str, policy: Policy, cset: ConditionSet,
              decision: str | None = None) -> tuple[Counter, list[int]]:
    """(falls counted by :func:`lag_label` plus ``"limit"``, steps walked per episode) of
    ``policy`` on every condition of ``cset``, in order, on the env deciding at
    ``decision`` (default the id's)."""
    where = {} if decision is None else {"decision": decision}
    env = make_env(env_id, {**cset.env_kwargs, **where, **policy_env_kwargs(policy, env_id)})
    lags: Counter = Counter()
    walked = []
    last_push: list[int | None] = [None]  # (the step of the episode's last push)

    def note_push(n: int, info: dict) -> None:
        if any(v != 0.0 for v in info["push"]):
            last_push[0] = n

    try:
        for c in cset.conditions:
            last_push[0] = None
            ep = rollout(env, policy, c, on_step=note_push)
            if ep.reached_limit:
                lags["limit"] += 1
            else:
                lp = last_push[0]
                lags[lag_label(None if lp is None else ep.steps + 1 - lp)] += 1
            walked.append(ep.steps)
    finally:
        env.close()
    return lags, walked


def push_margin(slope: float, toe: float | None, direction: int, steps: int = 30,
                tol: float = 1e-4, params=None) -> float | None:
    """The largest forward (``direction`` +1) or backward (-1) hip push [m/s], to
    ``tol``, after which the planar walker on ``toe`` [m] (None: retracted) at ``slope``
    [rad], pushed at the heel strike of its period-one gait (``gait.gait_state``),
    walks ``steps`` more steps (bisection in [0, 0.3] m/s; the push as the env applies it,
    ``dynamics.apply_hip_push``). None where that gait is not found or falls unpushed."""

    if direction not in (-1, 1):
        raise ValueError(f"direction must be +1 (forward) or -1 (backward), got {direction!r}")
    p = params if params is not None else AnalyticWalkerParams.planar_garcia()
    h = FootHeights(toe=toe, arch=None)
    gait = gait_state(p, h, slope)
    if gait is None:
        return None
    walker = AnalyticWalker(p, slope)

    def stands(dv: float) -> bool:
        return not walker.walk(apply_hip_push(gait, walker.par, dv, 0.0), h, steps).fell

    if not stands(0.0):
        return None
    lo, hi = 0.0, 0.3
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stands(direction * mid) else (lo, mid)
    return lo


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.headroom", description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", default=DEFAULT_ENV, help=f"env id (default {DEFAULT_ENV})")
    ap.add_argument("--policy", action="append", default=[],
                    help="a policy spec as for `toe-walker evaluate --policy`; repeatable")
    ap.add_argument("--n-per-bin", type=int, default=20,
                    help="held-out episodes per slope bin (default 20)")
    ap.add_argument("--runs-root", default="runs", help="where named policies find their "
                    "files (default runs)")
    ap.add_argument("--decision", choices=("strike", "mid_stance"), default=None,
                    help="the env's decision point (default the id's; rollout needs "
                         "mid_stance)")
    ap.add_argument("--margins", action="store_true",
                    help="print push margins (push_margin) instead, for each --toe at --slope")
    ap.add_argument("--slope", type=float, action="append", help="--margins: slope [rad]")
    ap.add_argument("--toe", type=float, action="append", help="--margins: toe [m]")
    args = ap.parse_args(argv)
    if args.margins:
        print("| slope [rad] | toe [mm] | backward [m/s] | forward [m/s] |\n|---|---|---|---|")
        for slope in args.slope or ():
            for toe in args.toe or ():
                back, fwd = (push_margin(slope, toe, d) for d in (-1, 1))
                print(f"| {slope:g} | {toe * 1000:g} | "
                      + " | ".join("no gait" if m is None else f"{m:.3f}" for m in (back, fwd))
                      + " |")
        return 0
    cset = evaluation_set(args.env, n_per_bin=args.n_per_bin)
    print("| policy | mean steps | " + " | ".join(f"falls {x}" if x != "limit" else x
                                                  for x in LAG_LABELS) + " |")
    print("|---|---:|" + "---:|" * len(LAG_LABELS))
    for spec in args.policy:
        try:
            pol = load_policy(spec, args.env, Path(args.runs_root))
        except ValueError as exc:
            print(f"--policy {spec}: {exc}", file=sys.stderr)
            return 2
        lags, walked = fall_lags(args.env, pol, cset, args.decision)
        mean = sum(walked) / len(walked)
        print(f"| {pol.name} | {mean:.1f} | " + " | ".join(str(lags[x]) for x in LAG_LABELS)
              + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
