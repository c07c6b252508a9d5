"""Evaluation rollouts on a fixed condition set, and their statistics.

One episode per :class:`~agents.conditions.Condition`: ``env.reset(seed=c.seed,
options=c.reset_options())``, then ``policy.reset(env)`` and ``policy.act`` until the
episode ends (a fall: ``terminated``; the registered step limit: ``truncated``).

Per episode: steps walked (completed heel strikes, i.e. env steps that did not end in a
fall), whether the step limit was reached, mean speed [m/s], energy lost per step [J], how
it ended (the env's ``fall_reason`` or ``"step_limit"``). Per policy and slope bin (and
over all): mean and median steps with a bootstrap 95 % CI of the mean (seeded rng, so the
same results give the same CI), share reaching the step limit, mean speed, energy per step,
counts of each ending.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

import toe_env
from toe_env.analytic import integrator
from toe_env.tasks import task

from .conditions import Condition, ConditionSet, check_env_id
from .fileio import write_json, write_output
from .policies.base import walker_kwargs
from .policies.residual import ResidualPolicy
from .policies.sb3 import SB3Policy

BOOTSTRAP_SEED = 12345
N_BOOTSTRAP = 2000


@dataclass
class Episode:
    policy: str
    slope: float
    seed: int
    bin: int
    steps: int
    reached_limit: bool
    ending: str
    speed: float
    energy_per_step: float
    mean_toe: float
    mean_arch: float
    toe_contacts: int = 0
    arch_contacts: int = 0
    #: The body's mean |roll| and mean pitch [deg] at the first touch of each pin kind in
    #: the steps where it touched (``info["touch_angles"]``: the treadmill env; NaN where
    #: the env does not say or the pin never touched).
    toe_touch_roll: float = math.nan
    toe_touch_pitch: float = math.nan
    arch_touch_roll: float = math.nan
    arch_touch_pitch: float = math.nan
    trajectory: list[dict] | None = field(default=None, repr=False)
    #: The ``reset`` options of the episode (``Condition.reset_options``).
    reset_options: dict = field(default_factory=dict)

    def row(self) -> dict:
        """The episode's row of episodes.csv (its reset options are its slope)."""
        d = asdict(self)
        d.pop("trajectory")
        d.pop("reset_options")
        d["slope_deg"] = math.degrees(self.slope)
        return d

    def record(self) -> dict:
        """What a plain loop needs to walk the same episode: ``gym.make(env_id)``, then
        ``reset(seed=seed, options=reset_options)``; and the steps it walked."""
        return {"policy": self.policy, "seed": self.seed, "reset_options": dict(self.reset_options),
                "steps": self.steps, "ending": self.ending}


def make_env(env_id: str, env_kwargs: dict | None = None):
    """``gym.make(env_id, **env_kwargs)`` after the agents' env-id check; the first time
    in a process, says so when numba has yet to compile the walker (a one-off wait)."""

    check_env_id(env_id)
    _announce_first_compile(env_id)
    return gym.make(env_id, **(env_kwargs or {}))


_announced = False


def _announce_first_compile(env_id: str) -> None:
    """On a first run the analytic walker's physics is compiled by numba (a one-off wait,
    docs/agents.md) before the first step; say so on stderr instead of waiting in
    silence. The sign of a compiled cache is numba's index file of the step function
    (``integrator.walk_step-*.nbi``) beside the package's sources."""
    global _announced

    if _announced or env_id not in toe_env.ANALYTIC_ENV_IDS:
        return

    _announced = True
    cache = Path(integrator.__file__).parent / "__pycache__"
    if not any(cache.glob("integrator.walk_step-*.nbi")):
        print("first run: numba compiles the walker's physics once (up to ~2 min); later "
              "runs load it from the cache", file=sys.stderr, flush=True)


def _num(x, default=float("nan")) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return default
    return v


