"""The treadmill env's settings, checked in one place.

:func:`make_config` turns :class:`~toe_env.envs.treadmill_walker.TreadmillWalkerEnv`'s
constructor arguments into one frozen :class:`TreadmillConfig`, or raises naming the
argument, before a physics client exists. The rules that tie options together are here:
``slope_deg +- slope_range_deg`` and ``belt_speed +- belt_speed_range`` must stay within
the simulation's ranges, ``launch_noise`` must keep the launch state valid at both
extremes, ``launch_pins`` must fit the walker's pin travel, ``sim_params.slope_deg`` is
replaced by ``slope_deg``, and ``render_mode="human"`` opens the GUI only where there is
a display (without one the walk runs headless).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from toe_env.bullet.params import BulletWalkerParams, SimParams, TreadmillParams
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walker import LaunchState
from toe_env.errors import ParameterError

from .vocabulary import ACTION_MODES, MAX_FRAME_SIZE, RewardMode, make_reward

RENDER_MODES = ("human", "rgb_array")

#: Belt slopes the simulation accepts [deg]: the range of ``SimParams.slope_deg``.
SLOPE_RANGE_DEG: tuple[float, float] = next(
    f.metadata["range"] for f in dataclasses.fields(SimParams) if f.name == "slope_deg")
#: Belt speeds the treadmill accepts [m/s], either way (``Treadmill.set_speed``).
BELT_SPEED_LIMIT = 5.0
#: Longest ``max_step_time`` [s].
MAX_STEP_TIME_LIMIT = 60.0
#: Belt slopes the simulation accepts [rad] (the reset option ``"slope"``).
SLOPE_RANGE: tuple[float, float] = (math.radians(SLOPE_RANGE_DEG[0]),
                                    math.radians(SLOPE_RANGE_DEG[1]))
#: Largest ``lateral_push_std`` [m/s] (a few times the walker's own sideways speeds).
LATERAL_PUSH_LIMIT = 1.0
#: The nominal pin heights (toe, arch) [m] of a relative action (``action_mode="relative"``,
#: action 0): the hand-tuned pins of :data:`toe_env.bullet.tuned.TUNED_PINS`.
NOMINAL_PINS: tuple[float, float] = TUNED_PINS
#: Default ``relative_range`` [m]: the pins' whole travel (20 mm), so that every height
#: stays reachable (-1 is flush, +1 retracted, as in the absolute form) while action 0 is
#: the tuned pins instead of mid-travel.
DEFAULT_RELATIVE_RANGE = 0.02
#: Reward modes of :mod:`toe_env.envs.vocabulary` this env offers (``"gait_tracking"``
#: needs a target gait, which the PyBullet walker has none of).
REWARD_MODES = ("steps", "speed")

def number(name: str, value: Any, lo: float, hi: float, unit: str = "",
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


def _frame_size(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) \
            or not 1 <= int(value) <= MAX_FRAME_SIZE:
        raise ValueError(f"{name} = {value!r} must be a whole number of pixels in"
                         f" [1, {MAX_FRAME_SIZE}]")
    return int(value)


def dataclass_arg(name: str, cls: type, value: Any, default: Any):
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


def pin_heights_arg(name: str, value: Any, travel: tuple[float, float]) -> tuple[float, float] | None:
    """(toe, arch) pin heights [m] within their travel, or None (both retracted)."""
    if value is None:
        return None
    if isinstance(value, (str, bytes, dict)) or np.ndim(value) != 1 or len(value) != 2:
        raise ValueError(f"{name} must be (toe, arch) heights [m] or None (retracted), got"
                         f" {value!r}")
    return (number(f"{name}[0] (toe)", value[0], 0.0, travel[0], "m"),
            number(f"{name}[1] (arch)", value[1], 0.0, travel[1], "m"))


def _span_check(name: str, centre: float, spread: float, lo: float, hi: float,
                unit: str) -> None:
    """Raise naming ``name`` unless centre +- spread lies within [lo, hi]."""
    if centre - spread < lo or centre + spread > hi:
        raise ValueError(f"{name}: {centre:g} +- {spread:g} {unit} reaches outside the"
                         f" valid range [{lo:g}, {hi:g}] {unit}")


def noisy_launch(base: LaunchState, noise: np.ndarray) -> LaunchState:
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


@dataclass(frozen=True)
class TreadmillConfig:
    """The treadmill env's checked settings (:func:`make_config`; the arguments' meaning is
    in :class:`~toe_env.envs.treadmill_walker.TreadmillWalkerEnv`'s docs). Derived:
    ``reward_fn`` the reward mode's object; ``ranges`` the randomisation's half-widths by
    name (``"slope"`` [deg], ``"belt"`` [m/s], ``"mass"``, ``"friction"``, ``"launch"``);
    ``slope_range`` [rad] the slopes a reset draws from; ``lateral_push_std`` [m/s] the
    sideways hip pushes' standard deviation; ``action_mode`` and ``relative_range`` [m] the
    action's form; ``sim_params`` with ``slope_deg``;
    ``gui`` whether the PyBullet GUI opens (``render_mode="human"`` with a display: without
    one the walk runs headless and ``render()`` shows nothing, with one warning)."""

    render_mode: str | None
    slope_deg: float
    belt_speed: float | None
    reward: str
    reward_fn: RewardMode
    target_speed: float
    speed_weight: float
    fall_penalty: float
    ranges: dict[str, float]
    slope_range: tuple[float, float]
    max_step_time: float
    width: int
    height: int
    launch: LaunchState
    walker_params: BulletWalkerParams
    treadmill_params: TreadmillParams
    sim_params: SimParams
    launch_pins: tuple[float, float] | None
    lateral_push_std: float = 0.0
    action_mode: str = "absolute"
    relative_range: float = DEFAULT_RELATIVE_RANGE
    gui: bool = False


def make_config(*, render_mode: str | None, slope_deg: float, belt_speed: float | None,
                reward: str, target_speed: float, speed_weight: float, fall_penalty: float,
                launch, launch_pins, walker_params, treadmill_params, sim_params,
                slope_range_deg: float, belt_speed_range: float, mass_range: float,
                friction_range: float, launch_noise: float, lateral_push_std: float,
                action_mode: str, relative_range: float, max_step_time: float, width: int,
                height: int) -> TreadmillConfig:
    """The checked :class:`TreadmillConfig` of the env's constructor arguments (module
    docstring); ``ValueError``, ``TypeError`` or (no display) ``RuntimeError`` naming the
    argument."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {list(RENDER_MODES)} or None,"
                         f" got {render_mode!r}")
    if reward not in REWARD_MODES:
        raise ValueError(f"reward must be one of {REWARD_MODES}, got {reward!r}")
    if action_mode not in ACTION_MODES:
        raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
    lo_deg, hi_deg = SLOPE_RANGE_DEG
    slope = number("slope_deg", slope_deg, lo_deg, hi_deg, "deg")
    belt = None if belt_speed is None else number(
        "belt_speed", belt_speed, -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
    # (whatever the mode, as in the analytic env; +-inf are bounds, never values)
    target = number("target_speed", target_speed, -math.inf, math.inf, "m/s")
    weight = number("speed_weight", speed_weight, -math.inf, math.inf, "1/(m/s)")
    penalty = number("fall_penalty", fall_penalty, -math.inf, math.inf)
    reward_fn = make_reward(reward, target_speed=target, speed_weight=weight,
                            fall_penalty=penalty)
    ranges = {
        "slope": number("slope_range_deg", slope_range_deg, 0.0, hi_deg - lo_deg, "deg"),
        "belt": number("belt_speed_range", belt_speed_range, 0.0, 2 * BELT_SPEED_LIMIT, "m/s"),
        # up to 0.9: a mass scale near 1 - 1 = 0 would leave the hip massless
        "mass": number("mass_range", mass_range, 0.0, 0.9),
        "friction": number("friction_range", friction_range, 0.0, 1.0),
        "launch": number("launch_noise", launch_noise, 0.0, 1.0)}
    _span_check("slope_deg +- slope_range_deg", slope, ranges["slope"], lo_deg, hi_deg, "deg")
    slope_range = (math.radians(slope - ranges["slope"]), math.radians(slope + ranges["slope"]))
    belt0 = TUNED_BELT_SPEED if belt is None else belt
    _span_check("belt_speed +- belt_speed_range", belt0, ranges["belt"],
                -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
    rel_range = number("relative_range", relative_range, 0.0, 1.0, "m", lo_open=True)
    push_std = number("lateral_push_std", lateral_push_std, 0.0, LATERAL_PUSH_LIMIT, "m/s")
    step_time = number("max_step_time", max_step_time, 0.0, MAX_STEP_TIME_LIMIT, "s",
                       lo_open=True)
    frame = (_frame_size("width", width), _frame_size("height", height))
    start = dataclass_arg("launch", LaunchState, launch, TUNED_LAUNCH)
    # Each field moves with its own noise number, linearly: the two extremes cover all.
    for sign in (-1.0, 1.0):
        try:
            noisy_launch(start, np.full(9, sign * ranges["launch"]))
        except ParameterError as err:
            raise ValueError(f"launch_noise = {launch_noise!r} can take the launch state"
                             f" outside its valid range: {err}") from None
    wp = dataclass_arg("walker_params", BulletWalkerParams, walker_params, BulletWalkerParams())
    tp = dataclass_arg("treadmill_params", TreadmillParams, treadmill_params, TreadmillParams())
    sp = dataclass_arg("sim_params", SimParams, sim_params, SimParams())
    sp = dataclasses.replace(sp, slope_deg=slope)
    pins = pin_heights_arg("launch_pins", launch_pins, (wp.toe_travel, wp.arch_travel))
    # PyBullet's GUI ends the whole process when it cannot reach a display: without one the
    # human mode runs headless (so checkers and scripts that make every render mode work on
    # a server) and its render() says once that it shows nothing.
    gui = render_mode == "human" and not (sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")))
    return TreadmillConfig(
        render_mode=render_mode, slope_deg=slope, belt_speed=belt, reward=reward,
        reward_fn=reward_fn, target_speed=target, speed_weight=weight, fall_penalty=penalty,
        ranges=ranges, slope_range=slope_range, max_step_time=step_time, width=frame[0],
        height=frame[1], launch=start, walker_params=wp, treadmill_params=tp, sim_params=sp,
        launch_pins=pins, lateral_push_std=push_std, action_mode=action_mode,
        relative_range=rel_range, gui=gui)
