"""The model-based LQR step-to-step controller (:mod:`toe_env.analytic.control`) as a
policy for the evaluator and the comparison (:class:`agents.policies.Policy`).

At ``reset(env)`` it reads the env's walker parameters, model and slope, finds the
period-one gait for its nominal heights (continuation in k from Garcia's gait, then in the
arch height; cached per slope), and builds the LQR on the delayed-action step map. At each
heel strike ``act(obs, info)`` reads the post-strike state and the stance foot's heights
from the observation and returns the env action for the swing foot's heights.

On the 3D envs it linearises about the env's own gait (``ToeWalkerEnv.periodic_gait``:
the 3D toe gait family of the registered ids, k = 0.5 m) on the env's nominal heights,
controlling the toe; where the env has no gait at the slope it falls back to
continuation in k from Garcia's gait, and ``reset`` raises
:class:`agents.policies.PolicyError` if that fails too.

:class:`MidStanceLQRPolicy` is the same with the decision at mid-stance
(:class:`toe_env.analytic.control.MidStanceLQR`, on the env with
``decision="mid_stance"``): it observes the state where theta falls through the env's
``mid_stance_theta`` and sets the heights of the foot that lands at the end of that
stance, half a step less delay.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, cast

import numpy as np

from toe_env.analytic import FootHeights
from toe_env.envs.toe_walker import STATE_NAMES, ToeWalkerEnv

from .base import PolicyError, heights_to_action

if TYPE_CHECKING:  # the analytic package is imported when a controller is built
    import gymnasium as gym

    from toe_env.analytic import AnalyticWalker
    from toe_env.analytic.control import MidStanceLQR, StepToStepLQR

#: Nominal toe heights [m] tried for the planar walker at each slope: the gait whose toe
#: touches every step with the smallest largest multiplier is the one linearised about
#: (docs/analysis.md: the most stable toe is "just within reach" and rises with slope).
PLANAR_TOE_CANDIDATES = (0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05)


def _planar_nominal(walker, toe, candidates):
    """(heights, gait) of the planar gait to stabilise at this slope: ``toe`` if given
    (``candidates`` empty), else the most stable toe-touching gait among ``candidates``."""
    from toe_env.analytic import FootHeights
    from toe_env.analytic.gait import GaitNotFound, find_gait

    g0 = find_gait(walker, FootHeights(toe=None, arch=None))
    best = None
    for t in (candidates or (toe,)):
        h = FootHeights(toe=t, arch=None)
        try:
            g = find_gait(walker, h, guess=g0.state)
        except GaitNotFound:
            continue
        if "toe" in g.contacts and (best is None or g.max_multiplier < best[1].max_multiplier):
            best = (h, g)
    if best is None:
        raise GaitNotFound(f"no planar gait whose toe touches, for toes {candidates or (toe,)} m")
    return best


class LQRPolicy:
    """Policy adapter of :class:`toe_env.analytic.control.StepToStepLQR`.

    Args:
        toe, arch: nominal heights [m] of the gait to stabilise (``arch`` ignored, i.e.
            retracted, when the env has no arch action).
        inputs: controlled heights; default ("toe", "arch") when the env has the arch,
            ("toe",) otherwise.
        Q, R: LQR weights (default :func:`toe_env.analytic.control.default_weights`).
        name: shown in the reports.
    """

    def __init__(self, toe: float = 0.03, arch: float | None = 0.0021,
                 inputs: tuple[str, ...] | None = None, Q=None, R=None,
                 name: str = "LQR step-to-step",
                 toe_candidates: tuple[float, ...] = PLANAR_TOE_CANDIDATES):
        for label, h in (("toe", toe), ("arch", arch)):
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
                raise PolicyError(f"nominal {label} height must be a finite non-negative "
                                  f"number of metres or None, got {h!r}")
        self.toe, self.arch = toe, arch
        self.inputs = inputs
        self.toe_candidates = tuple(toe_candidates)
        self.Q, self.R = Q, R
        self.name = name
        self._cache: dict = {}
        self.controller: StepToStepLQR | MidStanceLQR | None = None
        self._env: gym.Env | None = None  # set by reset(env)
        self._state_idx: np.ndarray | None = None  # observation entries of the state
        self._toe_idx = 0
        self._arch_idx: int | None = None

    def _controller(self, env, walker: AnalyticWalker, gait_state, heights: FootHeights,
                    inputs: tuple[str, ...]) -> StepToStepLQR | MidStanceLQR:
        """The controller about the post-strike ``gait_state`` on ``heights`` [m]."""
        from toe_env.analytic.control import StepToStepLQR

        return StepToStepLQR(walker, gait_state, heights, inputs, Q=self.Q, R=self.R,
                             name=self.name)

    def _build(self, env):
        from toe_env.analytic import AnalyticWalker
        from toe_env.analytic.analysis import arch_continuation, k_continuation
        from toe_env.analytic.control import ControlError
        from toe_env.analytic.gait import GaitNotFound

        u = env.unwrapped
        params = u.params
        slope = float(u.slope)
        planar = bool(getattr(u, "planar", params.planar))
        use_arch = bool(getattr(u, "use_arch", False)) and not planar
        arch = self.arch if use_arch else None
        inputs = self.inputs or (("toe", "arch") if use_arch and arch is not None else ("toe",))
        key = (id(u), slope, self.toe, arch, inputs)
        if key in self._cache:
            return self._cache[key], planar, use_arch
        heights = FootHeights(toe=self.toe, arch=arch)
        walker = AnalyticWalker(params, slope)
        family_gait = None if planar else u.periodic_gait(slope)  # the env's 3D gait family
        try:
            if family_gait is not None:
                # about the env's own gait (its nominal heights; the inputs default to
                # the toe: the nominal arch of the family does not touch)
                heights = u.nominal_heights
                inputs = self.inputs or ("toe",)
                ctrl = self._controller(env, walker, family_gait, heights, inputs)
                self._cache[key] = ctrl
                return ctrl, planar, use_arch
            if planar:
                heights, g = _planar_nominal(walker, self.toe, self.toe_candidates)
            else:
                g = k_continuation(params, slope, FootHeights(toe=self.toe, arch=None))
                if arch is not None:
                    g = arch_continuation(walker, self.toe, arch, g)
                    if g is None:
                        raise GaitNotFound("no gait with the arch by continuation")
            ctrl = self._controller(env, walker, g.state, heights, inputs)
        except (GaitNotFound, ControlError, ValueError) as exc:
            raise PolicyError(f"LQR policy: no controller for k = {params.k} m, slope "
                              f"{slope:.5g} rad, heights {heights}: {exc}") from None
        self._cache[key] = ctrl
        return ctrl, planar, use_arch

    def reset(self, env) -> None:
        ctrl, _, use_arch = self._build(env)
        self.controller = ctrl
        ctrl.reset()
        self._env = env
        # where the walker state and the stance heights sit in the observation
        st = env.unwrapped.observation_structure
        self._state_idx = np.r_[tuple(st[n] for n in STATE_NAMES if n in st)]
        self._toe_idx = st["toe_height"].start
        self._arch_idx = st["arch_height"].start if use_arch else None

    def act(self, obs, info) -> np.ndarray:
        if self.controller is None or self._env is None:
            raise RuntimeError("call reset(env) before act()")
        # (in absolute units whatever the env's observation form)
        o = cast(ToeWalkerEnv, self._env.unwrapped).physical_observation(obs)
        state = o[self._state_idx]
        use_arch = self._arch_idx is not None
        # the arch is among the inputs only where the env has one (``_build``)
        stance = FootHeights(toe=float(o[self._toe_idx]),
                             arch=float(o[self._arch_idx]) if use_arch else None)
        h = self.controller.act(state, stance)
        return heights_to_action(self._env, h.toe, h.arch if use_arch else None)

    def env_kwargs(self, env_id: str) -> dict:
        return {}

    def as_dict(self) -> dict:
        d = {"kind": "lqr", "name": self.name, "toe": self.toe, "arch": self.arch,
             "inputs": list(self.inputs) if self.inputs else None}
        if self.controller is not None:
            d["controller"] = self.controller.as_dict()
        return d


class MidStanceLQRPolicy(LQRPolicy):
    """Policy adapter of :class:`toe_env.analytic.control.MidStanceLQR`: the LQR with the
    decision at mid-stance, on the env with ``decision="mid_stance"`` (``env_kwargs``),
    linearised about the same gait as :class:`LQRPolicy` with mid-stance where the env
    puts it (``ToeWalkerEnv.mid_stance_theta`` [rad]: on the registered ids' gait family,
    the gait's theta halfway through its step time). Same arguments."""

    def __init__(self, toe: float = 0.03, arch: float | None = 0.0021,
                 inputs: tuple[str, ...] | None = None, Q=None, R=None,
                 name: str = "LQR mid-stance",
                 toe_candidates: tuple[float, ...] = PLANAR_TOE_CANDIDATES):
        super().__init__(toe, arch, inputs, Q, R, name, toe_candidates)

    def _controller(self, env, walker, gait_state, heights, inputs):
        from toe_env.analytic.control import MidStanceLQR

        u = env.unwrapped
        if getattr(u, "decision", None) != "mid_stance":
            raise PolicyError(f"{self.name} decides at mid-stance: make the env with "
                              f"decision='mid_stance' (env_kwargs), got "
                              f"decision={getattr(u, 'decision', None)!r}")
        return MidStanceLQR(walker, gait_state, heights, inputs, Q=self.Q, R=self.R,
                            name=self.name, theta_mid=float(u.mid_stance_theta))

    def env_kwargs(self, env_id: str) -> dict:
        return {"decision": "mid_stance"}

    def as_dict(self) -> dict:
        return {**super().as_dict(), "kind": "lqr-mid-stance"}
