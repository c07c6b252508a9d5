"""Policies behind one small interface, for the evaluator and the comparison.

A policy is anything that follows :class:`Policy`: ``name``, ``reset(env)``,
``act(obs, info) -> action``, ``env_kwargs(env_id)`` and ``as_dict()``. ``reset`` is called
after every ``env.reset`` with the (wrapped) env, so a policy can read what a person tuning
pins would know (the slope) or the env's height <-> action mapping; ``act`` returns an
action in the env's Box [-1, 1].

- :class:`FixedHeights` -- the same toe and arch heights on every step (no toe, the
  paper's toe, the hand-tuned heights);
- :class:`SlopeScheduledHeights` -- hand-tuned heights per slope bin;
- :class:`SB3Policy` -- a trained Stable-Baselines3 agent from a run directory, with its
  saved VecNormalize statistics applied to the observation;
- :class:`agents.policies.lqr.LQRPolicy` -- the model-based step-to-step controller, and
  :class:`agents.policies.lqr.MidStanceLQRPolicy` -- the same deciding at mid-stance;
- :class:`agents.policies.mpc.ModelPredictiveHeights` -- heights picked by rollouts of the exact
  model at each heel strike (the headroom of any height policy), and
  :class:`agents.policies.mpc.RolloutHeights` -- at mid-stance, by rollouts under sampled pushes.

Named policies (``none``, ``paper``, ``hand-tuned``, ``hand-tuned-per-slope``, ``lqr``,
``lqr-mid-stance``, ``mpc``, ``rollout``) are
the entries of one registry, :data:`NAMED_POLICIES`; a new one is one
:func:`register_policy` call. :func:`load_policy` also takes a heights JSON file or an SB3
run directory.

Heights are physical, in metres; ``None`` means retracted (never touches). The first
stance foot carries the env's default heights for every policy (the evaluator starts all
policies from the same state); a policy's choice acts from the first heel strike on.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from ..rundir import ALGOS, checkpoints, read_run_config, saved_model_problem


class PolicyError(ValueError):
    """A policy spec or file that cannot be used; the message names the problem."""


@runtime_checkable
class Policy(Protocol):
    """Every hook the evaluator and the comparison call on a policy."""

    name: str

    def reset(self, env) -> None:
        """Called after each ``env.reset`` with the (wrapped) env."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """Action in [-1, 1] for this heel strike."""

    def env_kwargs(self, env_id: str) -> dict:
        """Env constructor arguments this policy needs on ``env_id`` ({} for none)."""

    def as_dict(self) -> dict:
        """JSON-ready description: ``kind``, ``name`` and the policy's settings."""


# --------------------------------------------------------------------------------------
# Height <-> action mapping of the env.

def height_ranges(env) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """(toe range, arch range or None) [m] of the env's action mapping."""
    return env.unwrapped.height_ranges()


def heights_to_action(env, toe: float | None, arch: float | None) -> np.ndarray:
    """The action that sets (toe, arch) [m] on the next landing foot.

    The envs' documented linear map (-1 -> low end of the range, +1 -> high end), or the
    env's own inverse where it has one (``ToeWalkerEnv.action_for_heights``: its
    ``action_mode="relative"`` is a correction around the gait's heights).
    """
    toe_r, arch_r = height_ranges(env)
    toe, arch = physical_heights(env, toe, arch)
    inverse = getattr(env.unwrapped, "action_for_heights", None)
    if inverse is not None:
        return inverse(toe, arch)

    def lin(h, r):
        return 2.0 * (h - r[0]) / (r[1] - r[0]) - 1.0

    vals = [lin(toe, toe_r)] + ([lin(arch, arch_r)] if arch_r is not None else [])
    return np.clip(np.asarray(vals, dtype=np.float32), -1.0, 1.0)


def physical_heights(env, toe: float | None, arch: float | None) -> tuple[float, float | None]:
    """Heights the action can set: ``None`` (retracted) becomes the top of the range.

    No action value retracts a pin; for the analytic envs the evaluator retracts it in the
    env instead (:meth:`FixedHeights.env_kwargs`), and the action is then ignored for that
    pin. The PyBullet env's "retracted" is the top of the pin's travel (flush with the
    sole). Heights above the range are refused.
    """
    toe_r, arch_r = height_ranges(env)
    t = toe_r[1] if toe is None else float(toe)
    if not toe_r[0] <= t <= toe_r[1]:
        raise PolicyError(f"toe height {format_height(t)} is outside the env's range "
                          f"{format_height(toe_r[0])} to {format_height(toe_r[1])}")
    if arch_r is None:
        return t, None
    a = arch_r[1] if arch is None else float(arch)
    if not arch_r[0] <= a <= arch_r[1]:
        raise PolicyError(f"arch height {format_height(a)} is outside the env's range "
                          f"{format_height(arch_r[0])} to {format_height(arch_r[1])}")
    return t, a


