"""The treadmill env's plant: one :class:`toe_env.bullet.walk.TreadmillWalk` (its own
PyBullet client) and what an episode draws for it (slope, belt speed, masses, friction,
launch).

:class:`TreadmillPlant` knows no Gymnasium space. The meanings of its settings are
:class:`~toe_env.envs.treadmill_walker.TreadmillWalkerEnv`'s ("Starting State",
"Episode End", "Lifecycle").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from toe_env.bullet.disturbance import push_hip
from toe_env.bullet.tuned import TUNED_BELT_SPEED
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchState

from .base import PlantStep
from .treadmill_config import (
    BELT_SPEED_LIMIT,
    SLOPE_RANGE,
    TreadmillConfig,
    dataclass_arg,
    noisy_launch,
    number,
    pin_heights_arg,
)
from .vocabulary import WALKING

#: ``reset(options=...)`` keys; ``"slope"`` is in rad, as in the analytic env (the
#: constructor's ``slope_deg`` stays in degrees, the unit of ``SimParams.slope_deg``).
RESET_OPTIONS = ("launch", "slope", "belt_speed", "pins")
#: The pin kinds ``info["contacts"]`` names, the analytic env's vocabulary (the walker's
#: links are ``<side>_toe_pin`` and ``<side>_arch_pin``; ``info["contact_pins"]`` keeps those).
CONTACT_KINDS: tuple[str, ...] = ("toe", "arch")

# What step() says when it cannot step (see TreadmillPlant.step_error).
_NEED_RESET = "call reset() before step()"
_FALLEN = "the walker has fallen (terminated=True): call reset()"
_CLOSED = "the env is closed: make a new one (gymnasium.make) to go on"


def contact_kinds(pins) -> tuple[str, ...]:
    """The kinds of :data:`CONTACT_KINDS` among the pin links ``pins`` (e.g.
    ``("right_toe_pin", "left_toe_pin")`` -> ``("toe",)``), in that order."""
    touched = {name.rsplit("_", 2)[-2] for name in pins}
    return tuple(k for k in CONTACT_KINDS if k in touched)


def touch_angles(first_touch) -> dict[str, tuple[float, float]]:
    """``info["touch_angles"]``: per pin kind of :data:`CONTACT_KINDS` that touched in the
    step, the body's (roll, pitch) [rad] at the kind's first touch (either foot), from a
    step result's ``first_touch``."""
    out: dict[str, tuple[float, float]] = {}
    for pin, roll, pitch in first_touch:
        out.setdefault(pin.rsplit("_", 2)[-2], (float(roll), float(pitch)))
    return out


