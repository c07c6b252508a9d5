"""Walks from many launches: the measure of how robust a passive walk is.

:func:`walk_trials` walks one :class:`~toe_env.bullet.walk.TreadmillWalk` from each of a
list of launch states with fixed pin heights (the same on both feet, every step, as set by
hand in the seed paper) and reports, per launch, the heel strikes made and how the walk
ended: the fall code of :attr:`BulletStepResult.fall_reason`, or ``"step_limit"``, and
the walker's heading at the end (a passive walker has no yaw restoring moment, so its
heading drifts; this keeps the drift visible).
The world is rebuilt before every launch, so a launch's walk does not depend on the ones
before it. No Gymnasium here.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchState

STEP_LIMIT = "step_limit"


@dataclass(frozen=True)
class WalkOutcome:
    steps: int
    """Heel strikes before the end."""
    end: str
    """Fall code, or ``"step_limit"``."""
    time: float
    """Simulated time of the walk [s]."""
    final_yaw_deg: float | None = None
    """Heading of the hip axle at the end [deg] (0 = straight down the belt, + turned to
    the walker's left); None if the physics gave no finite value."""

    def as_dict(self) -> dict:
        yaw = None if self.final_yaw_deg is None else round(self.final_yaw_deg, 2)
        return {"steps": self.steps, "end": self.end, "final_yaw_deg": yaw}


def walk_once(walk: TreadmillWalk, launch: LaunchState, pins: tuple[float, float] | None,
              max_steps: int, belt_speed: float) -> WalkOutcome:
    """Walk from ``launch`` until a fall or ``max_steps`` heel strikes; ``pins`` (toe,
    arch) heights [m] on both feet, ``None`` for retracted."""
    walk.rebuild()
    walk.reset(launch, belt_speed=belt_speed, stance_pins=pins, swing_pins=pins)
    results = walk.walk(max_steps)
    steps = sum(r.event == "heel_strike" for r in results)
    end = results[-1].fall_reason if results and results[-1].event == "fall" else STEP_LIMIT
    yaw = math.degrees(float(walk.body_angles()[0][2]))
    return WalkOutcome(steps, str(end), walk.time, yaw if math.isfinite(yaw) else None)


def walk_trials(walk: TreadmillWalk, launches: list[LaunchState], pins: tuple[float, float] | None,
                max_steps: int, belt_speed: float) -> list[WalkOutcome]:
    """:func:`walk_once` from each launch in turn."""
    return [walk_once(walk, ls, pins, max_steps, belt_speed) for ls in launches]


def summary(outcomes: list[WalkOutcome]) -> dict:
    """``{"walks": [{"steps", "end", "final_yaw_deg"}, ...], "median_steps": M}`` (M = 0
    for no walks)."""
    return {"walks": [o.as_dict() for o in outcomes],
            "median_steps": statistics.median([o.steps for o in outcomes]) if outcomes else 0}