def format_height(h: float | None) -> str:
    """A height [m] as people read it: millimetres to 0.01 mm, or "retracted" for None."""
    return "retracted" if h is None else f"{h * 1000:.2f} mm"


# --------------------------------------------------------------------------------------

class FixedHeights:
    """The same toe and arch heights [m] (``None`` = retracted) on every step."""

    def __init__(self, toe: float | None, arch: float | None = None, name: str | None = None):
        for label, h in (("toe", toe), ("arch", arch)):
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
                raise PolicyError(f"{label} height must be None or a finite non-negative "
                                  f"number of metres, got {h!r}")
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

    def env_kwargs(self, env_id: str) -> dict:
        """Env arguments this policy needs: a retracted (``None``) pin is retracted by the
        analytic env itself (``retracted=...``), since no action value retracts it."""
        import toe_env

        if env_id not in toe_env.ANALYTIC_ENV_IDS:
            return {}
        retracted = tuple(n for n, h in (("toe", self.toe), ("arch", self.arch)) if h is None)
        return {"retracted": retracted} if retracted else {}

    def as_dict(self) -> dict:
        return {"kind": "fixed", "name": self.name, "toe": self.toe, "arch": self.arch}


class SlopeScheduledHeights:
    """Hand-tuned heights per slope bin: ``bins`` is a list of (lo, hi, toe, arch) [rad, m].

    Reads the slope from ``env.unwrapped.slope`` at reset, as a person who tunes the pins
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
        u = env.unwrapped
        self._env = env
        self._slope = float(u.slope)  # (both envs; a missing slope must not read as 0)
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

    def env_kwargs(self, env_id: str) -> dict:
        """None: every bin's heights are set by the action (a retracted pin in a bin is
        the top of its range there, :func:`physical_heights`)."""
        return {}

    def as_dict(self) -> dict:
        return {"kind": "slope_schedule", "name": self.name,
                "bins": [{"slope_lo": lo, "slope_hi": hi, "toe": t, "arch": a}
                         for lo, hi, t, a in self.bins]}


#: Training env arguments that change an agent's interface (its observation, its action's
#: meaning or when it acts); :class:`SB3Policy` evaluates on an env made with them.
INTERFACE_KWARGS = ("decision", "observation", "observe_slope", "action_mode")


class SB3Policy:
    """A trained SB3 agent from a run directory (``model.zip`` + ``vecnormalize.pkl``).

    The observation is normalised by the run's saved :class:`VecNormalize`, loaded with
    SB3's own ``VecNormalize.load`` and frozen (``training = False``), before
    ``model.predict(deterministic=True)``.

    Which model: ``checkpoint`` picks a checkpoint file (with the matching VecNormalize
    checkpoint); without it, the final ``model.zip`` when it reads whole, else the newest
    checkpoint that does (a run cut off before its final files, or a damaged
    ``model.zip``; each file passed over is named on stderr). "Reads whole" is
    :func:`agents.rundir.saved_model_problem`, the check resume uses. ``model_path`` is the
    file loaded."""

    def __init__(self, run_dir: str | Path, checkpoint: str | Path | None = None,
                 name: str | None = None, deterministic: bool = True):
        self.run_dir = Path(run_dir)
        cfg = read_run_config(self.run_dir)
        self.algo = cfg["algo"]
        self.env_id = cfg["env_id"]
        normalized = bool(cfg.get("normalize"))
        if checkpoint is not None:
            model_path = Path(checkpoint)
            m = re.fullmatch(r"model_(\d+)_steps\.zip", model_path.name)
            if m is None:
                raise PolicyError(f"checkpoint {model_path} is not a checkpoint model file "
                                  "(model_<N>_steps.zip)")
            candidates = [(model_path,
                           model_path.with_name(f"vecnormalize_{m.group(1)}_steps.pkl"))]
        else:
            candidates = [(self.run_dir / "model.zip", self.run_dir / "vecnormalize.pkl")]
            if not candidates[0][0].exists():
                candidates = []
            candidates += [(ck["model"], ck["vecnormalize"]) for ck in checkpoints(self.run_dir)]
            if not candidates:
                raise PolicyError(f"run dir {self.run_dir} has neither model.zip nor a "
                                  "checkpoint")
        problems = []
        for model_path, vn_path in candidates:
            problem = saved_model_problem(model_path, vn_path, normalized)
            if problem is None:
                break
            problems.append(problem)
            if len(candidates) > 1:
                print(f"run dir {self.run_dir}: {problem}; passing over it", file=sys.stderr)
        else:
            raise PolicyError(f"no model of run dir {self.run_dir} reads whole: "
                              f"{'; '.join(problems)}")
        #: The model file loaded [path]: model.zip or a checkpoint's.
        self.model_path = model_path
        self.model = ALGOS[self.algo].load(str(model_path), device="cpu")
        #: The run's frozen VecNormalize, or None for a run trained without normalisation.
        self.vec_normalize = None
        train_kwargs = cfg["hyperparams"].get("env_kwargs") or {}
        if not isinstance(train_kwargs, dict):
            train_kwargs = {}
        #: The training env's arguments that shape what the agent sees and when it acts
        #: (:data:`INTERFACE_KWARGS`): the evaluation env is made with them too.
        self.interface_kwargs = {k: train_kwargs[k] for k in INTERFACE_KWARGS
                                 if k in train_kwargs}
        if vn_path.exists():
            self.vec_normalize = _load_vec_normalize(vn_path, self.env_id,
                                                     self.interface_kwargs)
        self.deterministic = deterministic
        self.name = name or f"{self.algo.upper()} ({self.run_dir.name})"
        #: Where the agent was trained to act (the env's ``decision``), None for the default.
        self.decision = self.interface_kwargs.get("decision")

    def reset(self, env) -> None:
        pass

    def act(self, obs, info) -> np.ndarray:
        obs = np.asarray(obs)
        if self.vec_normalize is not None:
            obs = np.asarray(self.vec_normalize.normalize_obs(obs), dtype=np.float32)
        action, _ = self.model.predict(obs, deterministic=self.deterministic)
        return np.asarray(action, dtype=np.float32)

    def env_kwargs(self, env_id: str) -> dict:
        return dict(self.interface_kwargs)

    def as_dict(self) -> dict:
        return {"kind": "sb3", "name": self.name, "algo": self.algo,
                "run_dir": str(self.run_dir), "num_timesteps": int(self.model.num_timesteps)}


def _load_vec_normalize(path: Path, env_id: str, env_kwargs: dict | None = None):
    """SB3's ``VecNormalize.load`` on a one-env stand-in of ``env_id`` made with
    ``env_kwargs`` (it checks the spaces against the saved ones); frozen, observations
    only."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import toe_env  # noqa: F401  (registers the ids)

    venv = DummyVecEnv([lambda: gym.make(env_id, **(env_kwargs or {}))])
    try:
        vn = VecNormalize.load(str(path), venv)
    finally:
        venv.close()  # normalize_obs needs only the statistics
    vn.training = False
    vn.norm_reward = False
    return vn


