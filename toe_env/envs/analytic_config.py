"""The analytic env's settings, checked in one place.

:func:`make_config` turns :class:`~toe_env.envs.toe_walker.ToeWalkerEnv`'s constructor
arguments into one frozen :class:`ToeWalkerConfig`, or raises naming the argument. Every
rule that ties two options together is here, in the order it is checked:

- ``use_arch`` defaults to True in 3D and False on the planar model, which has no arch:
  ``use_arch=True`` there is refused (it was once ignored); ``params`` must match the
  model, and a dict of fields goes on top of the model's default walker;
- ``initial_state`` defaults to ``"gait"`` on the planar model, ``"paper"`` in 3D;
  ``init_noise`` has 6 values (or 4 planar ones; the roll ones are zeroed planar);
- a ``retracted`` pin is off in ``init_heights`` but not in ``nominal_heights`` (the
  gait's heights, so an env with a retracted pin starts on its twin's gait);
- ``action_mode="relative"`` and ``observation="deviation"`` need a nominal height for
  every pin in use;
- ``slope_course`` needs the planar model, and neither ``observation="deviation"`` nor
  ``reward="gait_tracking"`` (both refer to one slope's gait), and fits ``slope_range``;
- the deviation observation's reference depends on the decision point (the gait's
  post-strike or mid-stance state: :meth:`AnalyticPlant.gait_at_decision
  <toe_env.envs.analytic_plant.AnalyticPlant.gait_at_decision>`, checked at reset);
- the robustness settings (:mod:`toe_env.envs.robustness`): ``params_error`` draws only
  walkers ``params`` allows, ``slope_error`` keeps the true slope within the physics'
  slopes.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from toe_env.analytic import (
    PAPER_INITIAL_STATE,
    PAPER_TOE_HEIGHT,
    STATE_NAMES,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    validate_state,
)
from toe_env.analytic.gait import PLANAR_IDX

from .course import SlopeCourse
from .robustness import Sensors, Servo, WalkerErrors, sensors, servo, walker_errors
from .vocabulary import ACTION_MODES, MAX_FRAME_SIZE, RewardMode, make_reward

MODELS = ("3d", "planar")
DECISIONS = ("strike", "mid_stance")
INITIAL_STATES = ("paper", "gait")
OBSERVATIONS = ("absolute", "deviation", "sensed")
RENDER_MODES = ("human", "rgb_array")

#: Half-range [m] of a relative action (``action_mode="relative"``): action 0 is the
#: nominal height, +-1 is +-7.5 mm around it (clipped to the pin's physical range).
DEFAULT_RELATIVE_RANGE = 0.0075
#: Scales of the deviation observation (``observation="deviation"``): angles [rad] and
#: rates [rad/s] of the state and the slope [rad] are divided by ``state_scale``, the
#: stance heights [m] by ``height_scale``.
DEFAULT_STATE_SCALE = 0.01
DEFAULT_HEIGHT_SCALE = 0.001

#: Default slope ranges [rad]: 1.25 to 1.75 degrees around the paper's 1.5 degrees for the
#: 3D walker; Garcia's stable range for the planar one.
DEFAULT_SLOPE_RANGE_3D = (math.radians(1.25), math.radians(1.75))
DEFAULT_SLOPE_RANGE_PLANAR = (0.004, 0.012)

#: Slopes the physics accepts [rad] (open interval).
SLOPE_LIMIT = 0.5


def number(name: str, value, unit: str) -> float:
    """``value`` as a float; ``ValueError`` naming the argument ``name`` unless it is a
    finite real number (not a bool)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number [{unit}], got {value!r}")
    return float(value)


