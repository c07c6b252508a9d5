"""The fixed sets of conditions that tuning and evaluation run on, defined in one place.

Every episode of the evaluation (and of the hand-tuning) is fully fixed by a
:class:`Condition`: the env id, the slope, passed as ``reset(options={"slope": ...})``,
and the reset seed, which seeds the env's own ``np_random`` and with it every draw of the
episode (the initial perturbation, the pushes, a slope course, a launch). The env is
``gym.make(env_id)`` with no keyword arguments: the id's own task (:mod:`toe_env.tasks`),
so a set means the same thing wherever it is used, and a plain loop over
``gym.make(id)``, ``reset(seed=c.seed, options=c.reset_options())`` walks the same
episodes.

Seed bases (:mod:`toe_env.tasks`, documented, disjoint):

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
--course``): the held-out set's episodes (same slopes and seeds) on the id's course
variant, its own registered id (``TaskSpec.course_id``, e.g. ``ToeWalkerPlanarCourse-v1``),
whose slope changes along each episode: the condition's slope is then the slope of the
first segment (docs/env.md, "Slope courses").

Slopes: the evaluation set sits at the centres of the id's ``slope_bins`` equal bins
(:data:`N_SLOPE_BINS` for a slope drawn from a range, one where the slope is fixed, e.g.
the treadmill's 5.5 deg belt) across the env's slope range; the tuning set sits at a
quarter bin on either side of each centre, so no tuning slope is an evaluation slope.
Training draws slopes continuously from the env's ``slope_range`` (a set of measure zero
is shared with evaluation).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np

import toe_env
from toe_env.tasks import HELDOUT_SEED_BASE, SEED_RANGE, TUNING_SEED_BASE, TaskSpec, task

#: The embedded default of the main job (``toe-walker compare``) and of every command's
#: ``--env``: the paper's 3D walker with its toe and lateral arch; ``--env`` picks any
#: other id.
DEFAULT_ENV = "ToeWalker-v1"

EVAL_SEED_BASE = HELDOUT_SEED_BASE
TUNE_SEED_BASE = TUNING_SEED_BASE
#: The validation part of the tuning set: inside the tuning seed range (so training seeds
#: stay out of it), past every fitting seed (``TUNE_SEED_BASE + 1000 * bin + i``).
VALIDATION_SEED_BASE = TUNE_SEED_BASE + SEED_RANGE // 2
#: The parts of the tuning set (:func:`tuning_set`) and their seed bases.
TUNING_PARTS = {"fit": TUNE_SEED_BASE, "validation": VALIDATION_SEED_BASE}

N_SLOPE_BINS = 5
"""Number of slope bins of the evaluation and tuning sets of an id that draws its slope
from a range (``TaskSpec.slope_bins``; one where the slope is fixed)."""

MAX_PER_BIN = 1000
"""Most episodes per slope bin: seeds are ``base + 1000 * bin + i``, so more would run
into the next bin's seeds."""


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
        """The ``reset`` options of this episode (every registered id takes ``"slope"``)."""
        return {"slope": float(self.slope)}


@dataclass(frozen=True)
class ConditionSet:
    """A named list of conditions on one id. ``env_kwargs`` is empty for the id's own task
    (every set this module makes); an experiment that changes the env on purpose (e.g.
    ``agents/sensing_experiment.py``) adds its keyword arguments here, and its reports say
    so."""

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


def check_env_id(env_id: str) -> TaskSpec:
    """The one check of an env id for the agents layer: its task, or a :class:`ValueError`
    naming the known ids (and the nearest one) unless ``env_id`` is a registered toe_env
    id."""
    if env_id not in toe_env.ENV_IDS:
        near = difflib.get_close_matches(str(env_id), toe_env.ENV_IDS, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"unknown env id {env_id!r}{hint}; known ids: "
                         f"{', '.join(toe_env.ENV_IDS)}")
    return task(env_id)


