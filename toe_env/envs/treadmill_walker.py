"""Gymnasium env: the kneed passive walker of the seed paper's section V, in PyBullet.

A thin layer over :class:`toe_env.bullet.walk.TreadmillWalk`; all physics lives in
:mod:`toe_env.bullet`. This module checks the arguments, maps actions to pin heights,
draws the randomised quantities from the env's own ``np_random`` and builds the
observation, reward and info.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import sys
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from toe_env.bullet.params import BulletWalkerParams, SimParams, TreadmillParams
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchState
from toe_env.errors import ParameterError

from .vocabulary import StepRecord, make_reward

OBS_NAMES: tuple[str, ...] = (
    "roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate",
    "vx", "vy", "vz",
    "left_hip", "right_hip", "left_knee", "right_knee",
    "left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate",
    "stance_toe", "stance_arch", "swing_toe", "swing_arch",
    "stance_side", "slope",
)
"""Names of the observation's entries, in order (see the class docstring's table)."""

OBS_UNITS: dict[str, str] = {
    **dict.fromkeys(("roll", "pitch", "yaw"), "rad"),
    **dict.fromkeys(("roll_rate", "pitch_rate", "yaw_rate"), "rad/s"),
    **dict.fromkeys(("vx", "vy", "vz"), "m/s"),
    **dict.fromkeys(("left_hip", "right_hip", "left_knee", "right_knee"), "rad"),
    **dict.fromkeys(("left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate"),
                    "rad/s"),
    **dict.fromkeys(("stance_toe", "stance_arch", "swing_toe", "swing_arch"), "m"),
    "stance_side": "-",
    "slope": "rad",
}
"""Unit of each observation entry, by name."""

#: Belt slopes the simulation accepts [deg]: the range of ``SimParams.slope_deg``.
SLOPE_RANGE_DEG: tuple[float, float] = next(
    f.metadata["range"] for f in dataclasses.fields(SimParams) if f.name == "slope_deg")
#: Belt speeds the treadmill accepts [m/s], either way (``Treadmill.set_speed``).
BELT_SPEED_LIMIT = 5.0
#: Largest ``rgb_array`` frame side [px].
MAX_FRAME_SIZE = 4096
#: Longest ``max_step_time`` [s].
MAX_STEP_TIME_LIMIT = 60.0
#: Belt slopes the simulation accepts [rad] (the reset option ``"slope"``).
SLOPE_RANGE: tuple[float, float] = (math.radians(SLOPE_RANGE_DEG[0]),
                                    math.radians(SLOPE_RANGE_DEG[1]))
#: ``reset(options=...)`` keys; ``"slope"`` is in rad, as in the analytic env (the
#: constructor's ``slope_deg`` stays in degrees, the unit of ``SimParams.slope_deg``).
RESET_OPTIONS = ("launch", "slope", "belt_speed", "pins")
#: The pin kinds ``info["contacts"]`` names, the analytic env's vocabulary (the walker's
#: links are ``<side>_toe_pin`` and ``<side>_arch_pin``; ``info["contact_pins"]`` keeps those).
CONTACT_KINDS: tuple[str, ...] = ("toe", "arch")
#: Reward modes of :mod:`toe_env.envs.vocabulary` this env offers (``"gait_tracking"``
#: needs a target gait, which the PyBullet walker has none of).
REWARD_MODES = ("steps", "speed")

# What step() says when it cannot step (see TreadmillWalkerEnv._step_error).
_NEED_RESET = "call reset() before step()"
_FALLEN = "the walker has fallen (terminated=True): call reset()"
_CLOSED = "the env is closed: make a new one (gymnasium.make) to go on"
_COPIED = ("this env is a copy (pickle or copy.deepcopy) made mid-episode; the PyBullet"
           " episode does not copy: call reset() on the copy before step()")


def _number(name: str, value: Any, lo: float, hi: float, unit: str = "",
            lo_open: bool = False) -> float:
    """``value`` as a float, or a ValueError naming ``name`` unless it is a finite real
    number in [lo, hi] (``(lo, hi]`` with ``lo_open``)."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi):
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{name} = {value!r} must be a finite number in {interval}"
                         f"{' ' + unit if unit else ''}")
    return v