def _flag(name: str, value) -> bool:
    """``value`` as a bool; ``TypeError`` naming ``name`` unless it is one."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _pixels(name: str, value) -> int:
    """A frame size: ``ValueError`` naming ``name`` unless it is a whole number of pixels
    in [1, :data:`~toe_env.envs.vocabulary.MAX_FRAME_SIZE`] (the treadmill env's bound)."""
    v = float(value) if isinstance(value, numbers.Real) and not isinstance(
        value, (bool, np.bool_)) else math.nan
    if not (math.isfinite(v) and 1 <= v <= MAX_FRAME_SIZE and v.is_integer()):
        raise ValueError(f"{name} = {value!r} must be a whole number of pixels in "
                         f"[1, {MAX_FRAME_SIZE}]")
    return int(v)


@dataclass(frozen=True, eq=False)
class ToeWalkerConfig:
    """The analytic env's checked settings (:func:`make_config`; the arguments' meaning is
    in :class:`~toe_env.envs.toe_walker.ToeWalkerEnv`'s docs). Derived entries:
    ``planar``; ``idx`` the state entries the model has (planar: 4 of 6); ``toe_range``,
    ``arch_range`` [m] the pins' physical ranges; ``toe_out``, ``arch_out`` whether the
    pin never touches (retracted, or no arch in use); ``init_noise`` (6,) [rad, rad/s];
    ``has_noise``; ``paper_state`` (6,) the paper's start (planar: no roll);
    ``tracks_gait`` the reward needs a target gait; ``time_unit`` sqrt(l/g) [s];
    ``walker_errors``, ``servo``, ``sensors`` the robustness settings
    (:mod:`toe_env.envs.robustness`)."""

    model: str
    planar: bool
    use_arch: bool
    params: AnalyticWalkerParams
    observe_slope: bool
    slope_range: tuple[float, float]
    initial_state: str
    idx: np.ndarray
    init_noise: np.ndarray
    has_noise: bool
    paper_state: np.ndarray
    toe_range: tuple[float, float]
    arch_range: tuple[float, float]
    retracted: frozenset[str]
    toe_out: bool
    arch_out: bool
    decision: str
    init_heights: FootHeights
    nominal_heights: FootHeights
    action_mode: str
    relative_range: float
    observation: str
    state_scale: float
    height_scale: float
    reward_mode: RewardMode
    tracks_gait: bool
    push_prob: float
    push_std: float
    time_unit: float
    rate_bound: float
    slope_course: SlopeCourse | None
    walker_errors: WalkerErrors
    servo: Servo
    sensors: Sensors
    render_mode: str | None
    width: int
    height: int

    def parse_state(self, state, where: str) -> np.ndarray:
        """A walker state (6,) [rad, rad/s] (``options["state"]``; 4 planar values also
        taken on the planar model), a new array; ``ValueError`` naming ``where`` and the
        entry unless it is one the physics accepts and the observation can show: every
        entry finite, theta and alpha in (-pi/2, pi/2), phi in [-pi, pi] (the hip angle
        of a walker, not a number of turns), the rates within +-``rate_bound``, and the
        planar model's roll entries 0."""
        n = len(self.idx)
        try:
            st = np.asarray(state, dtype=float)
        except (TypeError, ValueError):
            st = np.full(1, np.nan)  # (refused just below)
        if self.planar and st.shape == (4,):
            full = np.zeros(6)
            full[self.idx] = st
            st = full
        if st.shape != (6,):
            names = tuple(STATE_NAMES[i] for i in self.idx)
            raise ValueError(f"{where} must have shape ({n},) = {names} (rad, rad/s), "
                             f"got {state!r}")
        try:
            st = validate_state(st, self.params).copy()
        except ParameterError as err:
            raise ValueError(f"{where}: {err}") from None
        if not abs(st[1]) <= math.pi:
            raise ValueError(f"{where}: phi (the hip angle) = {float(st[1])!r} rad must lie in "
                             "[-pi, pi]")
        for i in (3, 4, 5):
            if not abs(st[i]) <= self.rate_bound:
                raise ValueError(f"{where}: {STATE_NAMES[i]} = {float(st[i])!r} rad/s must lie "
                                 f"within +-rate_bound = {self.rate_bound:g} rad/s")
        return st

    def parse_heights(self, heights, where: str, retract: bool = True) -> FootHeights:
        """Stance-foot heights [m] (``init_heights``, ``options["heights"]``) checked
        against the pins' ranges (``ValueError`` naming ``where``); a retracted pin's
        height becomes None unless ``retract`` is False."""
        return _parse_heights(heights, where, self.use_arch, self.toe_range, self.arch_range,
                              (self.toe_out, self.arch_out) if retract
                              else (False, not self.use_arch))


def _parse_heights(heights, where: str, use_arch: bool, toe_range: tuple[float, float],
                   arch_range: tuple[float, float], out: tuple[bool, bool]) -> FootHeights:
    """:meth:`ToeWalkerConfig.parse_heights`, ``out`` the (toe, arch) pins taken off."""
    if isinstance(heights, FootHeights):
        toe, arch = heights.toe, heights.arch
    elif isinstance(heights, dict):
        unknown = set(heights) - {"toe", "arch"}
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)} (use 'toe', 'arch')")
        needed = ("toe", "arch") if use_arch else ("toe",)
        missing = [k for k in needed if k not in heights]
        if missing:
            raise ValueError(f"{where}: the {' and '.join(missing)} height is required "
                             "(metres, or None for retracted)")
        toe, arch = heights.get("toe"), heights.get("arch")
    else:
        try:
            seq = list(np.atleast_1d(np.asarray(heights, dtype=float)))
        except (TypeError, ValueError):
            seq = []  # (refused just below, with the argument's name)
        if len(seq) not in (1, 2):
            raise ValueError(f"{where}: give {{'toe': m, 'arch': m}} or 1-2 numbers, "
                             f"got {heights!r}")
        toe = seq[0]
        arch = seq[1] if len(seq) == 2 else None
    if not use_arch and arch is not None:
        raise ValueError(f"{where}: this env has no arch (use_arch=False or planar), "
                         f"got arch={arch!r}")
    # None means retracted (never touches).
    for name, value, (lo, hi) in (("toe", toe, toe_range), ("arch", arch, arch_range)):
        if value is None:
            continue
        v = value if isinstance(value, numbers.Real) else math.nan
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{where}: {name} height {value!r} m must be finite and in "
                             f"[{lo}, {hi}] m, or None (retracted)")
    return FootHeights(toe=None if toe is None or out[0] else float(toe),
                       arch=None if arch is None or out[1] else float(arch))