def rollout(env, policy, condition: Condition, record: bool = False,
            max_steps: int | None = None,
            on_step: Callable[[int, dict], None] | None = None) -> Episode:
    """One episode of ``policy`` under ``condition`` on an already made ``env``.
    ``on_step(n, info)``, if given, sees each env step's ``info`` (``n`` counts from 1)."""
    # Every policy starts from the same state with the env's default first-stance heights
    # (the start state of the planar walker is the gait for those heights): the policies
    # differ only in what they choose from the first heel strike on.
    options = condition.reset_options()
    obs, info = env.reset(seed=int(condition.seed), options=options)
    policy.reset(env)
    steps = 0
    speeds, energies, toes, arches = [], [], [], []
    traj: list[dict] | None = [] if record else None
    ending = "step_limit"
    reached = False
    n = 0
    n_toe = n_arch = 0
    touch_angles: dict[str, list[tuple[float, float]]] = {}
    while True:
        action = policy.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        n += 1
        if on_step is not None:
            on_step(n, info)
        if traj is not None:
            traj.append({"step": n, "action": np.asarray(action).tolist(),
                         "obs": np.asarray(obs).tolist(), "reward": float(reward),
                         "terminated": bool(terminated),
                         **{k: (v if isinstance(v, (str, type(None), bool)) else _num(v))
                            for k, v in info.items()
                            if k in ("step_time", "step_length", "speed", "energy_lost",
                                     "toe_height", "arch_height", "fall_reason", "slope")}})
        contacts = tuple(info.get("contacts") or ())
        n_toe += contacts.count("toe")
        n_arch += contacts.count("arch")
        for kind, (roll, pitch) in (info.get("touch_angles") or {}).items():
            touch_angles.setdefault(kind, []).append((abs(roll), pitch))
        if terminated:
            ending = str(info.get("fall_reason") or "fall")
            break
        steps += 1
        speeds.append(_num(info.get("speed")))
        energies.append(_num(info.get("energy_lost")))
        toes.append(_num(info.get("toe_height")))
        arches.append(_num(info.get("arch_height")))
        if truncated or (max_steps is not None and n >= max_steps):
            reached = bool(truncated)
            ending = "step_limit" if truncated else "cut"
            break

    def mean(v):
        v = [x for x in v if x is not None and math.isfinite(x)]
        return float(np.mean(v)) if v else float("nan")

    return Episode(policy=policy.name, slope=float(condition.slope), seed=int(condition.seed),
                   bin=int(condition.bin), steps=steps, reached_limit=reached, ending=ending,
                   speed=mean(speeds), energy_per_step=mean(energies), mean_toe=mean(toes),
                   mean_arch=mean(arches), toe_contacts=n_toe, arch_contacts=n_arch,
                   **_touch_fields(touch_angles),
                   trajectory=traj, reset_options=dict(options))


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _touch_fields(angles: dict[str, list[tuple[float, float]]]) -> dict[str, float]:
    """The Episode's ``<kind>_touch_roll`` / ``_pitch`` [deg] from the (|roll|, pitch)
    [rad] of each step's first touch of each kind."""
    out = {}
    for kind in ("toe", "arch"):
        vals = np.degrees(np.array(angles.get(kind, []), dtype=float).reshape(-1, 2))
        out[f"{kind}_touch_roll"], out[f"{kind}_touch_pitch"] = (
            (float(vals[:, 0].mean()), float(vals[:, 1].mean())) if len(vals)
            else (math.nan, math.nan))
    return out


def policy_env_kwargs(policy, env_id: str) -> dict:
    """The env arguments beyond the condition set's that ``policy`` is evaluated with on
    ``env_id``: the physically different walker a baseline needs
    (:func:`agents.policies.base.walker_kwargs`: the no-toe baseline's retracted pins),
    and the interface a trained agent was trained on (its run's
    :func:`agents.rundir.trained_interface`; a residual agent's own). ``{}`` for every
    other policy: the evaluation decides how the env is built, not the policy."""
    agent = policy.agent if isinstance(policy, ResidualPolicy) else policy
    trained = agent.trained_interface if isinstance(agent, SB3Policy) else {}
    return {**walker_kwargs(policy, env_id), **trained}


def run_policy(env_id: str, policy, cset: ConditionSet, progress: bool = False,
               env=None, desc: str | None = None) -> list[Episode]:
    """Every condition of ``cset`` once, in order (deterministic for a given policy), on the
    set's own id ``cset.env_id`` (``env_id`` itself, or its course variant for a course set:
    :func:`agents.conditions.evaluation_set` with ``course``): on ``env`` or, without one or
    when the policy needs other env arguments (:func:`policy_env_kwargs`), on an env made
    with the set's and those."""
    if env_id != cset.env_id and cset.env_id != task(env_id).course_id:
        raise ValueError(f"the condition set {cset.name!r} is on {cset.env_id!r}, not on "
                         f"{env_id!r} or its course")
    env_id = cset.env_id
    extra = policy_env_kwargs(policy, env_id)
    own = env is None or bool(extra)
    if own:
        env = make_env(env_id, {**cset.env_kwargs, **extra})
    it: Iterable[Condition] = cset.conditions
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=desc or f"evaluate {policy.name}", unit="ep", leave=False)
    try:
        return [rollout(env, policy, c) for c in it]
    finally:
        if own:
            env.close()