def contact_kinds(pins) -> tuple[str, ...]:
    """The kinds of :data:`CONTACT_KINDS` among the pin links ``pins`` (e.g.
    ``("right_toe_pin", "left_toe_pin")`` -> ``("toe",)``), in that order."""
    touched = {name.rsplit("_", 2)[-2] for name in pins}
    return tuple(k for k in CONTACT_KINDS if k in touched)


def _frame_size(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or not 1 <= int(value) <= MAX_FRAME_SIZE:
        raise ValueError(f"{name} = {value!r} must be a whole number of pixels in"
                         f" [1, {MAX_FRAME_SIZE}]")
    return int(value)


def _dataclass_arg(name: str, cls: type, value: Any, default: Any):
    """``value`` as a ``cls``: an instance as it is, a dict as its fields, None as
    ``default``; anything else, unknown fields or bad values raise naming ``name``."""
    if value is None:
        return default
    if isinstance(value, cls):
        return value
    if not isinstance(value, dict):
        raise TypeError(f"{name} must be a {cls.__name__}, a dict of its fields or None,"
                        f" got {type(value).__name__} {value!r}")
    known = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(value) - set(known), key=str)
    if unknown:
        raise ValueError(f"{name}: unknown {cls.__name__} fields {unknown}; known: {known}")
    try:
        return cls(**value)
    except ParameterError as err:
        raise ParameterError(f"{name}: {err}") from None


def _pins(name: str, value: Any, travel: tuple[float, float]) -> tuple[float, float] | None:
    """(toe, arch) pin heights [m] within their travel, or None (both retracted)."""
    if value is None:
        return None
    if isinstance(value, (str, bytes, dict)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be (toe, arch) heights [m] or None (retracted), got"
                         f" {value!r}")
    return (_number(f"{name}[0] (toe)", value[0], 0.0, travel[0], "m"),
            _number(f"{name}[1] (arch)", value[1], 0.0, travel[1], "m"))


def _span_check(name: str, centre: float, spread: float, lo: float, hi: float,
                unit: str) -> None:
    """Raise naming ``name`` unless centre +- spread lies within [lo, hi]."""
    if centre - spread < lo or centre + spread > hi:
        raise ValueError(f"{name}: {centre:g} +- {spread:g} {unit} reaches outside the"
                         f" valid range [{lo:g}, {hi:g}] {unit}")


def _noisy_launch(base: LaunchState, noise: np.ndarray) -> LaunchState:
    """``base`` with launch noise (9 numbers in [-n, n], the last unused): angles shifted
    by ``0.05 * noise`` rad, rates scaled by ``1 + noise``."""
    return dataclasses.replace(
        base,
        stance_angle=base.stance_angle + 0.05 * noise[0],
        swing_angle=base.swing_angle + 0.05 * noise[1],
        swing_knee=max(0.0, base.swing_knee + 0.05 * noise[2]),
        roll=base.roll + 0.05 * noise[3],
        pitch_rate=base.pitch_rate * (1 + noise[4]),
        roll_rate=base.roll_rate * (1 + noise[5]),
        swing_rate=base.swing_rate * (1 + noise[6]),
        swing_knee_rate=base.swing_knee_rate * (1 + noise[7]),
    )


