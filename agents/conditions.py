"""The fixed sets of conditions that tuning and evaluation run on, defined in one place.

Every episode of the evaluation (and of the hand-tuning) is fully fixed by a
:class:`Condition`: the slope, passed as ``reset(options={"slope": ...})``, and the reset
seed, which seeds the env's own ``np_random`` and with it the initial perturbation
(``init_noise``) and the pushes (``push_prob``, ``push_std``) the env draws during the
episode. The env kwargs of each set (how large the perturbations and pushes are) are part
of the set, so a set means the same thing wherever it is used.

Seed bases (documented, disjoint):

- :data:`EVAL_SEED_BASE` = 1_000_000: the held-out evaluation set. Nothing else uses
  seeds in ``[EVAL_SEED_BASE, EVAL_SEED_BASE + 100_000)``.
- :data:`TUNE_SEED_BASE` = 2_000_000: the hand-tuning set (``tune-heights``), in two
  disjoint parts: the fitting episodes, seeds from ``TUNE_SEED_BASE``, which the height
  search scores, and the validation episodes, seeds from :data:`VALIDATION_SEED_BASE` =
  2_050_000, which only choose between the heights the search found (global or per slope:
  agents/hand_tuning.py); ``tuning_set(env_id, part=...)``.
- Training uses the ``--seed`` given to ``train`` (default 0) for the vector env, i.e.
  seeds ``seed .. seed + n_envs - 1`` and then the envs' own continuing random streams;
  :func:`check_training_seed` refuses training seeds inside the two ranges above.

The held-out course (``evaluation_set(env_id, course=True)``, ``toe-walker evaluate
--course``): the held-out set's episodes (same slopes, seeds and disturbances) with the
slope changing along each episode, the env kwargs of :data:`COURSES` added: the condition's
slope is then the slope of the first segment (docs/env.md, "Slope courses").

Slopes: the evaluation set sits at the centres of :data:`N_SLOPE_BINS` equal bins across
the env's slope range; the tuning set sits at a quarter bin on either side of each centre,
so no tuning slope is an evaluation slope. Training draws slopes continuously from the
env's ``slope_range`` (a set of measure zero is shared with evaluation). An env whose
slope is fixed (a ``slope_range`` of width 0, e.g. ``TreadmillWalker-v0`` on its 5.5 deg
belt) gets one bin (:func:`bin_edges`): five bins would be five copies of one slope.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import math
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np

import toe_env

#: The embedded default of the main job (``toe-walker compare``): the planar analytic
#: walker; ``--env`` picks any other id (the 3D ids start on their gait, docs/env.md).
DEFAULT_ENV = "ToeWalkerPlanar-v0"

EVAL_SEED_BASE = 1_000_000
TUNE_SEED_BASE = 2_000_000
SEED_RANGE = 100_000
#: The validation part of the tuning set: inside the tuning seed range (so training seeds
#: stay out of it), past every fitting seed (``TUNE_SEED_BASE + 1000 * bin + i``).
VALIDATION_SEED_BASE = TUNE_SEED_BASE + SEED_RANGE // 2
#: The parts of the tuning set (:func:`tuning_set`) and their seed bases.
TUNING_PARTS = {"fit": TUNE_SEED_BASE, "validation": VALIDATION_SEED_BASE}

N_SLOPE_BINS = 5
"""Number of slope bins of the evaluation and tuning sets of an env that draws its slope
from a range (one bin where the slope is fixed: :func:`bin_edges`)."""

MAX_PER_BIN = 1000
"""Most episodes per slope bin: seeds are ``base + 1000 * bin + i``, so more would run
into the next bin's seeds."""

#: Disturbances of the held-out and tuning sets (env constructor kwargs) per env id; only
#: the kwargs the env accepts are used (:func:`supported_kwargs`). The planar sizes were
#: picked so that the best fixed heights walked a part, not all, of the planar id's former
#: 100-step limit (the limit is now 1,000, the sizes are kept; what they walked: the
#: planar reports of docs/compare/ and docs/agents.md). The 3D ids: those they are
#: registered with (toe_env/__init__.py), 1e-3 off their gait and rare 2 mm/s pushes (what
#: the paper's toe and the LQR walk under them: docs/env.md, "The 3D task").
DISTURBANCES: dict[str, dict] = {
    "ToeWalker-v0": {"init_noise": 0.001, "push_prob": 0.05, "push_std": 0.002},
    "ToeWalkerToeOnly-v0": {"init_noise": 0.001, "push_prob": 0.05, "push_std": 0.002},
    "ToeWalkerPlanar-v0": {"init_noise": 0.005, "push_prob": 0.1, "push_std": 0.02},
    "TreadmillWalker-v0": {"launch_noise": 0.05},
}

