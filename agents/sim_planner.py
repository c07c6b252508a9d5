"""A planner that uses the PyBullet simulator itself as its model: the headroom of
per-swing pin heights on the treadmill task (``TreadmillWalker-v1`` of
:mod:`toe_env.tasks`).

At each decision (each env step: a heel strike has just happened and the action sets the
pins of the foot now leaving the belt) :class:`SimPlanner` saves the env's own world
(:mod:`toe_env.bullet.snapshot`: PyBullet ``saveState`` plus the walk's Python-side
bookkeeping), and for every candidate (toe, arch) of its grid:

1. restores the saved world;
2. commands the candidate on the swing foot and runs the walk to the next heel strike
   (``TreadmillWalk.step``, the env's own physics step), then ``horizon - 1`` more steps
   with the ``continuation`` heights on each new swing foot (the same for every
   candidate; flush by default); with a ``law`` (a
   :class:`toe_env.bullet.disturbance.DisturbanceLaw`), a disturbance drawn from it after
   each rollout step, the same draws for every candidate of a decision (the planner knows
   the law, not the draws the episode will meet);
3. scores the rollout (``cost="gait"``, the default): (steps completed, out of
   ``horizon``; then the margin, minus the distance of the last completed step to the
   reference gait: ``|speed - ref_speed| / speed_scale + ||roll_rate| - ref_roll_rate| /
   roll_rate_scale``, speed over the belt [m/s] and the hip axle's roll rate at the
   strike [rad/s]: the walks end by coming to rest, the forward speed and the sideways
   rocking dying out). ``cost="survival"``: steps completed only, so the first candidate
   of the grid (the flush pins by default) stays unless another walks further within the
   horizon.

What it measured (grids, horizons, seeds and figures):
docs/journal/2026-12-22-treadmill-headroom.md.

It keeps the best candidate (ties to the earlier one in the grid: the flush pins come
first in the default grid), restores the world and returns that candidate's action. The env then takes the
step itself. The restore puts back every position, velocity and piece of bookkeeping
exactly, but not all of PyBullet's contact caches (:mod:`toe_env.bullet.snapshot`), so
the step the env takes can differ from the chosen rollout's first step by about 1e-5 in
the state when a contact began or ended in that rollout.

Without a disturbance after the launch (``gym.make("toe_env:TreadmillWalker-v1",
lateral_push_std=0.0)``: the belt-speed law is deterministic) the rollouts are near-exact
predictions: an upper reference for a height policy of this decision point and horizon,
not a controller (it reads the world). ``TreadmillWalker-v1`` itself pushes the hip
sideways after every strike (``lateral_push_std``, drawn from the env's seed): give the
planner that law (``DisturbanceLaw("push_y", 0.03)``) for its rollouts, whose draws are
its own, not the episode's: :func:`task_planner` does (``--policy sim-planner``, the
planner rung of ``toe-walker compare`` on the treadmill ids).

Cost per decision: ``len(candidates) * samples * horizon`` walking steps plus one save and
``len(candidates) * samples + 1`` restores (measured in the journal entry).

The policy protocol of :mod:`agents.policies` (``name``, ``reset(env)``, ``act(obs,
info)``, ``as_dict``); imports only ``toe_env``, Gymnasium and numpy.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec

from toe_env.bullet import snapshot
from toe_env.bullet.disturbance import DisturbanceLaw
from toe_env.bullet.tuned import TUNED_PINS
from toe_env.tasks import HELDOUT_SEED_BASE, task

#: Toe pin heights [m] of the default grid. The toe pin sits 53 mm ahead of the runners'
#: lowest point on 0.444 m runners: above R - sqrt(R^2 - d^2) = 3.2 mm it never touches
#: (docs/bullet.md, "Pins"), so 4 mm stands for "off".
DEFAULT_TOE = (0.0, 0.0008, 0.0016, 0.004)
#: Arch pin heights [m] of the default grid: 21 mm outside the runner it never touches
#: above 0.5 mm, so 0.6 mm stands for "off".
DEFAULT_ARCH = (0.0, 0.00025, 0.0006)
#: Steps of each rollout: the candidate's swing and landing, its stance, one more.
DEFAULT_HORIZON = 3
#: The reference gait (the flush pins' walk of launch seed 1_000_000, steps 10-300):
#: speed over the belt [m/s] and |roll rate| at the strike [rad/s].
REF_SPEED = 0.196
REF_ROLL_RATE = 1.9
SPEED_SCALE = 0.05
ROLL_RATE_SCALE = 0.5


class SimPlanner:
    """The simulator planner of the module docstring.

    Args:
        toe, arch: candidate heights [m] of each pin; the grid is their product, toe-major.
        horizon: walking steps of each rollout (>= 1).
        continuation: (toe, arch) [m] on each later swing foot of a rollout.
        cost: ``"gait"`` or ``"survival"`` (module docstring, item 3).
        law: a :class:`~toe_env.bullet.disturbance.DisturbanceLaw` the rollouts meet after
            each step (None: none); its draws come from ``numpy.random.default_rng((seed,
            decision))``, the same for every candidate of a decision.
        samples: rollouts per candidate (>= 1), each with its own draws of ``law`` (the
            same ``samples`` draw sequences for every candidate); a candidate's score is
            the mean over them of (steps completed, margin). Without a law every rollout of
            a candidate is the same, so ``samples`` must be 1.
        name: shown in reports.

    After ``act``: ``last_scores`` (one (steps, margin) per candidate, grid order; means
    over the samples),
    ``last_choice`` (the chosen (toe, arch) [m]), ``decision_seconds`` (wall time of
    each decision so far in the episode) and ``rollout_steps`` (walking steps simulated).
    """

    def __init__(self, toe: Sequence[float] = DEFAULT_TOE, arch: Sequence[float] = DEFAULT_ARCH,
                 horizon: int = DEFAULT_HORIZON, continuation: tuple[float, float] = (0.0, 0.0),
                 law=None, seed: int | None = 0, cost: str = "gait",
                 name: str = "sim planner", samples: int = 1):
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"horizon must be an integer >= 1 steps, got {horizon!r}")
        if not (isinstance(samples, int) and samples >= 1):
            raise ValueError(f"samples must be an integer >= 1, got {samples!r}")
        if samples > 1 and law is None:
            raise ValueError(f"samples={samples} needs a disturbance law: without one every "
                             "rollout of a candidate is the same")
        self.samples = samples
        for label, hs in (("toe", toe), ("arch", arch), ("continuation", continuation)):
            if not hs or not all(isinstance(h, (int, float)) and math.isfinite(h) and h >= 0
                                 for h in hs):
                raise ValueError(f"{label} heights must be finite numbers >= 0 m, got {hs!r}")
        self.candidates = [(float(t), float(a)) for t in toe for a in arch]
        self.horizon = horizon
        self.continuation = (float(continuation[0]), float(continuation[1]))
        if cost not in ("gait", "survival"):
            raise ValueError(f"cost must be 'gait' or 'survival', got {cost!r}")
        self.cost = cost
        self.law = law
        #: ``seed=None``: each episode's draws are seeded from its first observation (so a
        #: planner run inside an evaluation job, which does not know the episode's seed,
        #: meets the same draws wherever the episode runs).
        self.seed_from_episode = seed is None
        self.seed = 0 if seed is None else int(seed)
        self._cont = self.continuation  # (as the env maps it: set at each act)
        self.name = name
        self._env = None
        self.last_scores: list[tuple[float, float]] = []
        self.last_choice: tuple[float, float] | None = None
        self.decision_seconds: list[float] = []
        self.rollout_steps = 0

    # ---- the env's action <-> height map (its interface's, absolute or relative) ------
    def _action(self, toe: float, arch: float) -> np.ndarray:
        return self._interface.action_for_heights(toe, arch)

    def _heights(self, action: np.ndarray) -> tuple[float, float]:
        """The heights [m] the env sets for ``action``, computed as the env does."""
        h = self._interface.heights_from_action(action)
        return float(h[0]), float(h[1])

    # ---- policy protocol ---------------------------------------------------------------
    def reset(self, env) -> None:
        self._env = env
        self._interface = env.unwrapped.interface
        if self.seed_from_episode:  # (the same draws whichever process runs the episode)
            obs, _ = self._interface.observe()
            self.seed = int.from_bytes(hashlib.blake2b(obs.tobytes(), digest_size=8).digest(),
                                       "little")
        self._ranges = self._interface.height_ranges()
        for t, a in self.candidates + [self.continuation]:
            (t0, t1), (a0, a1) = self._ranges
            if not (t0 <= t <= t1 and a0 <= a <= a1):
                raise ValueError(f"candidate ({t}, {a}) m is outside the env's pin travel "
                                 f"{self._ranges}")
        self.decision_seconds = []
        self.rollout_steps = 0

    def score(self, walk, heights: tuple[float, float],
              draws: Sequence[float | None] = ()) -> tuple[int, float]:
        """(steps completed, margin) of one rollout from the walk's state now;
        ``draws[k]`` (if any) is the disturbance applied after its step k."""
        last = None
        done = 0
        for k in range(self.horizon):
            walk.command_swing_pins(*(heights if k == 0 else self._cont))
            res = walk.step()
            self.rollout_steps += 1
            if res.event == "fall":
                break
            done += 1
            last = res
            if k < len(draws) and draws[k] is not None and k + 1 < self.horizon:
                self.law.apply(walk, draws[k])
        if last is None:
            return 0, -math.inf
        if self.cost == "survival":
            return done, 0.0
        _, rates = walk.body_angles()
        margin = -(abs(last.speed - REF_SPEED) / SPEED_SCALE
                   + abs(abs(float(rates[0])) - REF_ROLL_RATE) / ROLL_RATE_SCALE)
        return done, margin

    def act(self, obs, info) -> np.ndarray:
        if self._env is None:
            raise RuntimeError("call reset(env) before act()")
        t_start = time.perf_counter()
        walk = self._env.unwrapped.plant.walk
        self._cont = self._heights(self._action(*self.continuation))
        actions = [self._action(t, a) for t, a in self.candidates]
        draws: list[list[float | None]] = [[]]
        if self.law is not None:
            rng = np.random.default_rng((self.seed, len(self.decision_seconds)))
            draws = [[self.law.draw(rng) for _ in range(self.horizon)]
                     for _ in range(self.samples)]
        snap = snapshot.save(walk)
        try:
            scores = []
            for act in actions:
                runs = []
                for d in draws:
                    runs.append(self.score(walk, self._heights(act), d))
                    snapshot.restore(walk, snap)
                scores.append(runs[0] if len(runs) == 1 else
                              (float(np.mean([r[0] for r in runs])),
                               float(np.mean([r[1] for r in runs]))))
        finally:
            snapshot.discard(walk, snap)
        best = max(range(len(scores)), key=lambda i: (scores[i], -i))
        self.last_scores = scores
        self.last_choice = self.candidates[best]
        self.decision_seconds.append(time.perf_counter() - t_start)
        return actions[best].copy()

    def as_dict(self) -> dict:
        return {"kind": "sim_planner", "name": self.name, "candidates": self.candidates,
                "horizon": self.horizon, "continuation": list(self.continuation),
                "law": None if self.law is None else vars(self.law), "seed": self.seed,
                "cost": self.cost, "samples": self.samples}


def task_planner(env_id: str) -> SimPlanner:
    """The planner as a rung of ``toe-walker compare`` and ``--policy sim-planner`` on a
    treadmill task: the grid built around the tuned pins (toe {0.8, 0, 1.6, 4} mm x arch
    {0, 0.6} mm, the tuned pins first, so ties keep them; the same on each later swing
    foot of a rollout), 2-strike rollouts, the gait cost, and rollouts that meet the
    task's own sideways pushes (``lateral_push_std`` of :mod:`toe_env.tasks`) with draws of
    their own, seeded from each episode (the one of the journal's measurements that beat
    the best fixed pins under these pushes: docs/journal/2026-12-22-treadmill-headroom.md)."""
    std = float(task(env_id).kwargs.get("lateral_push_std", 0.0))
    toe0 = round(TUNED_PINS[0], 4)
    return SimPlanner(toe=(toe0, 0.0, 0.0016, 0.004), arch=(0.0, 0.0006), horizon=2,
                      continuation=(toe0, 0.0),
                      law=DisturbanceLaw("push_y", std) if std > 0 else None, seed=None,
                      name="sim planner")


# ---- measurement: planner against fixed pins on held-out launches ------------------------

#: The task measured by default (its spec in :mod:`toe_env.tasks`).
DEFAULT_TASK = "TreadmillWalker-v1"
#: Seeds of the held-out launches: ``reset(seed=HELD_OUT_SEED + i)``, as the reports.
HELD_OUT_SEED = HELDOUT_SEED_BASE


class FixedPins:
    """The same (toe, arch) heights [m] on every swing foot; None: retracted (the top of
    the travel). ``FixedPins(0.0, 0.0)`` is the hand-tuned flush pins, ``FixedPins(None,
    None)`` "no toe"."""

    def __init__(self, toe: float | None, arch: float | None, name: str):
        self.toe, self.arch, self.name = toe, arch, name
        self._action: np.ndarray | None = None

    def reset(self, env) -> None:
        self._action = env.unwrapped.interface.action_for_heights(self.toe, self.arch)

    def act(self, obs, info) -> np.ndarray:
        if self._action is None:
            raise RuntimeError("call reset(env) before act()")
        return self._action.copy()

    def as_dict(self) -> dict:
        return {"kind": "fixed", "name": self.name, "toe": self.toe, "arch": self.arch}


def make_task_env(task_id: str = DEFAULT_TASK, **overrides):
    """``gym.make`` of the task ``task_id`` of :mod:`toe_env.tasks` (its entry point,
    keyword arguments and step limit; registered or not), ``overrides`` on top of its
    keyword arguments."""
    t = task(task_id)
    spec = EnvSpec(id=t.id, entry_point=t.entry_point, max_episode_steps=t.max_episode_steps,
                   kwargs={**t.kwargs, **overrides})
    return gym.make(spec)


def run_episode(env, policy, seed: int, options: dict | None = None, law=None) -> dict:
    """One episode of ``policy`` from ``env.reset(seed=seed, options=options)``: steps,
    ending (fall code or "limit"), wall time, and the planner's choices if it has any.

    ``law`` (a :class:`toe_env.bullet.disturbance.DisturbanceLaw`): after the launch and
    after each strike a disturbance drawn from ``numpy.random.default_rng((seed, 1))`` is
    applied to the env's world, before the policy's next decision (the same draws for
    every policy: common random numbers; the observation handed to the policy is the one
    from before the disturbance, the planner reads the world itself)."""
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed, options=options)
    policy.reset(env)
    rng = np.random.default_rng((seed, 1))
    steps, choices, applied = 0, [], 0
    end = "limit"
    if law is not None:  # the first stance meets one too
        v = law.draw(rng)
        if v is not None:
            law.apply(env.unwrapped.plant.walk, v)
            applied += 1
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if law is not None and not (terminated or truncated):
            v = law.draw(rng)
            if v is not None:
                law.apply(env.unwrapped.plant.walk, v)
                applied += 1
        if getattr(policy, "last_choice", None) is not None:
            choices.append(policy.last_choice)
        if terminated:
            end = info["fall_reason"]
            break
        steps += 1
        if truncated:
            break
    out = {"seed": seed, "steps": steps, "end": end, "seconds": time.perf_counter() - t0,
           "disturbances": applied}
    if choices:
        out["choices"] = [[round(t * 1e3, 3), round(a * 1e3, 3)] for t, a in choices]
        out["decision_seconds_mean"] = float(np.mean(policy.decision_seconds))
        out["rollout_steps"] = policy.rollout_steps
    return out


def bootstrap_ci(values: Sequence[float], n_boot: int = 10_000, seed: int = 0,
                 level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lower, upper): percentile bootstrap CI of the mean."""
    v = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, len(v), size=(n_boot, len(v)))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return float(v.mean()), float(lo), float(hi)