def course_id(env_id: str) -> str:
    """The id of ``env_id``'s slope-course variant; a :class:`ValueError` naming ``--course``
    and the ids that have one otherwise."""
    spec = check_env_id(env_id)
    if spec.course_id is None:
        having = [t for t in toe_env.ENV_IDS if task(t).course_id is not None]
        raise ValueError(f"--course: no slope course for {env_id!r} (only "
                         f"{', '.join(having)} has one); drop --course")
    return spec.course_id


def slope_range(env_id: str) -> tuple[float, float]:
    """The env's own slope range [rad] (``plant.slope_range``: the range its reset draws the
    slope from; (s, s) for a fixed slope s)."""
    check_env_id(env_id)
    env = gym.make(env_id)
    try:
        lo, hi = env.get_wrapper_attr("plant").slope_range
        return (float(lo), float(hi))
    finally:
        env.close()


def bin_edges(env_id: str, n_bins: int | None = None) -> np.ndarray:
    """The ``n_bins + 1`` edges [rad] of equal bins across the env's slope range; by
    default the id's ``slope_bins``, one where the range has width 0 (a fixed slope)."""
    lo, hi = slope_range(env_id)
    if n_bins is None:
        n_bins = task(env_id).slope_bins if hi > lo else 1
    return np.linspace(lo, hi, n_bins + 1)


def _check_per_bin(n_per_bin: int) -> None:
    if not (1 <= n_per_bin <= MAX_PER_BIN):
        raise ValueError(f"n_per_bin must lie in [1, {MAX_PER_BIN}], got {n_per_bin}")


def evaluation_set(env_id: str, n_per_bin: int = 20, n_bins: int | None = None,
                   course: bool = False) -> ConditionSet:
    """The held-out set: ``n_per_bin`` seeds at each bin centre (``n_bins`` bins, default
    those of :func:`bin_edges`), seeds from EVAL_SEED_BASE.

    Seeds are ``EVAL_SEED_BASE + bin * 1000 + i`` so that a larger ``n_per_bin`` extends
    each bin without changing the episodes already in it. With ``course``, the held-out
    course (set name ``"course"``): the same episodes on the id's course variant
    (:func:`course_id`; ``ValueError`` for an id without one).
    """
    check_env_id(env_id)
    _check_per_bin(n_per_bin)
    target = course_id(env_id) if course else env_id
    edges = bin_edges(env_id, n_bins)
    conds = tuple(Condition(slope=float(0.5 * (edges[b] + edges[b + 1])),
                            seed=EVAL_SEED_BASE + b * 1000 + i, bin=b)
                  for b in range(len(edges) - 1) for i in range(n_per_bin))
    return ConditionSet("course" if course else "heldout", target, conds, {},
                        tuple(float(e) for e in edges))


def tuning_set(env_id: str, n_per_bin: int = 8, n_bins: int | None = None,
               part: str = "fit") -> ConditionSet:
    """A part of the hand-tuning set: half the seeds a quarter bin below each centre, half
    above (``n_bins`` bins, default those of :func:`bin_edges`: one where the slope is
    fixed), on the id's own task. ``part`` (:data:`TUNING_PARTS`): ``"fit"`` (set name
    ``"tuning"``, seeds ``TUNE_SEED_BASE + 1000 * bin + i``), the episodes the height search
    scores, or ``"validation"`` (set name ``"validation"``, seeds from
    :data:`VALIDATION_SEED_BASE`), the same slopes with other seeds, which only choose
    between the heights the search found. Neither shares a seed or a slope with the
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
    return ConditionSet("tuning" if part == "fit" else part, env_id, tuple(conds), {},
                        tuple(float(e) for e in edges))


def check_training_seed(seed: int) -> None:
    """Refuse training seeds that fall in the evaluation or tuning seed ranges."""
    for name, base in (("evaluation", EVAL_SEED_BASE), ("tuning", TUNE_SEED_BASE)):
        if base - 1000 <= seed < base + SEED_RANGE:
            raise ValueError(f"training seed {seed} overlaps the {name} seed range "
                             f"[{base}, {base + SEED_RANGE}); pick another seed")
