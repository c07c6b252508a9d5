"""The words both envs share: reward modes, reward part names and fall codes.

:class:`~toe_env.envs.toe_walker.ToeWalkerEnv` (analytic walker) and
:class:`~toe_env.envs.treadmill_walker.TreadmillWalkerEnv` (PyBullet walker) both end an
env step at a heel strike or a fall. Each fills one :class:`StepRecord` for it and hands
it to its reward mode, one small object per mode (:data:`REWARDS`), whose
``parts(step)`` are the reward's parts by name; the env returns their sum as the reward
and every part in ``info``. A new mode is one new class registered in :data:`REWARDS`.

Part names (the same in both envs; ``info[name]``, unitless reward):

| part              | value                                                        |
|-------------------|--------------------------------------------------------------|
| `reward_alive`    | 1 for a completed step (one that ended in a heel strike), else 0 |
| `reward_fall`     | ``-fall_penalty`` on the step that ends in a fall, else 0     |
| `reward_speed`    | ``-speed_weight * |speed - target_speed|`` (mode ``"speed"``)  |
| `reward_tracking` | ``-tracking_weight * tracking_error`` (mode ``"gait_tracking"``) |

The speed and tracking parts are 0 on a step that did not complete, and the tracking part
is 0 when the env has no target gait (``tracking_error`` None).

Fall codes (``info["fall_reason"]``; :data:`WALKING`, the empty string, on a step that
did not end in a fall, so the entry is a string at every reset and step) are the
snake_case strings of :data:`FALL_CODES`; :data:`FALL_DESCRIPTIONS` says what each means
and which env uses it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass
from typing import ClassVar, Protocol

#: Largest ``rgb_array`` frame side [px] of either env (``width``, ``height``): a frame of
#: 4096 x 4096 RGB pixels is 48 MiB.
MAX_FRAME_SIZE = 4096
#: The action's forms, both envs: ``"absolute"`` maps [-1, 1] onto each pin's whole range;
#: ``"relative"`` is a step from the nominal heights (action 0), ``relative_range`` [m]
#: per unit, clipped to the pin's range.
ACTION_MODES = ("absolute", "relative")

#: Fall code -> what it means (and the env that reports it).
FALL_DESCRIPTIONS: dict[str, str] = {
    "hip_low": "the hip dropped below its limit (analytic: half the leg length; "
               "treadmill: hip_min leg lengths above the belt)",
    "theta_limit": "analytic: the stance angle left (-pi/2, pi/2)",
    "alpha_limit": "analytic: the stance leg's roll left its limit",
    "no_heel_strike": "no heel strike within the step's time limit",
    "integration_failure": "analytic: the integrator failed (step size underflow)",
    "non_finite_state": "the state became NaN or infinite (treadmill: the simulation "
                        "diverged)",
    "body_roll": "treadmill: the body rolled beyond max_roll",
    "body_pitch": "treadmill: the body pitched beyond max_pitch",
    "body_contact": "treadmill: a link other than a sole or a pin touched the belt",
    "off_belt_front": "treadmill: the hip left the belt at the front",
    "off_belt_back": "treadmill: the hip left the belt at the back",
    "off_belt_side": "treadmill: the hip left the belt at the side",
}

#: The fall codes both envs report in ``info["fall_reason"]``.
FALL_CODES: tuple[str, ...] = tuple(FALL_DESCRIPTIONS)
#: ``info["fall_reason"]`` at a reset and on a step that did not end in a fall (falsy,
#: as no fall code is).
WALKING = ""


@dataclass(frozen=True)
class StepRecord:
    """What a reward mode needs to know of one env step.

    Attributes:
        fell: the step ends the episode in a fall (``terminated``).
        speed: the step's mean walking speed [m/s] (analytic: down-slope; treadmill:
            relative to the belt); 0 when the step did not complete.
        tracking_error: the (non-negative) distance to the target gait that
            ``"gait_tracking"`` penalises, None when the env has no target (analytic: the
            squared distance of the post-strike state to the gait's, angles in rad, rates
            in the time unit sqrt(l/g)).
        completed: the step ended in a heel strike; default ``not fell``. (Both can hold:
            the analytic env with mid-stance decisions ends an env step at a heel strike
            that falls before the next decision point.)
    """

    fell: bool
    speed: float = 0.0
    tracking_error: float | None = None
    completed: bool | None = None

    def __post_init__(self):
        if self.completed is None:
            object.__setattr__(self, "completed", not self.fell)


class RewardMode(Protocol):
    """A reward mode: the parts of one step's reward by name (they add up to it)."""

    name: ClassVar[str]
    part_names: ClassVar[tuple[str, ...]]

    def parts(self, step: StepRecord) -> dict[str, float]:
        ...


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _check_finite(mode: object, *names: str) -> None:
    for name in names:
        object.__setattr__(mode, name, _finite(name, getattr(mode, name)))