def bootstrap_ci(x: Sequence[float] | np.ndarray, n_boot: int = N_BOOTSTRAP, seed: int = BOOTSTRAP_SEED,
                 level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean, with a seeded Generator."""
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = a[rng.integers(0, a.size, size=(n_boot, a.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def summarise_group(eps: Sequence[Episode]) -> dict:
    steps = np.array([e.steps for e in eps], dtype=float)
    lo, hi = bootstrap_ci(steps)
    endings: dict[str, int] = {}
    for e in eps:
        endings[e.ending] = endings.get(e.ending, 0) + 1

    def fmean(vals):
        v = np.array([x for x in vals if math.isfinite(x)])
        return float(v.mean()) if v.size else float("nan")

    # Env steps taken: the completed ones and, in an episode that ended in a fall, the
    # step that fell (its contacts count too).
    taken = sum(e.steps + (e.ending not in ("step_limit", "cut")) for e in eps)
    toe_c, arch_c = sum(e.toe_contacts for e in eps), sum(e.arch_contacts for e in eps)
    return {"n": len(eps), "mean_steps": float(steps.mean()) if len(eps) else float("nan"),
            "median_steps": float(np.median(steps)) if len(eps) else float("nan"),
            "ci_low": lo, "ci_high": hi,
            "share_limit": float(np.mean([e.reached_limit for e in eps])) if eps else float("nan"),
            "speed": fmean([e.speed for e in eps]),
            "energy_per_step": fmean([e.energy_per_step for e in eps]),
            "toe_contacts": int(toe_c), "arch_contacts": int(arch_c), "env_steps": int(taken),
            # the share of env steps in which each pin touched (either foot)
            "toe_touch_share": toe_c / taken if taken else float("nan"),
            "arch_touch_share": arch_c / taken if taken else float("nan"),
            # the body at first touch [deg], the mean of the episodes' means (None where
            # no episode has one: the env gives no angles, or the pin never touched)
            **{f"{k}_touch_{a}": _finite_or_none(fmean([getattr(e, f"{k}_touch_{a}")
                                                         for e in eps]))
               for k in ("toe", "arch") for a in ("roll", "pitch")},
            "endings": dict(sorted(endings.items()))}


def summarise(episodes: Sequence[Episode], cset: ConditionSet) -> list[dict]:
    """Rows per (policy, slope bin) and (policy, 'all')."""
    rows = []
    policies = list(dict.fromkeys(e.policy for e in episodes))
    for p in policies:
        mine = [e for e in episodes if e.policy == p]
        for b in cset.bins:
            eb = [e for e in mine if e.bin == b]
            if eb:
                rows.append({"policy": p, "condition": cset.bin_label(b), "bin": b,
                             "slope_deg": float(np.mean([math.degrees(e.slope) for e in eb])),
                             **summarise_group(eb)})
        rows.append({"policy": p, "condition": "all", "bin": -1, "slope_deg": None,
                     **summarise_group(mine)})
    return rows


def write_results(out_dir: str | Path, episodes: Sequence[Episode], cset: ConditionSet,
                  policies_meta: list[dict] | None = None, extra: dict | None = None) -> dict:
    """Write ``episodes.csv``, ``summary.csv`` and ``summary.json`` in ``out_dir``."""
    out = Path(out_dir)
    rows = summarise(episodes, cset)
    ep_rows = [e.row() for e in episodes]
    flat = [{**{k: v for k, v in r.items() if k != "endings"},
             "endings": ";".join(f"{k}={v}" for k, v in r["endings"].items())} for r in rows]
    doc = {"env_id": cset.env_id, "condition_set": cset.as_dict(), "policies": policies_meta or [],
           "bootstrap": {"n": N_BOOTSTRAP, "seed": BOOTSTRAP_SEED, "level": 0.95},
           "summary": rows, **(extra or {})}
    # each file written whole or kept elsewhere (agents.fileio.write_output)
    if ep_rows:
        write_output(out / "episodes.csv", _csv_text(ep_rows))
    write_output(out / "summary.csv", _csv_text(flat))
    write_json(out / "summary.json", doc)
    return doc


def _csv_text(rows: Sequence[dict]) -> str:
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def touch_share_text(row: dict, pin: str) -> str:
    """A summary row's share of steps in which ``pin`` touched, as "35 %" (n/a in rows
    written before the shares were recorded, or without steps)."""
    v = row.get(f"{pin}_touch_share")
    return "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.0f} %"


def format_table(rows: Sequence[dict], condition: str = "all") -> str:
    """Markdown table of the rows for one condition (rows as :func:`summarise` makes them
    or as read back from summary.json, where a NaN is null: shown as n/a)."""
    def f(x, fmt=".1f", scale=1.0):
        return "n/a" if x is None or not math.isfinite(x) else format(scale * x, fmt)

    head = ("| policy | mean steps | 95 % CI | median | reach limit | speed [m/s] | "
            "energy/step [J] | toe touches [% of steps] | arch touches [% of steps] | endings |\n"
            "|---|---:|---|---:|---:|---:|---:|---:|---:|---|\n")
    body = ""
    for r in rows:
        if r["condition"] != condition:
            continue
        ends = ", ".join(f"{k} {v}" for k, v in r["endings"].items())
        body += (f"| {r['policy']} | {f(r['mean_steps'])} | [{f(r['ci_low'])}, "
                 f"{f(r['ci_high'])}] | {f(r['median_steps'], '.0f')} | "
                 f"{f(r['share_limit'], '.0f', 100)} % | {f(r['speed'], '.3f')} | "
                 f"{f(r['energy_per_step'], '.4f')} | {touch_share_text(r, 'toe')} | "
                 f"{touch_share_text(r, 'arch')} | {ends} |\n")
    return head + body