def _use_arch(use_arch, planar: bool) -> bool:
    """The rule: ``use_arch`` None is True in 3D, False on the planar model; True on the
    planar model is refused (it has no arch)."""
    if use_arch is None:
        return not planar
    if _flag("use_arch", use_arch) and planar:
        raise ValueError("use_arch=True needs model='3d': the planar model has no arch "
                         "(pass use_arch=False or leave it unset)")
    return bool(use_arch)


def _params(params, planar: bool, model: str) -> AnalyticWalkerParams:
    """``params`` as the model's ``AnalyticWalkerParams`` (a dict: fields on top of the
    model's default walker)."""
    if params is None:
        return AnalyticWalkerParams.planar_garcia() if planar else AnalyticWalkerParams()
    if isinstance(params, dict):
        known = {f.name for f in dataclasses.fields(AnalyticWalkerParams)}
        unknown = sorted(str(k) for k in params if k not in known)
        if unknown:
            raise ValueError(f"params: unknown fields {unknown}; AnalyticWalkerParams has "
                             f"{sorted(known)}")
        try:
            if planar:
                return AnalyticWalkerParams.planar_garcia(**params)
            return AnalyticWalkerParams(**params)
        except ParameterError as err:
            raise ParameterError(f"params: {err}") from None
    if not isinstance(params, AnalyticWalkerParams):
        raise TypeError(f"params must be an AnalyticWalkerParams, a dict or None, got "
                        f"{type(params).__name__}")
    if bool(params.planar) != planar:
        raise ValueError(f"params.planar = {params.planar} does not match model={model!r}")
    return params