@dataclass(frozen=True)
class StepsReward:
    """``"steps"``: 1 per completed step (``reward_alive``), ``-fall_penalty`` at the fall
    (``reward_fall``)."""

    name: ClassVar[str] = "steps"
    part_names: ClassVar[tuple[str, ...]] = ("reward_alive", "reward_fall")
    fall_penalty: float = 0.0

    def __post_init__(self):
        _check_finite(self, "fall_penalty")

    def parts(self, step: StepRecord) -> dict[str, float]:
        # (0.0 - 0.0 is +0.0; a bare -0.0 would print as a negative reward)
        return {"reward_alive": 1.0 if step.completed else 0.0,
                "reward_fall": 0.0 - self.fall_penalty if step.fell else 0.0}


@dataclass(frozen=True)
class SpeedReward(StepsReward):
    """``"speed"``: the ``"steps"`` parts plus ``reward_speed`` = ``-speed_weight *
    |speed - target_speed|`` for a completed step (``target_speed`` [m/s],
    ``speed_weight`` [1/(m/s)])."""

    name: ClassVar[str] = "speed"
    part_names: ClassVar[tuple[str, ...]] = StepsReward.part_names + ("reward_speed",)
    target_speed: float = 0.4
    speed_weight: float = 1.0

    def __post_init__(self):
        _check_finite(self, "fall_penalty", "target_speed", "speed_weight")

    def parts(self, step: StepRecord) -> dict[str, float]:
        out = StepsReward.parts(self, step)
        out["reward_speed"] = (-self.speed_weight * abs(step.speed - self.target_speed)
                               if step.completed else 0.0)
        return out


@dataclass(frozen=True)
class GaitTrackingReward(StepsReward):
    """``"gait_tracking"``: the ``"steps"`` parts plus ``reward_tracking`` =
    ``-tracking_weight * tracking_error`` for a completed step with a target gait (0
    without one)."""

    name: ClassVar[str] = "gait_tracking"
    part_names: ClassVar[tuple[str, ...]] = StepsReward.part_names + ("reward_tracking",)
    tracking_weight: float = 1.0

    def __post_init__(self):
        _check_finite(self, "fall_penalty", "tracking_weight")

    def parts(self, step: StepRecord) -> dict[str, float]:
        out = StepsReward.parts(self, step)
        out["reward_tracking"] = (-self.tracking_weight * step.tracking_error
                                  if step.completed and step.tracking_error is not None
                                  else 0.0)
        return out


#: Reward mode name -> its class.
REWARDS: dict[str, type] = {cls.name: cls for cls in (StepsReward, SpeedReward,
                                                      GaitTrackingReward)}


def make_reward(name: str, **settings: float) -> RewardMode:
    """The reward mode ``name`` (a key of :data:`REWARDS`) made from those of
    ``settings`` (e.g. ``fall_penalty``, ``target_speed``) that it takes; the others are
    checked but not used, so an env can pass all of its reward arguments whatever the
    mode. Raises ``ValueError`` naming ``reward`` for an unknown name and naming the
    setting for one that is not a finite number."""
    cls = REWARDS.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ValueError(f"reward must be one of {tuple(REWARDS)}, got {name!r}")
    for key, value in settings.items():
        _finite(key, value)
    own = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in settings.items() if k in own})