#: The held-out course per env id (env kwargs added to :data:`DISTURBANCES`' for
#: ``evaluation_set(..., course=True)``): the planar walker's slope changes every 10 steps,
#: each new segment's slope drawn uniformly from the env's slope range, so that one fixed
#: height cannot suit a whole walk (how far they walk on it and on the plain held-out
#: set: docs/compare/ToeWalkerPlanar-v0-course-quick and docs/env.md, "Slope courses").
#: Only the planar model takes a course.
COURSES: dict[str, dict] = {
    "ToeWalkerPlanar-v0": {"slope_course": {"kind": "piecewise", "segment_steps": 10}},
}

#: Slope ranges [rad] for envs whose own default range should not be used (none so far:
#: every env's ``slope_range`` default is read from the env).
SLOPE_RANGES: dict[str, tuple[float, float]] = {}


@dataclass(frozen=True)
class Condition:
    """One episode's conditions: slope [rad] and reset seed; ``bin`` indexes the slope bin."""

    slope: float
    seed: int
    bin: int

    @property
    def slope_deg(self) -> float:
        return math.degrees(self.slope)

    def reset_options(self) -> dict:
        return {"slope": float(self.slope)}

    def options_for(self, env_id: str) -> dict:
        return self.reset_options() if slope_option_supported(env_id) else {}


@dataclass(frozen=True)
class ConditionSet:
    """A named list of conditions plus the env kwargs every episode of it runs with."""

    name: str
    env_id: str
    conditions: tuple[Condition, ...]
    env_kwargs: dict = field(default_factory=dict)
    bin_edges: tuple[float, ...] = ()

    def __len__(self) -> int:
        return len(self.conditions)

    @property
    def bins(self) -> list[int]:
        return sorted({c.bin for c in self.conditions})

    def bin_label(self, b: int) -> str:
        """The bin's slopes [deg], e.g. ``"1.25-1.35 deg"`` (``"5.50 deg"`` for a bin of one
        slope)."""
        lo, hi = math.degrees(self.bin_edges[b]), math.degrees(self.bin_edges[b + 1])
        return f"{lo:.2f} deg" if hi == lo else f"{lo:.2f}-{hi:.2f} deg"

    def bin_slope(self, slope: float) -> int:
        """Index of the bin a slope falls in (clipped to the outer bins)."""
        edges = np.asarray(self.bin_edges)
        return int(np.clip(np.searchsorted(edges, slope, side="right") - 1, 0, len(edges) - 2))

    def as_dict(self) -> dict:
        return {"name": self.name, "env_id": self.env_id, "env_kwargs": dict(self.env_kwargs),
                "bin_edges": list(self.bin_edges),
                "conditions": [asdict(c) for c in self.conditions]}

    @classmethod
    def from_dict(cls, d: dict) -> ConditionSet:
        """The set :meth:`as_dict` wrote (e.g. the ``condition_set`` of a summary.json)."""
        return cls(d["name"], d["env_id"], tuple(Condition(**c) for c in d["conditions"]),
                   dict(d.get("env_kwargs", {})), tuple(float(e) for e in d["bin_edges"]))


def slope_range(env_id: str) -> tuple[float, float]:
    """The env's own default slope range [rad] (its plant's ``slope_range``: the range
    its reset draws the slope from; (s, s) for a fixed slope s)."""
    if env_id in SLOPE_RANGES:
        return SLOPE_RANGES[env_id]

    env = gym.make(env_id)
    try:
        lo, hi = env.get_wrapper_attr("plant").slope_range
        return (float(lo), float(hi))
    finally:
        env.close()


def slope_option_supported(env_id: str) -> bool:
    """Whether ``env_id``'s reset takes the option ``"slope"`` [rad]: every registered env
    does (the analytic and the treadmill env alike)."""

    return env_id in toe_env.ENV_IDS


def bin_edges(env_id: str, n_bins: int | None = None) -> np.ndarray:
    """The ``n_bins + 1`` edges [rad] of equal bins across the env's slope range; by
    default :data:`N_SLOPE_BINS` bins, or one where the range has width 0 (a fixed slope)."""
    lo, hi = slope_range(env_id)
    if n_bins is None:
        n_bins = N_SLOPE_BINS if hi > lo else 1
    return np.linspace(lo, hi, n_bins + 1)


def supported_kwargs(env_id: str, wanted: dict) -> dict:
    """The subset of ``wanted`` that the env's constructor accepts (by signature)."""

    spec = gym.spec(env_id)
    entry = spec.entry_point
    if isinstance(entry, str):
        mod, _, attr = entry.partition(":")

        entry = getattr(importlib.import_module(mod), attr)
    if not callable(entry):  # (an id without an entry point)
        return {}
    try:
        params = inspect.signature(entry).parameters
    except (TypeError, ValueError):
        return {}
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return dict(wanted)
    return {k: v for k, v in wanted.items() if k in params}