# --------------------------------------------------------------------------------------
# Loading from specs and files.

def paper_policy() -> FixedHeights:
    from toe_env.analytic import PAPER_TOE_HEIGHT

    return FixedHeights(PAPER_TOE_HEIGHT, None, name="paper toe")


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


def default_hand_tuned_path(env_id: str, root: str | Path = "runs") -> Path:
    return Path(root) / "tune" / env_id / "heights.json"


@dataclass(frozen=True)
class NamedPolicy:
    """A registry entry: ``make(env_id, runs_root)`` builds the policy."""

    name: str
    help: str
    make: Callable[[str, Path], Policy]


#: The policies ``--policy NAME`` knows, by name (:func:`register_policy`).
NAMED_POLICIES: dict[str, NamedPolicy] = {}


def register_policy(name: str, help: str):
    """Decorator: register ``make(env_id, runs_root) -> Policy`` under ``name``."""
    def deco(make: Callable[[str, Path], Policy]):
        if name in NAMED_POLICIES:
            raise ValueError(f"policy name {name!r} is already registered")
        NAMED_POLICIES[name] = NamedPolicy(name, help, make)
        return make

    return deco


@register_policy("none", "both pins retracted")
def _none(env_id: str, runs_root: Path) -> Policy:
    return no_toe_policy()