def _slope_range(slope_range, planar: bool) -> tuple[float, float]:
    if slope_range is None:
        lo, hi = DEFAULT_SLOPE_RANGE_PLANAR if planar else DEFAULT_SLOPE_RANGE_3D
    else:
        try:
            lo, hi = slope_range
        except (TypeError, ValueError):
            raise ValueError(f"slope_range must be (low, high) [rad], got "
                             f"{slope_range!r}") from None
        lo, hi = number("slope_range", lo, "rad"), number("slope_range", hi, "rad")
    if not (lo <= hi and -SLOPE_LIMIT < lo and hi < SLOPE_LIMIT):
        raise ValueError(f"slope_range = {slope_range!r} rad must be finite, low <= high, "
                         f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
    return (lo, hi)


def _init_noise(init_noise, idx: np.ndarray, planar: bool) -> np.ndarray:
    try:
        noise = np.broadcast_to(np.asarray(init_noise, dtype=float), (6,)).copy() \
            if np.ndim(init_noise) == 0 else np.asarray(init_noise, dtype=float)
    except (TypeError, ValueError):
        noise = np.full(1, np.nan)  # (refused just below, with the argument's name)
    if noise.shape == (len(idx),) and planar:
        full = np.zeros(6)
        full[idx] = noise
        noise = full
    if noise.shape != (6,) or not np.all(np.isfinite(noise)) or np.any(noise < 0):
        raise ValueError(f"init_noise must be a non-negative scalar or {len(idx)} "
                         f"values (one per state component), got {init_noise!r}")
    if planar:
        noise[[2, 5]] = 0.0
    return noise


def _retracted(retracted) -> frozenset[str]:
    if isinstance(retracted, str):
        retracted = (retracted,)  # (a lone name, "toe" for ("toe",))
    try:
        retracted = tuple(retracted)
    except TypeError:
        raise ValueError(f"retracted must be a tuple of pin names ('toe', 'arch'), got "
                         f"{retracted!r}") from None
    bad = [r for r in retracted if r not in ("toe", "arch")]
    if bad:
        raise ValueError(f"retracted must name 'toe' and/or 'arch', got {bad}")
    return frozenset(retracted)


def _choice(name: str, value, options: tuple[str, ...]) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def _default_heights(planar: bool, use_arch: bool, toe_range: tuple[float, float],
                     arch_range: tuple[float, float]) -> dict:
    """The default ``init_heights``: planar, the top of the toe's range (out of reach of
    Garcia's gait); 3D, the paper's toe, and the arch at mid-range with ``use_arch``."""
    if planar:
        return {"toe": toe_range[1]}
    if use_arch:
        return {"toe": PAPER_TOE_HEIGHT, "arch": 0.5 * (arch_range[0] + arch_range[1])}
    return {"toe": PAPER_TOE_HEIGHT}


def _check_nominal(nominal: FootHeights, out: tuple[bool, bool], action_mode: str,
                   observation: str) -> None:
    """The rule: relative actions and the deviation observation need a nominal height for
    every pin in use."""
    for pin, pin_out in (("toe", out[0]), ("arch", out[1])):
        if not pin_out and getattr(nominal, pin) is None and (
                action_mode == "relative" or observation == "deviation"):
            raise ValueError(f"action_mode='relative' and observation='deviation' need a "
                             f"nominal {pin} height: init_heights['{pin}'] is None "
                             f"(retract it with retracted=('{pin}',) instead)")


def _check_course(course: SlopeCourse | None, planar: bool, observation: str,
                  tracks_gait: bool, slopes: tuple[float, float]) -> None:
    """The rule: a slope course needs the planar model, no gait of one slope (deviation
    observation, gait tracking) and a course that fits ``slope_range``."""
    if course is None:
        return
    if not planar:
        raise ValueError("slope_course needs model='planar': in the 3D model the roll "
                         "R(alpha) sits between the slope and the pitch, so a slope change "
                         "cannot keep the walker's pose by re-expressing its angles")
    if observation == "deviation" or tracks_gait:
        raise ValueError("slope_course cannot be combined with observation='deviation' or "
                         "reward='gait_tracking': both refer to the gait of one slope per "
                         "episode")
    course.check_range(slopes)


def _pushes(push_prob, push_std) -> tuple[float, float]:
    p = number("push_prob", push_prob, "probability")
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"push_prob must lie in [0, 1], got {push_prob!r}")
    s = number("push_std", push_std, "m/s")
    if s < 0.0:
        raise ValueError(f"push_std must be >= 0 m/s, got {push_std!r}")
    return p, s


def _scales(relative_range, state_scale, height_scale) -> tuple[float, float, float]:
    rel = number("relative_range", relative_range, "m")
    if not rel > 0.0:
        raise ValueError(f"relative_range must be > 0 m, got {relative_range!r}")
    return rel, number("state_scale", state_scale, "rad"), number("height_scale", height_scale, "m")


