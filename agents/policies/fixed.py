"""Fixed heights: the same toe and arch heights on every step (:class:`FixedHeights`: no
toe, the paper's toe, the hand-tuned heights), hand-tuned heights per slope bin
(:class:`SlopeScheduledHeights`), and the ``tune-heights`` files they are read from.

The first stance foot carries the env's default heights for every policy (the evaluator
starts all policies from the same state); a policy's choice acts from the first heel
strike on.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import toe_env
from toe_env.analytic import PAPER_TOE_HEIGHT

from .base import Policy, PolicyError, format_height, heights_to_action, plant_of


class FixedHeights:
    """The same toe and arch heights [m] (``None`` = retracted) on every step.

    ``retract=False``: a ``None`` pin is not retracted but set to the top of its travel by
    the action, so the policy runs on the id's own walker (the paper's toe on an id with an
    arch: :func:`paper_policy`)."""

    def __init__(self, toe: float | None, arch: float | None = None, name: str | None = None,
                 retract: bool = True):
        for label, h in (("toe", toe), ("arch", arch)):
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
                raise PolicyError(f"{label} height must be None or a finite non-negative "
                                  f"number of metres, got {h!r}")
        self.retract = bool(retract)
        self.toe = None if toe is None else float(toe)
        self.arch = None if arch is None else float(arch)
        self.name = name or (f"fixed(toe={format_height(self.toe)}, "
                             f"arch={format_height(self.arch)})")
        self._action: np.ndarray | None = None
        self._env_key: int | None = None

    def reset(self, env) -> None:
        key = id(env.unwrapped)
        if self._action is None or key != self._env_key:
            self._action = heights_to_action(env, self.toe, self.arch)
            self._env_key = key

    def act(self, obs, info) -> np.ndarray:
        if self._action is None:
            raise RuntimeError("call reset(env) before act()")
        return self._action.copy()

    def walker_kwargs(self, env_id: str) -> dict:
        """The walker this baseline needs (:class:`~agents.policies.base.NeedsOwnWalker`,
        the one documented case): a retracted (``None``) pin is retracted by the analytic
        env itself (``retracted=...``, the first stance included), since no action value
        retracts it; ``{}`` on the treadmill (its action retracts a pin to the top of its
        travel) and for heights that are all set."""
        if env_id not in toe_env.ANALYTIC_ENV_IDS or not self.retract:
            return {}
        retracted = tuple(n for n, h in (("toe", self.toe), ("arch", self.arch)) if h is None)
        return {"retracted": retracted} if retracted else {}

    def as_dict(self) -> dict:
        return {"kind": "fixed", "name": self.name, "toe": self.toe, "arch": self.arch}


class SlopeScheduledHeights:
    """Hand-tuned heights per slope bin: ``bins`` is a list of (lo, hi, toe, arch) [rad, m].

    Reads the slope from the env's plant (``plant.slope``) at reset, as a person who tunes the pins
    for the slope in front of them would, and again from ``info["slope"]`` at each step:
    on a slope course (docs/env.md) it switches to the bin of the slope that starts."""

    def __init__(self, bins: list[tuple[float, float, float | None, float | None]],
                 name: str = "hand-tuned per slope"):
        if not bins:
            raise PolicyError("a slope schedule needs at least one bin")
        self.bins = sorted((float(lo), float(hi), toe, arch) for lo, hi, toe, arch in bins)
        self.name = name
        self._fixed = [FixedHeights(t, a) for _, _, t, a in self.bins]
        self._current: FixedHeights | None = None
        self._env = None
        self._slope = math.nan

    def _index(self, slope: float) -> int:
        for i, (lo, hi, _, _) in enumerate(self.bins):
            if lo <= slope < hi:
                return i
        return 0 if slope < self.bins[0][0] else len(self.bins) - 1

    def pick(self, slope: float) -> FixedHeights:
        return self._fixed[self._index(float(slope))]

    def reset(self, env) -> None:
        self._env = env
        # (every bin's heights are set by the action: a retracted pin in a bin is the top
        # of its range there, :func:`~agents.policies.base.physical_heights`)
        self._slope = float(plant_of(env).slope)  # (both plants; never read as 0)
        self._current = self.pick(self._slope)
        self._current.reset(env)

    def act(self, obs, info) -> np.ndarray:
        if self._current is None:
            raise RuntimeError("call reset(env) before act()")
        slope = info.get("slope")
        if slope is not None and float(slope) != self._slope:  # (a slope course moved on)
            self._slope = float(slope)
            self._current = self.pick(self._slope)
            self._current.reset(self._env)
        return self._current.act(obs, info)

    def as_dict(self) -> dict:
        return {"kind": "slope_schedule", "name": self.name,
                "bins": [{"slope_lo": lo, "slope_hi": hi, "toe": t, "arch": a}
                         for lo, hi, t, a in self.bins]}


# --------------------------------------------------------------------------------------
# Loading from files.

def paper_policy() -> FixedHeights:
    """The paper's toe height; the paper's walker has no arch, so on an id with one the arch
    sits at the top of its travel (out of reach on the 3D gaits: no arch contact in the
    held-out episodes, docs/agents.md) rather than retracted: the policy runs on the id's
    own walker, with no env arguments."""
    return FixedHeights(PAPER_TOE_HEIGHT, None, name="paper toe", retract=False)


def no_toe_policy() -> FixedHeights:
    return FixedHeights(None, None, name="no toe")


def load_heights_json(path: str | Path, per_slope: bool = False) -> Policy:
    """Load a ``tune-heights`` JSON file: the global heights, or with ``per_slope`` the
    per-bin schedule."""
    path = Path(path)
    if not path.exists():
        raise PolicyError(f"policy file {path} does not exist")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise PolicyError(f"policy file {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("kind") != "hand_tuned_heights":
        raise PolicyError(f"policy file {path} is not a tune-heights file "
                          "(expected a JSON object with kind = 'hand_tuned_heights')")
    try:
        if per_slope:
            bins = [(b["slope_lo"], b["slope_hi"], b["toe"], b["arch"]) for b in data["per_slope"]]
            return SlopeScheduledHeights(bins, name="hand-tuned per slope")
        g = data["global"]
        return FixedHeights(g["toe"], g["arch"], name="hand-tuned")
    except (KeyError, TypeError) as exc:
        raise PolicyError(f"policy file {path} lacks field {exc}") from None


def heights_file_spec(spec: str) -> tuple[str, bool] | None:
    """``(file, per_slope)`` when ``spec`` names a tune-heights JSON file (``FILE.json`` or
    ``FILE.json:per-slope``), else None."""
    per_slope = spec.endswith(":per-slope")
    file = spec[: -len(":per-slope")] if per_slope else spec
    return (file, per_slope) if file.endswith(".json") else None


def default_hand_tuned_path(env_id: str, root: str | Path = "runs") -> Path:
    return Path(root) / "tune" / env_id / "heights.json"