def summarise(paths: Sequence[str]) -> list[str]:
    """Lines comparing the JSON-line files ``paths`` (episodes of :func:`main`) on the
    seeds they all have: each file's mean steps with its bootstrap CI, and its paired
    ratio to the first file's mean (bootstrap over seeds, the same resampled seeds for
    both)."""
    import json

    runs = []
    for p in paths:
        with open(p) as fh:
            runs.append({r["seed"]: r["steps"] for r in map(json.loads, fh)})
    seeds = sorted(set.intersection(*(set(r) for r in runs)))
    base = np.array([runs[0][s] for s in seeds], dtype=float)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(seeds), size=(10_000, len(seeds)))
    lines = [f"{len(seeds)} common seeds ({seeds[0]}..{seeds[-1]})"]
    for p, r in zip(paths, runs, strict=True):
        v = np.array([r[s] for s in seeds], dtype=float)
        m, lo, hi = bootstrap_ci(v.tolist())
        ratios = v[idx].mean(axis=1) / np.maximum(base[idx].mean(axis=1), 1e-9)
        rlo, rhi = np.quantile(ratios, [0.025, 0.975])
        lines.append(f"{p}: mean {m:.1f} [{lo:.1f}, {hi:.1f}], median {np.median(v):.0f}; "
                     f"ratio to the first {v.mean() / max(base.mean(), 1e-9):.2f} "
                     f"[{rlo:.2f}, {rhi:.2f}]")
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m agents.sim_planner --policy planner --episodes 10 --out F.jsonl``: one
    JSON line per episode (appended as each ends), then the mean with a bootstrap CI.
    Episode i is ``reset(seed=HELDOUT_SEED_BASE + i)`` of the task (toe_env.tasks).
    ``python -m agents.sim_planner summarise A.jsonl B.jsonl ...``: :func:`summarise`."""
    import argparse
    import json
    import sys

    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["summarise"]:  # python -m agents.sim_planner summarise A.jsonl B.jsonl
        print("\n".join(summarise(argv[1:])))
        return
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--policy", choices=("fixed", "none", "planner"), required=True,
                    help="fixed: fixed pins (--pins; the tuned flush pins by default); none:"
                         " both pins retracted (no toe); planner: SimPlanner")
    ap.add_argument("--task", default=DEFAULT_TASK, help="a task id of toe_env.tasks")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--first", type=int, default=0, help="first episode index i")
    ap.add_argument("--horizon", type=int, default=DEFAULT_HORIZON)
    ap.add_argument("--samples", type=int, default=1,
                    help="planner: rollouts per candidate, each with its own disturbance draws"
                         " (needs a law: --disturbance or the task's own pushes)")
    ap.add_argument("--cost", choices=("gait", "survival"), default="gait",
                    help="the planner's score of a rollout (SimPlanner)")
    ap.add_argument("--env-kwargs", default="{}",
                    help="JSON of env constructor arguments on top of the task's")
    ap.add_argument("--reset-options", default=None,
                    help="JSON of reset options applied to every episode")
    ap.add_argument("--disturbance", default=None,
                    help="JSON of a DisturbanceLaw, e.g. '{\"kind\": \"push_x\", \"size\": 0.05}',"
                         " applied to each episode after every step; the planner's rollouts meet"
                         " the same law (their own draws). Without it the planner's rollouts meet"
                         " the env's own sideways pushes (lateral_push_std), if any")
    ap.add_argument("--pins", default="0,0", help="fixed: the (toe, arch) heights [m],"
                    " comma-separated (default flush)")
    ap.add_argument("--continuation", default="0,0", help="planner: the (toe, arch) [m] on"
                    " each later swing foot of a rollout, comma-separated")
    ap.add_argument("--toe", default=None, help="planner toe grid [m], comma-separated"
                    " (its order is the grid's: ties go to the first)")
    ap.add_argument("--arch", default=None, help="planner arch grid [m], comma-separated")
    ap.add_argument("--out", default=None, help="append the episodes here (JSON lines)")
    args = ap.parse_args(argv)
    env = make_task_env(args.task, **json.loads(args.env_kwargs))
    law = None
    if args.disturbance:
        law = DisturbanceLaw(**json.loads(args.disturbance))
    push = float(env.unwrapped.plant.lateral_push_std)
    plan_law = law if law is not None else (DisturbanceLaw("push_y", push) if push > 0
                                            else None)
    def grid(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
        return tuple(float(x) for x in text.split(",")) if text else default

    toe_h, arch_h = (float(x) for x in args.pins.split(","))
    c_toe, c_arch = (float(x) for x in args.continuation.split(","))
    cont = (c_toe, c_arch)
    policies = {"fixed": lambda: FixedPins(toe_h, arch_h, f"fixed pins {args.pins} m"),
                "none": lambda: FixedPins(None, None, "no toe"),
                "planner": lambda: SimPlanner(grid(args.toe, DEFAULT_TOE),
                                              grid(args.arch, DEFAULT_ARCH),
                                              horizon=args.horizon, law=plan_law,
                                              cost=args.cost, continuation=cont,
                                              samples=args.samples)}
    policy = policies[args.policy]()
    opts = json.loads(args.reset_options) if args.reset_options else None
    rows = []
    try:
        for i in range(args.first, args.first + args.episodes):
            if isinstance(policy, SimPlanner):
                policy.seed = HELD_OUT_SEED + i
            row = run_episode(env, policy, HELD_OUT_SEED + i, opts, law)
            row.update(policy=args.policy, task=args.task, horizon=args.horizon, cost=args.cost,
                       samples=args.samples if args.policy == "planner" else None,
                       pins=args.pins if args.policy == "fixed" else None,
                       continuation=args.continuation if args.policy == "planner" else None,
                       grid=getattr(policy, "candidates", None), env_kwargs=args.env_kwargs,
                       reset_options=args.reset_options, disturbance=args.disturbance)
            rows.append(row)
            line = json.dumps(row)
            print(line if args.out is None else
                  f"episode {i}: {row['steps']} steps, {row['end']}, {row['seconds']:.0f} s",
                  flush=True)
            if args.out:
                with open(args.out, "a") as fh:
                    fh.write(line + "\n")
    finally:
        env.close()
    m, lo, hi = bootstrap_ci([r["steps"] for r in rows])
    print(f"{args.policy}: mean {m:.1f} [{lo:.1f}, {hi:.1f}] steps over {len(rows)} episodes")


if __name__ == "__main__":
    main()