def make_config(*, model: str, use_arch: bool | None, params, slope_range, slope_course,
                initial_state: str | None, init_noise: Any, init_heights: dict | None,
                observe_slope: bool, reward: str, fall_penalty: float,
                tracking_weight: float, target_speed: float, speed_weight: float,
                push_prob: float, push_std: float, rate_bound: float | None,
                retracted, decision: str, action_mode: str, relative_range: float,
                observation: str, state_scale: float, height_scale: float,
                params_error, slope_error: float, servo_rate: float | None,
                servo_error: float, sensor_noise: Any, sensor_delay: int,
                render_mode: str | None, width: int, height: int) -> ToeWalkerConfig:
    """The checked :class:`ToeWalkerConfig` of the env's constructor arguments (the rules
    of the module docstring); ``ValueError`` or ``TypeError`` naming the argument."""
    # The model and its parameters.
    planar = _choice("model", model, MODELS) == "planar"
    use_arch = _use_arch(use_arch, planar)
    walker = _params(params, planar, model)
    observe_slope = _flag("observe_slope", observe_slope)
    slopes = _slope_range(slope_range, planar)
    # The start.
    if initial_state is None:
        initial_state = "gait" if planar else "paper"
    _choice("initial_state", initial_state, INITIAL_STATES)
    idx = PLANAR_IDX if planar else np.arange(6)
    noise = _init_noise(init_noise, idx, planar)
    paper = np.asarray(PAPER_INITIAL_STATE, dtype=float)
    if planar:
        paper[[2, 5]] = 0.0
    # The pins, the decision point and the start heights.
    toe_range, arch_range = walker.toe_height_range(), walker.arch_height_range()
    pins_out = _retracted(retracted)
    toe_out = "toe" in pins_out  # the toe never touches
    arch_out = "arch" in pins_out or not use_arch  # nor the arch
    _choice("decision", decision, DECISIONS)
    if init_heights is None:
        init_heights = _default_heights(planar, use_arch, toe_range, arch_range)
    start = _parse_heights(init_heights, "init_heights", use_arch, toe_range, arch_range,
                           (toe_out, arch_out))
    nominal = _parse_heights(init_heights, "init_heights", use_arch, toe_range, arch_range,
                             (False, not use_arch))
    # The action and observation forms.
    _choice("action_mode", action_mode, ACTION_MODES)
    rel = _scales(relative_range, 1.0, 1.0)[0]
    _choice("observation", observation, OBSERVATIONS)
    s_scale, h_scale = _scales(rel, state_scale, height_scale)[1:]
    for name, v in (("state_scale", s_scale), ("height_scale", h_scale)):
        if not v > 0.0:
            raise ValueError(f"{name} must be > 0, got {v!r}")
    _check_nominal(nominal, (toe_out, arch_out), action_mode, observation)
    # The reward and the pushes.
    mode = make_reward(reward, fall_penalty=fall_penalty, tracking_weight=tracking_weight,
                       target_speed=target_speed, speed_weight=speed_weight)
    tracks_gait = "reward_tracking" in mode.part_names
    p_push, s_push = _pushes(push_prob, push_std)
    # The observed rates' bound.
    time_unit = math.sqrt(walker.l / walker.g)
    bound = number("rate_bound", rate_bound, "rad/s") if rate_bound is not None \
        else 20.0 / time_unit
    if not bound > 0:
        raise ValueError(f"rate_bound must be finite and > 0 rad/s, got {rate_bound!r}")
    # The slope course (docs/env.md, "Slope courses").
    course = SlopeCourse.parse(slope_course)
    _check_course(course, planar, observation, tracks_gait, slopes)
    # What a real walker gets wrong (toe_env/envs/robustness.py).
    errors = walker_errors(params_error, slope_error, walker, slopes, SLOPE_LIMIT)
    pins = servo(servo_rate, servo_error)
    sensing = sensors(sensor_noise, sensor_delay, idx, planar)
    # Rendering.
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be None or one of {list(RENDER_MODES)}, "
                         f"got {render_mode!r}")
    return ToeWalkerConfig(
        model=model, planar=planar, use_arch=use_arch, params=walker,
        observe_slope=observe_slope, slope_range=slopes, initial_state=initial_state,
        idx=idx, init_noise=noise, has_noise=bool(np.any(noise > 0)), paper_state=paper,
        toe_range=toe_range, arch_range=arch_range, retracted=pins_out, toe_out=toe_out,
        arch_out=arch_out, decision=decision, init_heights=start, nominal_heights=nominal,
        action_mode=action_mode, relative_range=rel, observation=observation,
        state_scale=s_scale, height_scale=h_scale, reward_mode=mode, tracks_gait=tracks_gait,
        push_prob=p_push, push_std=s_push, time_unit=time_unit, rate_bound=bound,
        slope_course=course, walker_errors=errors, servo=pins, sensors=sensing,
        render_mode=render_mode, width=_pixels("width", width),
        height=_pixels("height", height))