@register_policy("paper", "the paper's toe height, 8.94 mm")
def _paper(env_id: str, runs_root: Path) -> Policy:
    return paper_policy()


def _hand_tuned_file(env_id: str, runs_root: Path) -> Path:
    p = default_hand_tuned_path(env_id, runs_root)
    if not p.exists():
        raise PolicyError(f"no hand-tuned heights for {env_id} at {p}; run "
                          f"`toe-walker tune-heights --env {env_id}` first or pass the file")
    return p


@register_policy("hand-tuned", "the heights of `tune-heights` (RUNS/tune/ENV/heights.json)")
def _hand_tuned(env_id: str, runs_root: Path) -> Policy:
    return load_heights_json(_hand_tuned_file(env_id, runs_root))


@register_policy("hand-tuned-per-slope", "the per-slope-bin heights of the same file")
def _hand_tuned_per_slope(env_id: str, runs_root: Path) -> Policy:
    return load_heights_json(_hand_tuned_file(env_id, runs_root), per_slope=True)


@register_policy("lqr", "the model-based step-to-step LQR controller (agents/policies/lqr.py)")
def _lqr(env_id: str, runs_root: Path) -> Policy:
    from .lqr import LQRPolicy

    return LQRPolicy()


@register_policy("lqr-mid-stance", "the LQR controller deciding at mid-stance, on the env "
                 "with decision=mid_stance (agents/policies/lqr.py)")
def _lqr_mid_stance(env_id: str, runs_root: Path) -> Policy:
    from .lqr import MidStanceLQRPolicy

    return MidStanceLQRPolicy()


@register_policy("mpc", "model-predictive heights: at each heel strike, the toe of a grid whose "
                 "rollout of the exact model (no pushes, later steps at the per-slope "
                 "hand-tuned heights) survives and ends nearest their gait (agents/policies/mpc.py)")
def _mpc(env_id: str, runs_root: Path) -> Policy:
    from .mpc import ModelPredictiveHeights

    reference = load_heights_json(_hand_tuned_file(env_id, runs_root), per_slope=True)
    assert isinstance(reference, SlopeScheduledHeights)  # (per_slope=True)
    return ModelPredictiveHeights(reference=reference)


@register_policy("rollout", "a Monte-Carlo rollout planner at mid-stance: the toe of a grid "
                 "whose rollouts of the exact model under sampled pushes survive longest, "
                 "later stances at the hand-tuned heights (agents/policies/mpc.py, RolloutHeights)")
def _rollout(env_id: str, runs_root: Path) -> Policy:
    from .mpc import RolloutHeights

    reference = load_heights_json(_hand_tuned_file(env_id, runs_root))
    assert isinstance(reference, FixedHeights)  # (the global heights)
    return RolloutHeights(reference=reference)


def load_policy(spec: str, env_id: str, runs_root: str | Path = "runs") -> Policy:
    """A policy from a spec: a name of :data:`NAMED_POLICIES`, a tune-heights JSON file
    (``FILE`` or ``FILE:per-slope``), or an SB3 run directory trained on ``env_id``."""
    s = str(spec)
    if s in NAMED_POLICIES:
        return NAMED_POLICIES[s].make(env_id, Path(runs_root))
    per_slope = s.endswith(":per-slope")
    path = Path(s[: -len(":per-slope")] if per_slope else s)
    if path.is_dir():
        pol = SB3Policy(path)
        if pol.env_id != env_id:
            raise PolicyError(f"run dir {path} was trained on {pol.env_id}, not {env_id}")
        residual = read_run_config(path).get("residual")
        if residual:   # trained with --residual: its action corrects the base's
            from ..residual import ResidualPolicy, heights_file_spec

            # (a heights-file base was copied into the run dir by train)
            root = path if heights_file_spec(residual["base"]) else runs_root
            return ResidualPolicy(pol, residual["base"], residual["scale"], env_id, root)
        return pol
    if path.suffix == ".json":
        return load_heights_json(path, per_slope=per_slope)
    if not path.exists():
        raise PolicyError(f"policy {spec!r} is neither one of {', '.join(NAMED_POLICIES)} nor "
                          "an existing run directory or heights JSON file")
    raise PolicyError(f"policy file {path} is not a run directory or a .json heights file")