class TreadmillWalkerEnv(gym.Env, EzPickle):
    r"""## Description

    The 3D passive dynamic walker with knees of Mizoguchi, Mikami and Hyodo, "Passive sole
    constraining method to stabilize 3D passive dynamic walking", section V: about 300 mm
    tall and 200 mm wide, two legs of thigh and shank, a hip axle carrying two added
    weights of 0.45 kg, feet made of two slightly rounded runners along the side edges,
    a toe pin at the front and a lateral-arch pin at the outer side edge of each foot,
    on a treadmill inclined at 5.5 deg. Hips and knees are passive (the knee latches at
    full extension and is released at the start of the next swing); the pins are the only
    thing set from outside. Their heights act as brakes: a pin touches the belt only once
    the foot has pitched (toe) or rolled outward (arch) far enough, and then the foot
    turns about the pin.

    One env step is one walking step, from one heel strike to the next (detected from
    contacts). The belt really moves and drags the feet by friction; by default its speed
    follows the walker's position on the treadmill (the belt-speed law of
    :meth:`toe_env.bullet.treadmill.Treadmill.control`, as an auto-paced treadmill): every
    10 ms the belt accelerates in proportion to the hip's distance from the treadmill's
    centre plus its filtered speed over the treadmill, bounded to 0.5 m/s^2, so the walker
    is brought back to the centre over a few seconds (docs/bullet.md, "Belt-speed law").
    The belt does this sideways too (an omnidirectional treadmill,
    ``TreadmillParams.lateral_follow``), so a drifting heading does not walk it off the side.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the pin heights of the foot that just left the belt
    (the new swing foot), rescaled linearly to the pins' travel. They take effect while
    that foot is in the air and are held from the moment it touches the belt.

    | Num | Action | Min | Max | Unit after rescaling |
    |-----|--------|-----|-----|----------------------|
    | 0 | toe pin height above the sole plane | -1 (0 m) | 1 (``toe_travel``, 0.02 m, retracted) | m |
    | 1 | arch pin height above the sole plane | -1 (0 m) | 1 (``arch_travel``, 0.02 m, retracted) | m |

    ## Observation Space

    ``Box(low, high, (23,), float32)`` with finite bounds; values are clipped to them
    (and a non-finite value is replaced by 0 and ends the episode as a fall,
    ``"non_finite_state"``). Frame: the belt's; x down the slope (walking direction), z
    normal to the belt. Read entries by name, not by index:
    ``env.unwrapped.observation_structure`` maps each name of :data:`OBS_NAMES` to its
    slice of the observation and :data:`OBS_UNITS` gives its unit;
    ``env.unwrapped.slope`` is the episode's belt slope [rad] and
    ``env.unwrapped.slope_range`` the range [rad] a reset draws it from.

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0 | roll of the hip axle (+: leans to the walker's right) | -pi | pi | rad |
    | 1 | pitch of the body: mean pitch of the two thighs (+: feet behind hip) | -pi | pi | rad |
    | 2 | yaw of the hip axle (heading) | -pi | pi | rad |
    | 3-5 | roll, pitch, yaw rates | -50 | 50 | rad/s |
    | 6-8 | hip velocity relative to the belt surface (x, y, z) | -10 | 10 | m/s |
    | 9-10 | left, right hip joint angle (thigh relative to axle; see below) | -hip_range | hip_range | rad |
    | 11-12 | left, right knee flexion | 0 | knee_max_flex | rad |
    | 13-16 | left, right hip rate; left, right knee rate | -100 | 100 | rad/s |
    | 17-18 | stance foot's toe and arch pin heights | 0 | travel | m |
    | 19-20 | swing foot's toe and arch pin heights | 0 | travel | m |
    | 21 | stance foot: +1 left, -1 right | -1 | 1 | - |
    | 22 | slope of the belt | -5 deg = -0.0873 | 15 deg = 0.2618 | rad |

    (The axle spins freely, so only the difference of the two hip angles is physical. The
    slope's bounds are the range of ``SimParams.slope_deg``, :data:`SLOPE_RANGE_DEG`.)

    ## Rewards

    The reward modes of :mod:`toe_env.envs.vocabulary`, with the same part names as the
    analytic env (``info`` holds every part; they add up to the reward):
    ``reward="steps"`` (default): ``reward_alive`` = 1 per completed step, and
    ``reward_fall`` = ``-fall_penalty`` (default 0) on the step that ends in a fall.
    ``reward="speed"``: those plus ``reward_speed = -speed_weight * |speed -
    target_speed|`` on a completed step (speed relative to the belt). (The analytic env's
    ``"gait_tracking"`` needs a target gait, which this walker has none of.)

    ## Starting State

    The tuned launch state (:data:`toe_env.bullet.tuned.TUNED_LAUNCH`): single support on
    the left foot, rotating rigidly about its contact, pins at the tuned heights, plus
    optional randomisation (``launch_noise``: each rate scaled by ``1 + U(-n, n)``, each
    angle shifted by ``U(-n, n) * 0.05`` rad). ``reset(options=...)`` sets things
    exactly: ``{"launch": LaunchState | dict, "slope": float [rad], "belt_speed": float,
    "pins": (toe, arch) [m] or None for retracted}``, each checked like the
    constructor's arguments (``ValueError`` naming the option). ``"slope"`` is in rad
    and within :data:`SLOPE_RANGE`, the same option and unit as the analytic env's.

    ## Episode End

    Terminated (a fall, or the walker leaving the belt; ``info["fall_reason"]`` is its
    code of :data:`toe_env.envs.vocabulary.FALL_CODES`): a link other than a sole or a pin
    touches the belt (``"body_contact"``), the hip drops below 0.6 leg lengths
    (``"hip_low"``), the axle rolls more than 0.7 rad (``"body_roll"``) or the legs' mean
    pitch passes 1.2 rad (``"body_pitch"``), the hip leaves the belt
    (``"off_belt_front"``, ``"off_belt_back"``, ``"off_belt_side"``), no heel strike
    within ``max_step_time`` (``"no_heel_strike"``), or the simulation gives NaN or
    infinite values (``"non_finite_state"``). The hip's place on the belt is checked before
    the fall thresholds, at every update of the belt-speed law (``control_period``, 10 ms),
    so an ``"off_belt_*"`` code names a walker that left the belt while upright (no
    threshold crossed at the checks before); the other codes end a walk on the belt.
    Truncated only by the registered ``max_episode_steps`` (300 for ``TreadmillWalker-v0``).

    ## Lifecycle

    As in the analytic env, ``step()`` before the first ``reset()`` raises
    ``RuntimeError("call reset() before step()")``, and after a fall ``RuntimeError("the
    walker has fallen (terminated=True): call reset()")``; after ``close()``, ``step``,
    ``reset`` and ``render`` raise ``RuntimeError`` ("the env is closed"). The env pickles
    (and deep-copies) through its constructor arguments (``gymnasium.utils.EzPickle``):
    the copy has its own PyBullet client and a new world. The PyBullet episode itself does
    not copy, so a copy made mid-episode refuses to ``step()`` (``RuntimeError`` asking
    for ``reset()``) instead of carrying on from a state it does not have.

    ## Info

    ``step_time`` [s], ``step_length`` [m] (between footprints, along the belt), ``speed``
    [m/s] (relative to the belt), ``toe_height``/``arch_height`` [m] now on the stance foot,
    ``contacts`` (tuple of the pin kinds that touched the belt this step, a subset of
    ``("toe", "arch")`` in that order, either foot: the analytic env's vocabulary),
    ``contact_pins`` (the same contacts by link, e.g. ``("left_toe_pin",)``, sorted),
    ``fall_reason`` (str or None),
    ``stance`` ("left"/"right"), ``belt_speed`` [m/s], ``scuffs``, ``time`` [s], ``slope``
    [rad], and the ``reward_<part>`` terms.

    ## Arguments

    Every argument is checked at construction (``ValueError`` or, for a wrong type,
    ``TypeError``, naming it), before a physics client exists.

    | argument | default | meaning |
    |---|---|---|
    | ``render_mode`` | None | "rgb_array" (tiny renderer, camera following the walker) or "human" (GUI) |
    | ``slope_deg`` | 5.5 | belt inclination [deg], in [-5, 15] |
    | ``belt_speed`` | None | fixed belt speed [m/s] in [-5, 5]; None: tuned start speed, then the belt law |
    | ``reward`` | "steps" | "steps" or "speed" |
    | ``target_speed``, ``speed_weight`` | 0.25, 1.0 | for ``reward="speed"`` [m/s], [1/(m/s)]; finite |
    | ``fall_penalty`` | 0.0 | subtracted at a fall (``reward_fall``); finite |
    | ``launch``, ``launch_pins`` | tuned | start state (``LaunchState`` or a dict of its fields); |
    | | | its pin heights (toe, arch) [m] within the travel, or None (retracted) |
    | ``walker_params``, ``treadmill_params``, ``sim_params`` | defaults | |
    | | | dataclasses of :mod:`toe_env.bullet.params` (or dicts of their fields) |
    | ``slope_range_deg`` | 0 | slope drawn from slope_deg + U(-r, r) [deg]; slope_deg +- r in [-5, 15] |
    | ``belt_speed_range`` | 0 | belt speed drawn from belt_speed + U(-r, r) [m/s]; within [-5, 5] |
    | ``mass_range`` | 0 | hip mass (with the added weights) scaled by 1 + U(-r, r); r in [0, 0.9] |
    | ``friction_range`` | 0 | sole friction scaled by 1 + U(-r, r); r in [0, 1] |
    | ``launch_noise`` | 0 | launch state randomisation (see Starting State), in [0, 1] |
    | ``max_step_time`` | 1.5 | a step longer than this is a fall [s], in (0, 60] |
    | ``width``, ``height`` | 320, 240 | rgb_array frame size [px], whole numbers in [1, 4096] |

    ## Version History

    * v0: initial version; reward parts, fall codes, ``slope``, ``slope_range`` and
      ``observation_structure`` shared with the analytic env. Its step limit was raised
      from 50 to 300 steps once the tuned pins walked most noisy launches past 50.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 4}
    observation_space: spaces.Box

    def __init__(self, render_mode: str | None = None, slope_deg: float = 5.5,
                 belt_speed: float | None = None, reward: str = "steps",
                 target_speed: float = 0.25, speed_weight: float = 1.0,
                 fall_penalty: float = 0.0,
                 launch: LaunchState | dict | None = None,
                 launch_pins: tuple[float, float] | None = TUNED_PINS,
                 walker_params: BulletWalkerParams | dict | None = None,
                 treadmill_params: TreadmillParams | dict | None = None,
                 sim_params: SimParams | dict | None = None,
                 slope_range_deg: float = 0.0, belt_speed_range: float = 0.0,
                 mass_range: float = 0.0, friction_range: float = 0.0, launch_noise: float = 0.0,
                 max_step_time: float = 1.5, width: int = 320, height: int = 240):
        EzPickle.__init__(
            self, render_mode=render_mode, slope_deg=slope_deg, belt_speed=belt_speed,
            reward=reward, target_speed=target_speed, speed_weight=speed_weight,
            fall_penalty=fall_penalty, launch=launch, launch_pins=launch_pins,
            walker_params=walker_params, treadmill_params=treadmill_params,
            sim_params=sim_params, slope_range_deg=slope_range_deg,
            belt_speed_range=belt_speed_range, mass_range=mass_range,
            friction_range=friction_range, launch_noise=launch_noise,
            max_step_time=max_step_time, width=width, height=height)
        # Every argument is checked here, before a physics client exists.
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None,"
                             f" got {render_mode!r}")
        if reward not in REWARD_MODES:
            raise ValueError(f"reward must be one of {REWARD_MODES}, got {reward!r}")
        lo_deg, hi_deg = SLOPE_RANGE_DEG
        self.slope_deg = _number("slope_deg", slope_deg, lo_deg, hi_deg, "deg")
        self.belt_speed = None if belt_speed is None else _number(
            "belt_speed", belt_speed, -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
        # (whatever the mode, as in the analytic env; +-inf are bounds, never values)
        self.target_speed = _number("target_speed", target_speed, -math.inf, math.inf, "m/s")
        self.speed_weight = _number("speed_weight", speed_weight, -math.inf, math.inf,
                                    "1/(m/s)")
        self.fall_penalty = _number("fall_penalty", fall_penalty, -math.inf, math.inf)
        self.reward_mode = reward
        self._reward = make_reward(reward, target_speed=self.target_speed,
                                   speed_weight=self.speed_weight,
                                   fall_penalty=self.fall_penalty)
        self.ranges = {
            "slope": _number("slope_range_deg", slope_range_deg, 0.0, hi_deg - lo_deg, "deg"),
            "belt": _number("belt_speed_range", belt_speed_range, 0.0, 2 * BELT_SPEED_LIMIT,
                            "m/s"),
            # up to 0.9: a mass scale near 1 - 1 = 0 would leave the hip massless
            "mass": _number("mass_range", mass_range, 0.0, 0.9),
            "friction": _number("friction_range", friction_range, 0.0, 1.0),
            "launch": _number("launch_noise", launch_noise, 0.0, 1.0)}
        _span_check("slope_deg +- slope_range_deg", self.slope_deg, self.ranges["slope"],
                    lo_deg, hi_deg, "deg")
        self.slope_range: tuple[float, float] = (
            math.radians(self.slope_deg - self.ranges["slope"]),
            math.radians(self.slope_deg + self.ranges["slope"]))
        """Slopes [rad] a reset draws from: ``slope_deg`` +- ``slope_range_deg`` (one slope,
        (s, s), by default: the slope is fixed), as the analytic env's ``slope_range``.
        The reset option ``"slope"`` may set any slope of :data:`SLOPE_RANGE`."""
        belt0 = TUNED_BELT_SPEED if self.belt_speed is None else self.belt_speed
        _span_check("belt_speed +- belt_speed_range", belt0, self.ranges["belt"],
                    -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
        self.max_step_time = _number("max_step_time", max_step_time, 0.0, MAX_STEP_TIME_LIMIT,
                                     "s", lo_open=True)
        self.width = _frame_size("width", width)
        self.height = _frame_size("height", height)
        self.launch = _dataclass_arg("launch", LaunchState, launch, TUNED_LAUNCH)
        # Each field moves with its own noise number, linearly: the two extremes cover all.
        for sign in (-1.0, 1.0):
            try:
                _noisy_launch(self.launch, np.full(9, sign * self.ranges["launch"]))
            except ParameterError as err:
                raise ValueError(f"launch_noise = {launch_noise!r} can take the launch state"
                                 f" outside its valid range: {err}") from None
        wp = _dataclass_arg("walker_params", BulletWalkerParams, walker_params,
                            BulletWalkerParams())
        tp = _dataclass_arg("treadmill_params", TreadmillParams, treadmill_params,
                            TreadmillParams())
        sp = _dataclass_arg("sim_params", SimParams, sim_params, SimParams())
        sp = dataclasses.replace(sp, slope_deg=self.slope_deg)
        self.launch_pins = _pins("launch_pins", launch_pins, (wp.toe_travel, wp.arch_travel))
        if render_mode == "human" and sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            # PyBullet's GUI ends the whole process when it cannot reach a display.
            raise RuntimeError("render_mode='human' opens the PyBullet GUI and needs a display"
                               " (DISPLAY is not set); use render_mode='rgb_array' instead")
        self.render_mode = render_mode

        self._walk = TreadmillWalk(wp, tp, sp, belt_mode="fixed" if belt_speed is not None else "match",
                                   gui=render_mode == "human", max_step_time=self.max_step_time)
        p = self._walk.params
        self._travel = np.array([p.toe_travel, p.arch_travel])
        high = np.array([math.pi] * 3 + [50.0] * 3 + [10.0] * 3 + [p.hip_range] * 2
                        + [p.knee_max_flex] * 2 + [100.0] * 4 + [p.toe_travel, p.arch_travel] * 2
                        + [1.0, math.radians(hi_deg)], dtype=np.float32)
        low = -high.copy()
        low[11:13] = 0.0
        low[17:21] = 0.0
        low[22] = math.radians(lo_deg)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_structure: dict[str, slice] = {
            name: slice(i, i + 1) for i, name in enumerate(OBS_NAMES)}
        """Which slice of the observation is which entry of :data:`OBS_NAMES` (units in
        :data:`OBS_UNITS`)."""
        self.frame_observer: Callable[[], None] | None = None
        """Called every :attr:`frame_every` physics steps inside :meth:`step` (e.g. to grab
        video frames within a walking step, see :func:`toe_env.bullet.cli.frame`); None:
        not called."""
        self.frame_every: int = 0
        """Physics steps between two calls of :attr:`frame_observer` (0: never)."""
        # Why step() cannot step now, or None while an episode runs.
        self._step_error: str | None = _NEED_RESET
        self._closed = False

    # ---- public state ------------------------------------------------------------------
    @property
    def walk(self) -> TreadmillWalk:
        """The simulated walk (its PyBullet world), for views and measurements; step the
        env, not this."""
        return self._walk

    @property
    def slope(self) -> float:
        """Slope of the belt [rad]: the current episode's (drawn at reset), or before the
        first reset the constructor's ``slope_deg``."""
        return math.radians(self._walk.sim.slope_deg)

    # ---- helpers --------------------------------------------------------------------
    def _obs(self) -> tuple[np.ndarray, bool]:
        """The observation, and whether the physics gave only finite values (a
        non-finite entry reads 0 and ends the episode as a fall)."""
        w = self._walk
        ang, rates = w.body_angles()
        _, _, lin, _ = w.hip_state()
        vrel = lin - np.array(w.treadmill.surface_velocity())
        q, qd = w.joint_states()
        pins = w.pin_heights()
        side = 1.0 if w.stance == "left" else -1.0
        obs = np.concatenate([ang, rates, vrel, q, qd, pins, [side, self.slope]])
        finite = bool(np.all(np.isfinite(obs)))
        if not finite:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        obs = np.clip(obs, self.observation_space.low, self.observation_space.high)
        return obs.astype(np.float32), finite

    def _info(self, res=None) -> dict[str, Any]:
        w = self._walk
        toe, arch = w.walker.pin_heights(w.stance)
        info = {
            "step_time": 0.0, "step_length": 0.0, "speed": 0.0,
            "toe_height": float(toe), "arch_height": float(arch),
            "contacts": (), "contact_pins": (), "fall_reason": None, "stance": w.stance,
            "belt_speed": float(w.treadmill.speed), "scuffs": 0, "time": float(w.time),
            "slope": self.slope,
        }
        if res is not None:
            info.update(step_time=float(res.step_time), step_length=float(res.step_length),
                        speed=float(res.speed), contacts=contact_kinds(res.contacts),
                        contact_pins=tuple(sorted(res.contacts)),
                        fall_reason=res.fall_reason, scuffs=int(res.scuffs))
        return info

    def _uniform(self, r: float) -> float:
        return float(self.np_random.uniform(-r, r)) if r > 0 else 0.0

    def _check_open(self, what: str) -> None:
        if self._closed:
            raise RuntimeError(f"{what}: {_CLOSED}")

    def _reset_options(self, options: dict) -> dict:
        """``reset``'s options checked: launch as a LaunchState, slope [rad],
        belt_speed [m/s], pins (toe, arch) [m] or None."""
        if not isinstance(options, dict):
            raise TypeError(f"reset options must be a dict, got {type(options).__name__}"
                            f" {options!r}")
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            hint = (" (the slope option is 'slope' in rad, as in the analytic env)"
                    if "slope_deg" in unknown else "")
            raise ValueError(f"unknown reset options {unknown}; known: "
                             f"{', '.join(RESET_OPTIONS)}{hint}")
        out = {}
        if "launch" in options:
            if options["launch"] is None:
                raise TypeError("options['launch'] must be a LaunchState or a dict of its fields,"
                                " got None (leave the key out for the env's launch)")
            out["launch"] = _dataclass_arg("options['launch']", LaunchState, options["launch"],
                                           None)
        if "slope" in options:
            out["slope_deg"] = math.degrees(_number("options['slope']", options["slope"],
                                                    *SLOPE_RANGE, "rad"))
        if "belt_speed" in options:
            out["belt_speed"] = _number("options['belt_speed']", options["belt_speed"],
                                        -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
        if "pins" in options:
            out["pins"] = _pins("options['pins']", options["pins"], tuple(self._travel))
        return out

    def _action_heights(self, action) -> np.ndarray:
        """The action checked, clipped to [-1, 1] and rescaled to pin heights [m]."""
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (toe pin, arch pin), got shape"
                             f" {a.shape}")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action must be finite real numbers (a float or int array), got"
                             f" dtype {a.dtype}: {a.tolist()}")
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite real numbers, got {a.tolist()}")
        return (np.clip(a, -1.0, 1.0) + 1.0) / 2.0 * self._travel

    # ---- Gymnasium API ---------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._check_open("reset()")
        super().reset(seed=seed)
        opts = self._reset_options(options) if options else {}
        w = self._walk
        # Draw every random number first, in a fixed order, from the env's own generator.
        d_slope = self._uniform(self.ranges["slope"])
        d_belt = self._uniform(self.ranges["belt"])
        k_mass = 1.0 + self._uniform(self.ranges["mass"])
        k_fric = 1.0 + self._uniform(self.ranges["friction"])
        n = self.ranges["launch"]
        noise = self.np_random.uniform(-1.0, 1.0, size=9) * n if n > 0 else np.zeros(9)
        slope = opts.get("slope_deg", self.slope_deg + d_slope)
        launch = opts.get("launch")
        if launch is None:
            launch = _noisy_launch(self.launch, noise)
        belt = self.belt_speed if self.belt_speed is not None else TUNED_BELT_SPEED
        belt = opts.get("belt_speed", belt + d_belt)
        pins = opts.get("pins", self.launch_pins)
        w.rebuild()
        w.sim.set_slope(slope)
        if k_mass != 1.0:
            w.walker.set_masses(k_mass)
        if k_fric != 1.0:
            w.walker.set_friction(k_fric)
        w.reset(launch, belt_speed=belt, stance_pins=pins, swing_pins=pins)
        self._step_error = None
        if self.render_mode == "human":
            self.render()
        return self._obs()[0], self._info()

    def step(self, action):
        self._check_open("step()")
        if self._step_error is not None:
            raise RuntimeError(self._step_error)
        heights = self._action_heights(action)
        w = self._walk
        w.command_swing_pins(float(heights[0]), float(heights[1]))
        res = w.step(self.frame_observer, self.frame_every)
        obs, finite = self._obs()
        info = self._info(res)
        terminated = res.event == "fall"
        if not finite and not terminated:
            terminated = True
            info["fall_reason"] = "non_finite_state"
        parts = self._reward.parts(StepRecord(fell=terminated, speed=info["speed"]))
        reward = float(sum(parts.values()))
        info.update(parts)
        if terminated:
            self._step_error = _FALLEN
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self):
        self._check_open("render()")
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'"
                            " or 'human' to the constructor")
            return None
        w = self._walk
        pos = w.hip_state()[0]
        target = [float(pos[0]), float(pos[1]), 0.12]
        if self.render_mode == "human":
            w.sim.client.resetDebugVisualizerCamera(0.9, 50.0, -20.0, target)
            return None
        return w.sim.render(target, self.width, self.height)

    def height_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Physical ranges [m] the action maps to: the toe and arch pins' travel."""
        return (0.0, float(self._travel[0])), (0.0, float(self._travel[1]))

    def close(self):
        if not self._closed:
            self._walk.close()
            self._closed = True

    # ---- pickling and copying: through the constructor's arguments (EzPickle) -----------
    def __getstate__(self):
        state = EzPickle.__getstate__(self)
        # The PyBullet world does not copy; a copy made mid-episode says so at its step().
        state["mid_episode"] = self._step_error is None and not self._closed
        return state

    def __setstate__(self, state):
        EzPickle.__setstate__(self, state)
        if state.get("mid_episode"):
            self._step_error = _COPIED