def _check_per_bin(n_per_bin: int) -> None:
    if not (1 <= n_per_bin <= MAX_PER_BIN):
        raise ValueError(f"n_per_bin must lie in [1, {MAX_PER_BIN}], got {n_per_bin}")


def check_env_id(env_id: str) -> None:
    """The one check of an env id for the agents layer: a :class:`ValueError` naming the
    known ids (and the nearest one) unless ``env_id`` is a registered toe_env id."""

    if env_id not in toe_env.ENV_IDS:
        near = difflib.get_close_matches(str(env_id), toe_env.ENV_IDS, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown env id {env_id!r}{hint}; known ids: "
                         f"{', '.join(toe_env.ENV_IDS)}")


def evaluation_set(env_id: str, n_per_bin: int = 20, n_bins: int | None = None,
                   course: bool = False) -> ConditionSet:
    """The held-out set: ``n_per_bin`` seeds at each bin centre (``n_bins`` bins, default
    those of :func:`bin_edges`), seeds from EVAL_SEED_BASE.

    Seeds are ``EVAL_SEED_BASE + bin * 1000 + i`` so that a larger ``n_per_bin`` extends
    each bin without changing the episodes already in it. With ``course``, the held-out
    course (set name ``"course"``): the same episodes with the slope course of
    :data:`COURSES` (``ValueError`` for an env id without one).
    """
    check_env_id(env_id)
    _check_per_bin(n_per_bin)
    if course and env_id not in COURSES:
        raise ValueError(f"no held-out course for {env_id!r}; ids with one: "
                         f"{', '.join(COURSES)}")
    edges = bin_edges(env_id, n_bins)
    conds = tuple(Condition(slope=float(0.5 * (edges[b] + edges[b + 1])),
                            seed=EVAL_SEED_BASE + b * 1000 + i, bin=b)
                  for b in range(len(edges) - 1) for i in range(n_per_bin))
    kwargs = supported_kwargs(env_id, DISTURBANCES.get(env_id, {}))
    if course:
        kwargs.update(COURSES[env_id])
    return ConditionSet("course" if course else "heldout", env_id, conds, kwargs,
                        tuple(float(e) for e in edges))


def tuning_set(env_id: str, n_per_bin: int = 8, n_bins: int | None = None,
               part: str = "fit") -> ConditionSet:
    """A part of the hand-tuning set: half the seeds a quarter bin below each centre, half
    above (``n_bins`` bins, default those of :func:`bin_edges`: one where the slope is
    fixed); same disturbance sizes as the held-out set. ``part`` (:data:`TUNING_PARTS`):
    ``"fit"`` (set name ``"tuning"``, seeds ``TUNE_SEED_BASE + 1000 * bin + i``), the
    episodes the height search scores, or ``"validation"`` (set name ``"validation"``,
    seeds from :data:`VALIDATION_SEED_BASE`), the same slopes with other seeds, which only
    choose between the heights the search found. Neither shares a seed or a slope with the
    held-out set."""
    check_env_id(env_id)
    _check_per_bin(n_per_bin)
    if part not in TUNING_PARTS:
        raise ValueError(f"unknown part {part!r} of the tuning set; known: "
                         f"{', '.join(TUNING_PARTS)}")
    seed_base = TUNING_PARTS[part]
    edges = bin_edges(env_id, n_bins)
    width = edges[1] - edges[0]
    conds = []
    for b in range(len(edges) - 1):
        centre = 0.5 * (edges[b] + edges[b + 1])
        for i in range(n_per_bin):
            offset = (-0.25 if i % 2 == 0 else 0.25) * width
            conds.append(Condition(slope=float(centre + offset),
                                   seed=seed_base + b * 1000 + i, bin=b))
    return ConditionSet("tuning" if part == "fit" else part, env_id, tuple(conds),
                        supported_kwargs(env_id, DISTURBANCES.get(env_id, {})),
                        tuple(float(e) for e in edges))


def training_env_kwargs(env_id: str) -> dict:
    """Env kwargs for training: the same disturbance sizes as the held-out set (the env
    draws the slope from its default range)."""
    wanted = dict(DISTURBANCES.get(env_id, {}))
    return supported_kwargs(env_id, wanted)


def check_training_seed(seed: int) -> None:
    """Refuse training seeds that fall in the evaluation or tuning seed ranges."""
    for name, base in (("evaluation", EVAL_SEED_BASE), ("tuning", TUNE_SEED_BASE)):
        if base - 1000 <= seed < base + SEED_RANGE:
            raise ValueError(f"training seed {seed} overlaps the {name} seed range "
                             f"[{base}, {base + SEED_RANGE}); pick another seed")
