"""The model-based LQR controller (:mod:`toe_env.analytic.control`) as a
policy for the evaluator and the comparison (:class:`agents.policies.base.Policy`).

At ``reset(env)`` it reads the model through the env's plant (``env.unwrapped.plant``:
walker parameters, slope, gait family, nominal heights, decision point), finds the
period-one gait for its nominal heights (continuation in k from Garcia's gait, then in the
arch height; cached per slope), and builds the LQR on the delayed-action step map for the
env's decision point (the plant's ``decision``):

- ``"strike"``: :class:`toe_env.analytic.control.StepToStepLQR`, which observes the
  post-strike state and sets the heights of the swing foot;
- ``"mid_stance"``: :class:`toe_env.analytic.control.MidStanceLQR`, linearised about the
  same gait, which observes the state where theta falls through the plant's
  ``mid_stance_theta`` and sets the heights of the foot that lands at the end of that
  stance, half a step less delay.

At each decision ``act(obs, info)`` decodes the observation through the env's interface
(``interface.decode``: the walker state and the stance foot's heights, whatever the
observation's form) and returns the env action for the swing foot's heights.

On the 3D envs it linearises about the env's own gait (``plant.periodic_gait``: the 3D
toe gait family of the registered ids, k = 0.5 m) on the plant's nominal heights,
controlling the toe; where the env has no gait at the slope it falls back to
continuation in k from Garcia's gait, and ``reset`` raises
:class:`agents.policies.base.PolicyError` if that fails too.

The design is that of the nominal walker (``plant.params`` on ``plant.slope``), which is
all a real robot knows. With ``oracle=True`` (the ``lqr-oracle`` policy) it is the same
design on the episode's true walker and slope (``plant.true_params`` on
``plant.true_slope``, which ``ToeWalkerRobust-v1`` draws each episode): built at each
reset about that walker's gait (Newton from the nominal gait), cached per walker and
slope, and it decodes the sensed angles on the true slope. On an env without drawn errors
the two are the same controller.

With ``predict=True`` (the ``lqr-predictor`` and ``lqr-oracle-predictor`` policies) it is
built for the sensors' delay (the plant's ``sensors.delay``, ``sensor_delay`` decisions:
``ToeWalkerRobust-v1`` has 1). The observation at decision k shows the decision state
and the stance heights of decision k - d, d = min(k, delay) (at the start of an episode
the plant shows its first reading); the policy predicts decision k's from it with the
controller's own linearised map on z = (state, stance heights) (``Az``, ``Bz`` of
:class:`~toe_env.analytic.control.MidStanceLQR` or
:class:`~toe_env.analytic.control.StepToStepLQR`, about its fixed point z* = (state*,
u*)), iterated over the d heights it commanded since:

    z_(j+1) = z* + Az (z_j - z*) + Bz (a_j - u*),   j = k - d, ..., k - 1

and acts on the predicted z_k as the LQR does on an observed one. The heights ``a_j`` [m]
are those its actions command, as the env reads them (``interface.heights_from_action``:
the controller's heights clipped to the pins' ranges and to the action's reach), which
are also the heights the delayed observation shows on the stance foot. A servo that does
not reach them (``servo_rate``, ``servo_error``) is not in the prediction: the model is
the commanded heights, as the LQR's design is. Without a delay it acts exactly as the
plain LQR.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams, FootHeights
from toe_env.analytic.analysis import arch_continuation, k_continuation
from toe_env.analytic.control import (
    ControlError,
    MidStanceLQR,
    StepToStepLQR,
    heights_from_vector,
    heights_vector,
)
from toe_env.analytic.gait import GaitNotFound, find_gait, reduced_index
from toe_env.envs.analytic_plant import AnalyticPlant

from .base import PolicyError, heights_to_action, interface_of, plant_of

#: Nominal toe heights [m] tried for the planar walker at each slope: the gait whose toe
#: touches every step with the smallest largest multiplier is the one linearised about
#: (docs/analysis.md: the most stable toe is "just within reach" and rises with slope).
PLANAR_TOE_CANDIDATES = (0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05)


def _planar_nominal(walker, toe, candidates):
    """(heights, gait) of the planar gait to stabilise at this slope: ``toe`` if given
    (``candidates`` empty), else the most stable toe-touching gait among ``candidates``."""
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
    """Policy adapter of :class:`toe_env.analytic.control.StepToStepLQR` (at the heel
    strike) and :class:`~toe_env.analytic.control.MidStanceLQR` (at mid-stance), picked
    at ``reset`` from the env's decision point (module docstring).

    Args:
        toe, arch: nominal heights [m] of the gait to stabilise (``arch`` ignored, i.e.
            retracted, when the env has no arch action).
        inputs: controlled heights; default ("toe", "arch") when the env has the arch,
            ("toe",) otherwise.
        Q, R: LQR weights (default :func:`toe_env.analytic.control.default_weights`).
        name: shown in the reports ("LQR": the controller is the one of the env's decision
            point, step-to-step at the heel strike or at mid-stance).
        toe_candidates: the planar walker's nominal toes tried at each slope
            (:data:`PLANAR_TOE_CANDIDATES`).
        oracle: design on the episode's true walker and slope (``plant.true_params``,
            ``plant.true_slope``) instead of the nominal ones (module docstring).
        predict: act on the decision state predicted from the delayed observation and
            the heights commanded since (module docstring); True or False.
    """

    def __init__(self, toe: float = 0.03, arch: float | None = 0.0021,
                 inputs: tuple[str, ...] | None = None, Q=None, R=None,
                 name: str = "LQR",
                 toe_candidates: tuple[float, ...] = PLANAR_TOE_CANDIDATES,
                 oracle: bool = False, predict: bool = False):
        if not isinstance(predict, (bool, np.bool_)):
            raise PolicyError(f"predict must be True or False, got {predict!r}")
        for label, h in (("toe", toe), ("arch", arch)):
            if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h >= 0):
                raise PolicyError(f"nominal {label} height must be a finite non-negative "
                                  f"number of metres or None, got {h!r}")
        self.toe, self.arch = toe, arch
        self.inputs = inputs
        self.toe_candidates = tuple(toe_candidates)
        self.Q, self.R = Q, R
        self.name = name
        self.oracle = bool(oracle)
        self.predict = bool(predict)
        #: Decisions the observation is late by (the plant's ``sensors.delay`` with
        #: ``predict``, else 0), set by ``reset``.
        self.delay = 0
        # The heights vectors [m] (controller inputs) of the last ``delay`` actions, oldest
        # first: as many as the observation is late by (min(decisions, delay)).
        self._commands: deque[np.ndarray] = deque(maxlen=0)
        #: Resets at which the oracle found no design on the true walker and used the
        #: nominal one.
        self.n_nominal_fallback = 0
        self._cache: dict = {}
        self.controller: StepToStepLQR | MidStanceLQR | None = None
        self._env = None  # set by reset(env)
        self._use_arch = False

    def _controller(self, plant: AnalyticPlant, walker: AnalyticWalker, gait_state,
                    heights: FootHeights, inputs: tuple[str, ...]) -> StepToStepLQR | MidStanceLQR:
        """The controller about the post-strike ``gait_state`` on ``heights`` [m], at the
        plant's decision point."""
        if plant.decision == "mid_stance":
            return MidStanceLQR(walker, gait_state, heights, inputs, Q=self.Q, R=self.R,
                                name=self.name, theta_mid=float(plant.mid_stance_theta))
        return StepToStepLQR(walker, gait_state, heights, inputs, Q=self.Q, R=self.R,
                             name=self.name)

    def _model(self, plant: AnalyticPlant) -> tuple[AnalyticWalkerParams, float]:
        """The walker and slope [rad] designed on: the nominal ones, or the oracle's true
        ones."""
        if self.oracle:
            return plant.true_params, float(plant.true_slope)
        return plant.params, float(plant.slope)

    @staticmethod
    def _env_gait(plant: AnalyticPlant, params: AnalyticWalkerParams,
                  slope: float) -> np.ndarray | None:
        """The 3D gait (post-strike state (6,)) of ``params`` on ``slope`` [rad] on the
        plant's nominal heights: for the nominal walker the env's own
        (``plant.periodic_gait``; None where it has none), for another (the oracle's)
        Newton from the nominal gait (``GaitNotFound`` if none is found)."""
        nominal = plant.periodic_gait(float(plant.slope))
        if params == plant.params and slope == float(plant.slope):
            return nominal
        if nominal is None:
            raise GaitNotFound("the nominal walker has no gait to start the true one's from")
        try:
            return find_gait(AnalyticWalker(params, slope), plant.nominal_heights,
                             guess=nominal).state
        except np.linalg.LinAlgError as exc:
            raise GaitNotFound(f"Newton failed: {exc}") from None

    def _build(self, plant: AnalyticPlant, params: AnalyticWalkerParams,
               slope: float) -> StepToStepLQR | MidStanceLQR:
        """The controller designed on ``params`` on ``slope`` [rad] (cached)."""
        planar = bool(plant.planar)
        use_arch = bool(plant.use_arch) and not planar
        arch = self.arch if use_arch else None
        inputs = self.inputs or (("toe", "arch") if use_arch and arch is not None else ("toe",))
        theta_mid = float(plant.mid_stance_theta) if plant.decision == "mid_stance" else None
        key = (id(plant), params, slope, self.toe, arch, inputs, plant.decision, theta_mid)
        if key in self._cache:
            return self._cache[key]
        heights = FootHeights(toe=self.toe, arch=arch)
        walker = AnalyticWalker(params, slope)
        try:
            family_gait = None if planar else self._env_gait(plant, params, slope)
            if family_gait is not None:
                # about the env's own gait (its nominal heights; the inputs default to
                # the toe: the nominal arch of the family does not touch)
                heights = plant.nominal_heights
                inputs = self.inputs or ("toe",)
                ctrl = self._controller(plant, walker, family_gait, heights, inputs)
            else:
                if planar:
                    heights, g = _planar_nominal(walker, self.toe, self.toe_candidates)
                else:
                    g = k_continuation(params, slope, FootHeights(toe=self.toe, arch=None))
                    if arch is not None:
                        g = arch_continuation(walker, self.toe, arch, g)
                        if g is None:
                            raise GaitNotFound("no gait with the arch by continuation")
                ctrl = self._controller(plant, walker, g.state, heights, inputs)
        except (GaitNotFound, ControlError, ValueError) as exc:
            raise PolicyError(f"LQR policy: no controller for k = {params.k} m, slope "
                              f"{slope:.5g} rad, heights {heights}, decision "
                              f"{plant.decision!r}: {exc}") from None
        self._cache[key] = ctrl
        return ctrl

    def reset(self, env) -> None:
        plant = plant_of(env)
        if not isinstance(plant, AnalyticPlant):
            raise PolicyError(f"{self.name} needs the analytic walker's model "
                              f"(ToeWalker ids), not {type(plant).__name__}")
        try:
            ctrl = self._build(plant, *self._model(plant))
        except PolicyError:
            if not self.oracle:
                raise
            # The true walker has no gait (or none whose stance reaches the env's
            # mid-stance): the oracle knows no better design than the nominal one.
            ctrl = self._build(plant, plant.params, float(plant.slope))
            self.n_nominal_fallback += 1
        self.controller = ctrl
        ctrl.reset()
        self._env = env
        self._use_arch = bool(plant.use_arch) and not plant.planar
        self.delay = int(plant.sensors.delay) if self.predict else 0
        self._commands = deque(maxlen=self.delay)

    def predicted(self, state: np.ndarray, stance: FootHeights) -> tuple[np.ndarray, FootHeights]:
        """The decision state (reduced) [rad, rad/s] and stance heights [m] now, predicted
        from the observed ``state`` (6,) and ``stance`` heights of min(decisions since
        reset, ``delay``) decisions ago through the controller's linearised map and the
        heights commanded since (module docstring); the observed ones without a delay."""
        ctrl = self.controller
        assert ctrl is not None  # (act() checked)
        idx = reduced_index(ctrl.walker)
        s = np.asarray(state, dtype=float)[idx]
        fixed = ctrl.m_star if isinstance(ctrl, MidStanceLQR) else ctrl.x_star
        z_star = np.concatenate([fixed, ctrl.u_star])
        z = np.concatenate([s, heights_vector(stance, ctrl.inputs)])
        for a in self._commands:
            z = z_star + ctrl.Az @ (z - z_star) + ctrl.Bz @ (a - ctrl.u_star)
        return z[:idx.size], heights_from_vector(z[idx.size:], ctrl.inputs, stance)

    def act(self, obs, info) -> np.ndarray:
        if self.controller is None or self._env is None:
            raise RuntimeError("call reset(env) before act()")
        # the walker state and the stance heights, whatever the observation's form
        interface = interface_of(self._env)
        slope = float(plant_of(self._env).true_slope) if self.oracle else None
        state, stance, _ = interface.decode(obs, slope=slope)
        # the arch is among the inputs only where the env has one (``_build``)
        if not self._use_arch:
            stance = FootHeights(toe=stance.toe, arch=None)
        if self._commands:  # (a delay, and heights commanded since the reading)
            state, stance = self.predicted(state, stance)
        h = self.controller.act(state, stance)
        # (the controller clips to its walker's ranges; the oracle's walker may have a
        # longer toe, and so a longer range, than the env's nominal one)
        toe_range, arch_range = interface.height_ranges()
        toe = h.toe if h.toe is None else min(max(h.toe, toe_range[0]), toe_range[1])
        arch = h.arch if self._use_arch else None
        if arch is not None and arch_range is not None:
            arch = min(max(arch, arch_range[0]), arch_range[1])
        action = heights_to_action(self._env, toe, arch)
        if self.delay:  # (the heights this action commands, as the env reads it)
            commanded = interface.heights_from_action(action)
            if not self._use_arch:
                commanded = FootHeights(toe=commanded.toe, arch=None)
            self._commands.append(heights_vector(commanded, self.controller.inputs))
        return action

    def as_dict(self) -> dict:
        d = {"kind": "lqr", "name": self.name, "toe": self.toe, "arch": self.arch,
             "inputs": list(self.inputs) if self.inputs else None, "oracle": self.oracle,
             "predict": self.predict, "delay": self.delay,
             "n_nominal_fallback": self.n_nominal_fallback}
        if self.controller is not None:
            d["controller"] = self.controller.as_dict()
        return d