class TreadmillPlant:
    """The PyBullet walker of one env and its episode (module docstring).

    Public members: the settings ``config``, ``slope_deg`` [deg], ``belt_speed`` [m/s] or
    None, ``ranges`` (the randomisation's half-widths by name), ``slope_range`` [rad],
    ``launch``, ``launch_pins`` [m], ``max_step_time`` [s]; ``walk`` (the simulated walk,
    for views and measurements: step the env, not this), ``slope`` [rad] the episode's;
    ``travel`` (toe, arch) [m] the pins' travel; ``lateral_push_std`` [m/s] the sideways
    hip pushes' standard deviation (0: none); ``frame_observer`` and ``frame_every``;
    ``decision``, the decision point (always the heel strike).
    """

    #: The decision point (as :attr:`AnalyticPlant.decision
    #: <toe_env.envs.analytic_plant.AnalyticPlant.decision>`): the action is taken at each
    #: heel strike, for the foot that has just lifted; the treadmill has no other.
    decision: str = "strike"

    def __init__(self, config: TreadmillConfig):
        c = self.config = config
        self._warned_headless = False
        self.slope_deg, self.belt_speed, self.ranges = c.slope_deg, c.belt_speed, c.ranges
        self.slope_range: tuple[float, float] = c.slope_range
        """Slopes [rad] a reset draws from: ``slope_deg`` +- ``slope_range_deg`` (one slope,
        (s, s), by default: the slope is fixed), as the analytic env's ``slope_range``.
        The reset option ``"slope"`` may set any slope of :data:`SLOPE_RANGE`."""
        self.launch, self.launch_pins = c.launch, c.launch_pins
        self.max_step_time = c.max_step_time
        self.lateral_push_std = c.lateral_push_std
        self.walk = TreadmillWalk(c.walker_params, c.treadmill_params, c.sim_params,
                                  belt_mode="fixed" if c.belt_speed is not None else "match",
                                  gui=c.gui, max_step_time=c.max_step_time)
        p = self.walk.params
        self.travel: tuple[float, float] = (p.toe_travel, p.arch_travel)
        self.frame_observer: Callable[[], None] | None = None
        """Called every :attr:`frame_every` physics steps inside ``step`` (e.g. to grab
        video frames within a walking step, see :func:`toe_env.bullet.cli.frame`); None:
        not called."""
        self.frame_every: int = 0
        """Physics steps between two calls of :attr:`frame_observer` (0: never)."""
        # Why step() cannot step now, or None while an episode runs.
        self._error: str | None = _NEED_RESET
        self.closed = False

    @property
    def slope(self) -> float:
        """Slope of the belt [rad]: the current episode's (drawn at reset), or before the
        first reset the constructor's ``slope_deg``."""
        return math.radians(self.walk.sim.slope_deg)

    # ---- lifecycle -------------------------------------------------------------------
    @property
    def step_error(self) -> str | None:
        """Why ``step`` cannot run now (closed, no episode, a fall), None while an
        episode runs."""
        return f"step(): {_CLOSED}" if self.closed else self._error

    def check_open(self, what: str) -> None:
        if self.closed:
            raise RuntimeError(f"{what}: {_CLOSED}")

    def end_episode(self) -> None:
        self._error = _FALLEN

    def close(self) -> None:
        if not self.closed:
            self.walk.close()
            self.closed = True

    # ---- episodes --------------------------------------------------------------------
    def _uniform(self, rng: np.random.Generator, r: float) -> float:
        return float(rng.uniform(-r, r)) if r > 0 else 0.0

    def reset(self, rng: np.random.Generator, options: dict | None) -> dict[str, Any]:
        """Draw an episode from ``rng`` (every number first, in a fixed order; ``options``
        replace the draws) and launch the walker; returns the reset's ``info``."""
        opts = self._reset_options(options) if options else {}
        w = self.walk
        d_slope = self._uniform(rng, self.ranges["slope"])
        d_belt = self._uniform(rng, self.ranges["belt"])
        k_mass = 1.0 + self._uniform(rng, self.ranges["mass"])
        k_fric = 1.0 + self._uniform(rng, self.ranges["friction"])
        n = self.ranges["launch"]
        noise = rng.uniform(-1.0, 1.0, size=9) * n if n > 0 else np.zeros(9)
        slope = opts.get("slope_deg", self.slope_deg + d_slope)
        launch = opts.get("launch")
        if launch is None:
            launch = noisy_launch(self.launch, noise)
        belt = self.belt_speed if self.belt_speed is not None else TUNED_BELT_SPEED
        belt = opts.get("belt_speed", belt + d_belt)
        pins = opts.get("pins", self.launch_pins)
        push = self._draw_push(rng)
        w.rebuild()
        w.sim.set_slope(slope)
        if k_mass != 1.0:
            w.walker.set_masses(k_mass)
        if k_fric != 1.0:
            w.walker.set_friction(k_fric)
        w.reset(launch, belt_speed=belt, stance_pins=pins, swing_pins=pins)
        self._push(push)
        self._error = None
        return self._info(push=push)

    # ---- disturbances ----------------------------------------------------------------
    def _draw_push(self, rng: np.random.Generator) -> float:
        """The next sideways hip push [m/s], N(0, ``lateral_push_std``^2); 0 without
        drawing when the std is 0 (so an env without pushes draws what it always drew)."""
        return self.lateral_push_std * float(rng.standard_normal()) if self.lateral_push_std else 0.0

    def _push(self, dvy: float) -> None:
        """Add ``dvy`` [m/s] to the hip's velocity along y (to the walker's left): after
        the launch and after each heel strike, so the stance just begun meets it with the
        pins set before and the observation shows it."""
        if dvy:
            push_hip(self.walk, dvy=dvy)

    def _reset_options(self, options: dict) -> dict:
        """``reset``'s options checked: launch as a LaunchState, slope [rad],
        belt_speed [m/s], pins (toe, arch) [m] or None (``options`` is a dict: the env's
        ``reset`` refuses anything else, :func:`toe_env.envs.base.reset_options`)."""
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
            out["launch"] = dataclass_arg("options['launch']", LaunchState, options["launch"],
                                          None)
        if "slope" in options:
            out["slope_deg"] = math.degrees(number("options['slope']", options["slope"],
                                                   *SLOPE_RANGE, "rad"))
        if "belt_speed" in options:
            out["belt_speed"] = number("options['belt_speed']", options["belt_speed"],
                                       -BELT_SPEED_LIMIT, BELT_SPEED_LIMIT, "m/s")
        if "pins" in options:
            out["pins"] = pin_heights_arg("options['pins']", options["pins"], self.travel)
        return out

    def step(self, heights: np.ndarray, rng: np.random.Generator) -> PlantStep:
        """Command the swing foot's pins to ``heights`` (toe, arch) [m] and walk to the
        next heel strike or fall."""
        w = self.walk
        w.command_swing_pins(float(heights[0]), float(heights[1]))
        res = w.step(self.frame_observer, self.frame_every)
        fell = res.event == "fall"
        push = 0.0 if fell else self._draw_push(rng)
        self._push(push)
        info = self._info(res, push)
        return PlantStep(fell=fell, completed=not fell, speed=info["speed"], info=info)

    def _info(self, res=None, push: float = 0.0) -> dict[str, Any]:
        w = self.walk
        toe, arch = w.walker.pin_heights(w.stance)
        info = {
            "step_time": 0.0, "step_length": 0.0, "speed": 0.0,
            "toe_height": float(toe), "arch_height": float(arch),
            "contacts": (), "contact_pins": (), "fall_reason": WALKING, "stance": w.stance,
            "belt_speed": float(w.treadmill.speed), "scuffs": 0, "time": float(w.time),
            "slope": self.slope, "lateral_push": float(push), "touch_angles": {},
        }
        if res is not None:
            info.update(step_time=float(res.step_time), step_length=float(res.step_length),
                        speed=float(res.speed), contacts=contact_kinds(res.contacts),
                        contact_pins=tuple(sorted(res.contacts)),
                        fall_reason=res.fall_reason or WALKING, scuffs=int(res.scuffs),
                        touch_angles=touch_angles(res.first_touch))
        return info

    # ---- drawing ---------------------------------------------------------------------
    def render(self, mode: str, width: int, height: int) -> np.ndarray | None:
        """``"human"``: move the GUI's camera onto the walker (without a display: nothing,
        with one warning); ``"rgb_array"``: a frame of the camera following the walker."""
        w = self.walk
        pos = w.hip_state()[0]
        target = [float(pos[0]), float(pos[1]), 0.12]
        if mode == "human":
            if self.config.gui:
                w.sim.client.resetDebugVisualizerCamera(0.9, 50.0, -20.0, target)
            elif not self._warned_headless:
                self._warned_headless = True
                warnings.warn("render_mode='human' without a display (DISPLAY is not set): "
                              "the walk runs headless and render() shows nothing; use "
                              "render_mode='rgb_array' for frames", stacklevel=3)
            return None
        return w.sim.render(target, width, height)
