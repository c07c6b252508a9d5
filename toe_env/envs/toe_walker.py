"""Gymnasium env over the analytic walker: one env step is one walking step.

The physics (equations of motion, events, impacts, gait search) lives in
:mod:`toe_env.analytic`; this module only maps actions to foot heights, draws the slope,
the initial state and the pushes from the env's own ``np_random``, and builds the
observation, reward and info in plain Python around one ``AnalyticWalker.step`` per env
step. The reward modes, their part names and the fall codes are the ones both envs share
(:mod:`toe_env.envs.vocabulary`). See :class:`ToeWalkerEnv` and ``docs/env.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from toe_env.analytic import (
    PAPER_INITIAL_STATE,
    PAPER_TOE_HEIGHT,
    AnalyticStepResult,
    AnalyticWalker,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    validate_state,
)
from toe_env.analytic import dynamics as dyn
from toe_env.analytic.control import mid_stance_theta
from toe_env.analytic.gait import (
    PLANAR_IDX,
    GaitFamily,
    cached_family,
    cached_family_from,
    gait_state,
)

from .course import CoursePlan, SlopeCourse
from .vocabulary import RewardMode, StepRecord, make_reward

MODELS = ("3d", "planar")
DECISIONS = ("strike", "mid_stance")
INITIAL_STATES = ("paper", "gait")
ACTION_MODES = ("absolute", "relative")
OBSERVATIONS = ("absolute", "deviation", "sensed")

#: Half-range [m] of a relative action (``action_mode="relative"``): action 0 is the
#: nominal height, +-1 is +-7.5 mm around it (clipped to the pin's physical range).
DEFAULT_RELATIVE_RANGE = 0.0075
#: Scales of the deviation observation (``observation="deviation"``): angles [rad] and
#: rates [rad/s] of the state and the slope [rad] are divided by ``state_scale``, the
#: stance heights [m] by ``height_scale``.
DEFAULT_STATE_SCALE = 0.01
DEFAULT_HEIGHT_SCALE = 0.001

#: A 3D gait of the default walker (k = 0.5 m) on the paper's slope, 1.5 degrees, with the
#: paper's toe (0.00894 m) and no arch: post-strike (theta, phi, alpha, theta_dot,
#: phi_dot, alpha_dot) [rad, rad/s], found by ``toe-walker gait --slope-deg 1.5
#: --toe-height 0.00894 --arch-height none`` (pivots heel -> toe, largest multiplier 2.07:
#: unstable). Newton's start for the 3D gait families (``gait.cached_family_from``), which
#: Garcia's estimate does not reach; walkers it does not lead to get the multi-start search.
GAIT_GUESS_3D = (-0.12191766712474525, 0.03191354128937971, 0.017392279486039153,
                 -0.15340484561255607, -0.06088128203141526, 0.40207431287516854)

#: Default slope ranges [rad]: 1.25 to 1.75 degrees around the paper's 1.5 degrees for the
#: 3D walker; Garcia's stable range for the planar one.
DEFAULT_SLOPE_RANGE_3D = (math.radians(1.25), math.radians(1.75))
DEFAULT_SLOPE_RANGE_PLANAR = (0.004, 0.012)

#: Slopes the physics accepts [rad] (open interval).
SLOPE_LIMIT = 0.5

_NO_OPTIONS = (None, None, None)
_NO_PUSH = (0.0, 0.0)
_RESET_OPTIONS = frozenset(("slope", "state", "heights"))

#: Unit of each observation entry (``ToeWalkerEnv.observation_structure`` names them).
OBS_UNITS: dict[str, str] = {
    "theta": "rad", "phi": "rad", "alpha": "rad",
    "theta_dot": "rad/s", "phi_dot": "rad/s", "alpha_dot": "rad/s",
    "toe_height": "m", "arch_height": "m", "slope": "rad",
    "leg_pitch": "rad", "hip_angle": "rad", "leg_roll": "rad",
    "leg_pitch_rate": "rad/s", "hip_rate": "rad/s", "leg_roll_rate": "rad/s",
}
#: The walker state entries in observation order (the planar model has no alpha ones).
STATE_NAMES = ("theta", "phi", "alpha", "theta_dot", "phi_dot", "alpha_dot")
#: What a robot's own sensors give in their place (``observation="sensed"``), same order:
#: the stance leg's IMU angles to gravity, the hip encoder, the stance leg's gyro rates and
#: the hip encoder's rate (the planar model has no roll ones).
SENSED_NAMES = ("leg_pitch", "hip_angle", "leg_roll", "leg_pitch_rate", "hip_rate",
                "leg_roll_rate")


def _number(name: str, value, unit: str) -> float:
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
    """A frame size: ``ValueError`` naming ``name`` unless it is a whole number > 0."""
    v = float(value) if isinstance(value, numbers.Real) and not isinstance(
        value, (bool, np.bool_)) else math.nan
    if not (math.isfinite(v) and v > 0 and v.is_integer()):
        raise ValueError(f"{name} must be a whole number of pixels > 0, got {value!r}")
    return int(v)


def _scaled_height(u: float, base: float, gain: float, lo: float, hi: float) -> float:
    """An action value ``u`` clipped to [-1, 1] and mapped to ``base + gain * u`` [m],
    clipped to the pin's range [lo, hi] [m]."""
    return min(max(base + gain * min(max(u, -1.0), 1.0), lo), hi)


@functools.lru_cache(maxsize=16)
def _family_mid_thetas(family: GaitFamily) -> np.ndarray:
    """``control.mid_stance_theta`` [rad] of the gait ``family``'s gait at each of its
    nodes (``family.nodes``), made once per family."""
    walker = AnalyticWalker(family.params, float(family.nodes[0]))
    out = []
    for slope in family.nodes:
        walker.set_slope(float(slope))
        out.append(mid_stance_theta(walker, family.state(float(slope)), family.heights))
    return np.array(out)


class ToeWalkerEnv(gym.Env, EzPickle):
    r"""The seed paper's 3D point-mass passive walker with an unactuated toe (and, as this
    project's extension, a lateral arch pin) whose heights an agent sets step by step.

    ## Description

    A passive dynamic walker (hip point mass, massless feet, legs of length ``l``, hip
    half-width ``k``) walks down a slope of angle :math:`\gamma` with no actuation at all
    (``docs/model.md``). Each foot carries a toe (tip at height ``h_t`` above the sole
    plane, ``l_fx`` ahead of the heel) and, in the 3D model, a lateral arch pin (height
    ``h_a``, offset ``w`` to the outer side). A pin whose tip touches the ground becomes
    the stance foot's pivot, through a plastic impact; this pitches or rolls the walker
    about a new point and is the only way the agent influences the gait.

    **One env step is one walking step**, from heel strike to the next heel strike (about
    0.5 to 1.3 s of simulated time). Like the servo toe of the KHR-3 robot, heights can
    only change on the foot in the air: the action chosen at a heel strike sets the toe
    (and arch) height of the new swing foot, which acts once that foot lands and carries
    the walker through the following stance. The heights on the current stance foot are
    part of the observation, so the state is Markov.

    Three registered variants (``toe_env/__init__.py``):

    | id                    | model    | action           | note                         |
    |-----------------------|----------|------------------|------------------------------|
    | `ToeWalker-v0`        | `"3d"`   | toe, arch (relative) | the project's extension  |
    | `ToeWalkerToeOnly-v0` | `"3d"`   | toe (relative; arch off) | the paper's configuration |
    | `ToeWalkerPlanar-v0`  | `"planar"` | toe            | sagittal limit (Garcia 1998) |

    The registered 3D ids start 1e-3 off the 3D toe gait of the paper's walker (``k =
    0.5`` m, the paper's toe; unstable, multiplier about 2.1): fixed heights fall within
    about ten steps, while the heights control the gait (``docs/env.md``, "The 3D task");
    they act by ``action_mode="relative"`` and observe ``observation="deviation"``. From
    the paper's initial state (``initial_state="paper"``) the walker falls in its second
    step with any fixed heights. The planar walker starts on Garcia's stable period-one
    gait by default.

    ## Action Space

    ``Box(-1, 1, (2,), float32)`` with the arch (``use_arch=True``), ``Box(-1, 1, (1,),
    float32)`` otherwise. Each entry is rescaled linearly to its physical range,
    ``h = low + (a + 1) / 2 * (high - low)``. Finite values outside [-1, 1] are clipped;
    NaN, infinite or wrongly shaped actions raise ``ValueError``.

    | Num | Action                                     | Min | Max | Physical range [m]          |
    |-----|--------------------------------------------|-----|-----|-----------------------------|
    | 0   | toe height of the swing foot (next stance) | -1  | 1   | ``[0, 0.3 l_fx]`` = [0, 0.06] |
    | 1   | arch height of the swing foot (``use_arch``) | -1 | 1  | ``[0, 0.5 w]`` = [0, 0.05]  |

    (The ranges are ``AnalyticWalkerParams.toe_height_range()`` / ``arch_height_range()``; the
    numbers are for the default parameters.) With ``action_mode="relative"`` (the 3D ids)
    an entry is instead a correction around the pin's nominal height (``nominal_heights``,
    the gait family's): ``h = nominal + a * relative_range`` (default 0.0075 m; action 0 =
    the paper's toe), clipped to the same ranges. ``action_for_heights(toe, arch)`` gives
    the action of given heights under either map. (Without ``use_arch`` the arch is
    retracted and never touches; the planar model has no arch.) A toe of height ``h_t`` touches once the
    foot has pitched forward by ``asin(h_t / l_fx)``: low toes engage early in the stance,
    toes near the top of the range are out of reach of the usual gaits.

    ## Observation Space

    ``Box(float32)`` of shape ``(9,)`` for ``ToeWalker-v0``, ``(8,)`` for
    ``ToeWalkerToeOnly-v0`` and ``(6,)`` for ``ToeWalkerPlanar-v0`` (one less each with
    ``observe_slope=False``). The walker state is the post-heel-strike state in the new
    stance leg's frame (coordinates are mirrored every step, so the stance foot is always
    on the +y side of the hip). State entries are clipped into the bounds below (heights
    and slope lie inside theirs by construction); a non-finite state from the physics is
    treated as a fall and never reaches the observation.

    | Num | Observation                                   | Min        | Max       | Unit  |
    |-----|-----------------------------------------------|------------|-----------|-------|
    | 0   | ``theta``: stance-leg angle from slope normal (+ = hip uphill of the foot) | -pi/2 | pi/2 | rad |
    | 1   | ``phi``: angle between stance and swing leg   | -pi        | pi        | rad   |
    | 2   | ``alpha``: roll of the stance leg about x (3D only) | -pi/2 | pi/2   | rad   |
    | 3   | ``theta_dot``                                 | -R         | R         | rad/s |
    | 4   | ``phi_dot``                                   | -R         | R         | rad/s |
    | 5   | ``alpha_dot`` (3D only)                       | -R         | R         | rad/s |
    | 6   | ``toe_height`` on the stance foot             | 0          | 0.3 l_fx  | m     |
    | 7   | ``arch_height`` on the stance foot (``use_arch`` only) | 0 | 0.5 w     | m     |
    | 8   | ``slope`` ``gamma`` (``observe_slope`` only)  | -0.5       | 0.5       | rad   |

    In the planar model entries 2 and 5 are left out (the later ones move up). ``R`` is
    ``rate_bound`` (default ``20 sqrt(g / l)`` = 62.6 rad/s). Read entries by name, not
    by index: ``env.unwrapped.observation_structure`` maps the names above (those
    present) to their slices of the observation, and the module's ``OBS_UNITS`` gives
    their units. ``env.unwrapped.slope`` is the episode's slope [rad].

    With ``observation="deviation"`` (the 3D ids) every entry is ``(value - reference) /
    scale``: the state minus the episode's gait (``reference_state``) over
    ``state_scale`` (0.01 rad, rad/s), the stance heights minus ``nominal_heights`` over
    ``height_scale`` (0.001 m; a retracted pin reads 0), the slope minus the middle of
    ``slope_range`` over ``state_scale``; the bounds are the absolute bounds' span over
    the scale. ``physical_observation(obs)`` converts back to the table's units.

    With ``observation="sensed"`` the state entries are what the robot's own sensors
    read (``sensed_state``; docs/env.md, "What a robot senses"), in the same places:

    | Observation (sensed)                                           | Bounds        | Unit  |
    |----------------------------------------------------------------|---------------|-------|
    | ``leg_pitch``: IMU, stance leg to the vertical (1)             | +-(pi/2+0.5)  | rad   |
    | ``hip_angle``: hip encoder, ``phi``                            | +-pi          | rad   |
    | ``leg_roll``: IMU, leg out of the sagittal plane (2), 3D only  | +-pi/2        | rad   |
    | ``leg_pitch_rate``: gyro, ``theta_dot``                        | +-R           | rad/s |
    | ``hip_rate``: hip encoder, ``phi_dot``                         | +-R           | rad/s |
    | ``leg_roll_rate``: gyro, ``alpha_dot`` (3D only)               | +-R           | rad/s |

    followed by the heights the robot set and, only with ``observe_slope``, the slope.
    (1) The leg axis (foot to hip) in the sagittal plane, + = hip uphill; planar:
    ``theta - slope``. (2) ``asin(sin(alpha) cos(theta))``, + = hip toward the stance
    foot's side.

    ## Rewards

    Chosen by ``reward`` and returned by parts in ``info`` (``info["reward_<part>"]``;
    their sum is the reward). The modes and part names are those of
    :mod:`toe_env.envs.vocabulary`, shared with ``TreadmillWalker-v0``; the env's mode
    object is ``env.unwrapped.reward_mode``:

    - ``"steps"`` (default): ``reward_alive`` = 1 for each completed step.
    - ``"gait_tracking"``: ``reward_alive`` = 1 per completed step plus ``reward_tracking``
      = ``-tracking_weight * d**2``, where ``d`` is the distance between the new
      post-strike state and the target gait's (angles in rad, rates in the time unit
      ``sqrt(l/g)``, planar: the 4 planar components). The target is the period-one gait
      for the episode's slope and initial heights, searched at reset (cached); when none
      is found (usual for the 3D walker) ``reward_tracking`` is 0 and
      ``info["target_gait"]`` is False.
    - ``"speed"``: ``reward_alive`` = 1 per completed step plus ``reward_speed`` =
      ``-speed_weight * |v - target_speed|``, ``v`` [m/s] the step's mean down-slope speed.

    In every mode the falling step gives ``reward_fall`` = ``-fall_penalty`` (default 0,
    so the default return is the number of completed steps) and no other part.

    ## Starting State

    The slope is drawn uniformly from ``slope_range``; with ``slope_course`` it then
    changes along the episode (below). The walker state is the paper's
    initial state (theta, phi, alpha, theta_dot, phi_dot, alpha_dot) = (pi/6, pi/3, 0,
    -1.79, -1.79, 1.1) (``initial_state="paper"``, the class default for the 3D model) or
    the period-one gait for the slope and the nominal heights (``"gait"``, default for the
    planar model and in the registered 3D ids; with ``options["heights"]``, those). For
    slopes within ``slope_range`` the gait comes from
    ``toe_env.analytic.gait.GaitFamily``: Newton's gaits at 16 slopes of the range,
    interpolated in the slope and checked to be fixed points to 1e-9 rad and rad/s (3D:
    Newton from :data:`GAIT_GUESS_3D`, else the multi-start search), made
    once per process and heights, so a reset draws a new slope without a search; for other
    slopes (``options``), or where the family cannot be made, ``find_gait`` at that
    slope, cached per slope and heights. When no gait is found, the paper's state is used
    instead and ``info["initial_state_source"]`` says ``"paper_fallback"`` (planar: the rates of the
    paper's state are not a planar gait either, but the start is well defined). Gaussian
    noise of standard deviation ``init_noise`` (scalar, or one value per state component
    in rad and rad/s) is added; angles are then clipped inside the physics' valid range.
    Noise on the angles lifts or sinks the swing foot off the ground at the start.

    The stance foot's heights at the start are ``init_heights`` (default: the paper's toe
    ``h_t = 0.00894`` m for the 3D model, with the arch at mid-range 0.025 m for
    ``use_arch``; the top of the toe range, 0.06 m, out of reach of Garcia's gait, for the
    planar model).

    ``reset(options=...)`` accepts ``"slope"`` [rad], ``"state"`` (6 values, or 4 for the
    planar model) and ``"heights"`` (``{"toe": m, "arch": m}`` or a sequence); these
    replace the drawn values exactly (no noise) and are validated (``ValueError``).

    ## Retracted pins

    ``retracted=("toe",)`` (and/or ``"arch"``) retracts that pin on every foot whatever
    the action: the baseline "no toe at all". ``init_heights`` and ``options["heights"]``
    also take ``None`` for a retracted pin. A retracted pin shows in the observation as
    the top of its range and as ``None`` in ``info``.

    ## Slope course

    ``slope_course`` (a :class:`~toe_env.envs.course.SlopeCourse`, a dict of its fields or
    ``"piecewise:N"`` / ``"sinusoid:PERIOD[:AMPLITUDE]"``; planar model only): the slope
    changes at heel strikes, piecewise-constant over segments of N stances (each new one
    drawn uniformly from ``slope_range``) or along a sinusoid in the stance index, drawn
    from the env's ``np_random``. At a change the walker's pose and velocities are kept
    in the world: ``theta`` becomes ``theta + (new - old)``, ``phi`` and the rates are
    kept, so its energy is continuous (docs/env.md, "Slope courses"). ``info["slope"]``,
    ``env.unwrapped.slope`` and the observed slope are the slope of the stance that starts.

    ## Decision point

    ``decision="strike"`` (default): the observation is the post-strike state and the
    action is taken at the heel strike; it acts one whole stance later, when the foot now
    in the air lands. ``decision="mid_stance"``: the observation is the state at
    mid-stance of the current stance (the first time theta falls through
    ``mid_stance_theta``; the swing foot is in the air there too) and the action sets the
    heights of the foot that lands at the end of this stance: half a step less delay.
    ``mid_stance_theta`` [rad] is set at each reset: where the env walks about a gait
    (``initial_state="gait"`` or ``observation="deviation"``, so the registered ids), the
    nominal gait's theta halfway through its step time (within ``slope_range``,
    interpolated linearly in the slope between the gait family's 16 nodes), which halves
    the delay on the gait; otherwise 0, the hip over the stance foot. (The 3D ids' gait
    starts its stance with theta < 0 and never reaches 0: its mid-stance is about -0.14
    rad at 1.5 degrees.) With the deviation observation the reference is the gait's
    mid-stance state; ``reset`` raises ``ValueError`` if the gait has none. One env step
    still completes one heel strike and ``info`` describes the step that ended at it;
    ``info["at_mid_stance"]`` is False when the stance now observed has no mid-stance (it
    began with theta already below ``mid_stance_theta``, far off the gait): the
    observation is then its post-strike state. A fall after mid-stance ends the next env
    step whatever its action; a fall before mid-stance ends the current one.

    ## Disturbances

    With probability ``push_prob`` per step, a push on the hip changes the hip's velocity
    by a Gaussian amount of standard deviation ``push_std`` [m/s], forward (down-slope)
    and laterally (3D only), just after the heel strike that starts the step. It is
    applied to the post-strike rates through the hip Jacobian on (theta_dot, alpha_dot)
    (least squares, since the hip cannot move along the stance leg); ``phi_dot`` is kept.
    The push of the step is in ``info["push"]`` ((forward, lateral) m/s, zeros when none).
    The agent does not observe it in advance.

    ## Episode End

    - Termination: a fall (``docs/model.md``: the hip drops below half the leg length,
      the stance angle or the roll leaves its limits, no heel strike within
      ``max_step_time``, or an integration failure or non-finite state).
      ``info["fall_reason"]`` names it: ``"hip_low"``, ``"theta_limit"``,
      ``"alpha_limit"``, ``"no_heel_strike"``, ``"integration_failure"`` or
      ``"non_finite_state"`` (codes of ``vocabulary.FALL_CODES``).
    - Truncation: only by the registered step limit (``max_episode_steps``: 1,000 for every
      analytic id, through Gymnasium's ``TimeLimit``); the env itself never
      truncates.

    ## Info

    ``step_time`` [s], ``step_length`` [m] (down-slope heel-to-heel; 0 at a fall),
    ``speed`` [m/s], ``energy_lost`` [J], ``contacts`` (tuple, subset of "toe", "arch",
    in order), ``toe_height`` / ``arch_height`` [m] now on the stance foot (``None`` when
    retracted), ``n_nonlift`` (pivot switches where the old pivot would not lift),
    ``slope`` [rad] (of the stance that starts), ``fall_reason`` (``None`` while walking), ``push`` [m/s], the
    ``reward_<part>`` entries and ``target_gait``.

    ## Arguments

    ```python
    gymnasium.make("toe_env:ToeWalker-v0", reward="speed", target_speed=0.8)
    ```

    | Argument        | Default                   | Description |
    |-----------------|---------------------------|-------------|
    | `model`         | `"3d"`                    | `"3d"` or `"planar"` (sagittal, k = 0, no roll) |
    | `use_arch`      | `True`                    | arch height in the action (3D only) |
    | `params`        | `None`                    | `AnalyticWalkerParams` or a dict of its fields (1) |
    | `slope_range`   | 1.25-1.75 deg / (0.004, 0.012) rad | slope drawn at reset [rad] |
    | `slope_course`  | `None`                    | the slope along the episode (planar), see above |
    | `initial_state` | `"paper"` / `"gait"`      | start state, see above |
    | `init_noise`    | `0.0`                     | std of the start state's noise (rad, rad/s) |
    | `init_heights`  | see above                 | `{"toe": m, "arch": m}` on the first stance foot |
    | `observe_slope` | `True`                    | slope as the last observation |
    | `reward`        | `"steps"`                 | `"steps"`, `"gait_tracking"` or `"speed"` |
    | `fall_penalty`  | `0.0`                     | subtracted at a fall |
    | `tracking_weight` | `1.0`                   | weight of the squared gait distance |
    | `target_speed`  | `0.4`                     | [m/s] for `reward="speed"` |
    | `speed_weight`  | `1.0`                     | per m/s of speed error |
    | `push_prob`     | `0.0`                     | probability of a push per step |
    | `push_std`      | `0.1`                     | [m/s] std of a push's hip velocity change |
    | `rate_bound`    | `None`                    | observation bound on rates, default 20 sqrt(g/l) [rad/s] |
    | `retracted`     | `()`                      | pins retracted whatever the action: `"toe"`, `"arch"` |
    | `decision`      | `"strike"`                | where the action is taken: `"strike"` or `"mid_stance"` |
    | `action_mode`   | `"absolute"`              | `"absolute"` or `"relative"` (3D ids) |
    | `relative_range` | `0.0075`                 | [m] half-range of a relative action |
    | `observation`   | `"absolute"`              | `"absolute"`, `"deviation"` (3D ids) or `"sensed"` |
    | `state_scale`   | `0.01`                    | [rad, rad/s] scale of the deviation's state and slope |
    | `height_scale`  | `0.001`                   | [m] scale of the deviation's heights |
    | `render_mode`   | `None`                    | `"rgb_array"` or `"human"` |
    | `width`, `height` | `640`, `360`            | frame size [px] |

    (1) For the planar model a dict's fields go on top of
    `AnalyticWalkerParams.planar_garcia()`.

    ## Version History

    - v0: first version; the 3D ids then start on their gait, with relative actions,
      deviation observations and a 1,000-step limit (the absolute forms are options).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 1}
    """One frame per walking step; a step takes about 1 s of simulated time."""

    def __init__(
        self,
        model: str = "3d",
        use_arch: bool = True,
        params: AnalyticWalkerParams | dict | None = None,
        slope_range: tuple[float, float] | None = None,
        slope_course: SlopeCourse | dict | str | None = None,
        initial_state: str | None = None,
        init_noise: float | Any = 0.0,
        init_heights: dict | None = None,
        observe_slope: bool = True,
        reward: str = "steps",
        fall_penalty: float = 0.0,
        tracking_weight: float = 1.0,
        target_speed: float = 0.4,
        speed_weight: float = 1.0,
        push_prob: float = 0.0,
        push_std: float = 0.1,
        rate_bound: float | None = None,
        retracted: tuple[str, ...] = (),
        decision: str = "strike",
        action_mode: str = "absolute",
        relative_range: float = DEFAULT_RELATIVE_RANGE,
        observation: str = "absolute",
        state_scale: float = DEFAULT_STATE_SCALE,
        height_scale: float = DEFAULT_HEIGHT_SCALE,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 360,
    ):
        # Pickles as its constructor arguments: a copy is a new env (reset it).
        EzPickle.__init__(
            self, model=model, use_arch=use_arch, params=params, slope_range=slope_range,
            slope_course=slope_course, initial_state=initial_state, init_noise=init_noise,
            init_heights=init_heights,
            observe_slope=observe_slope, reward=reward, fall_penalty=fall_penalty,
            tracking_weight=tracking_weight, target_speed=target_speed,
            speed_weight=speed_weight, push_prob=push_prob, push_std=push_std,
            rate_bound=rate_bound, retracted=retracted, decision=decision,
            action_mode=action_mode, relative_range=relative_range, observation=observation,
            state_scale=state_scale, height_scale=height_scale,
            render_mode=render_mode, width=width, height=height)
        self._check_physics(model, use_arch, params, observe_slope)
        self._check_slope_range(slope_range)
        self._check_start(initial_state, init_noise)
        self._check_pins(retracted, decision, init_heights)
        self._check_forms(action_mode, relative_range, observation, state_scale, height_scale)
        self._check_reward(reward, fall_penalty, tracking_weight, target_speed, speed_weight,
                           push_prob, push_std)
        self._check_rate_bound(rate_bound)
        self._check_course(slope_course)
        self._make_spaces(observation)
        self._check_render(render_mode, decision, width, height)

        # Episode state.
        self._walker: AnalyticWalker | None = None  # the env's own: moved to each slope
        self._slope = 0.5 * (self.slope_range[0] + self.slope_range[1])
        self._state = np.asarray(PAPER_INITIAL_STATE, dtype=float)
        self._heights = self.init_heights  # on the stance foot
        self._target: np.ndarray | None = None  # the gait tracked (its post-strike state)
        self._fallen = True  # no episode yet: step() needs a reset() first
        # (kept for render() only when recording)
        self._last_result: AnalyticStepResult | None = None
        self._last_start: np.ndarray | None = None
        self._last_heights: FootHeights | None = None
        # (mid-stance decisions: the stance simulated past the decision point)
        self._pending: AnalyticStepResult | None = None
        self._reference: np.ndarray | None = None  # the episode's gait (reference_state)
        # (slope courses: the episode's plan and the index of the stance now walked)
        self._plan: CoursePlan | None = None
        self._stance = 0
        #: Where mid-stance is in this episode (``decision="mid_stance"``): theta falling
        #: through this stance angle [rad] (see "Decision point").
        self.mid_stance_theta = 0.0

    def _check_physics(self, model: str, use_arch: bool, params: AnalyticWalkerParams | dict | None,
                       observe_slope: bool) -> None:
        """The model, its parameters and the observed entries' flags (``__init__``)."""
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        self.model = model
        self.planar = model == "planar"
        self.use_arch = _flag("use_arch", use_arch) and not self.planar
        self.params = self._make_params(params)
        self.observe_slope = _flag("observe_slope", observe_slope)

    def _check_slope_range(self, slope_range: tuple[float, float] | None) -> None:
        """``slope_range`` [rad] (``__init__``)."""
        if slope_range is None:
            lo, hi = DEFAULT_SLOPE_RANGE_PLANAR if self.planar else DEFAULT_SLOPE_RANGE_3D
        else:
            try:
                lo, hi = slope_range
            except (TypeError, ValueError):
                raise ValueError(f"slope_range must be (low, high) [rad], got "
                                 f"{slope_range!r}") from None
            lo, hi = _number("slope_range", lo, "rad"), _number("slope_range", hi, "rad")
        if not (lo <= hi and -SLOPE_LIMIT < lo and hi < SLOPE_LIMIT):
            raise ValueError(f"slope_range = {slope_range!r} rad must be finite, low <= high, "
                             f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
        self.slope_range = (lo, hi)

    def _check_start(self, initial_state: str | None, init_noise: float | Any) -> None:
        """The start state and its noise [rad, rad/s] (``__init__``)."""
        if initial_state is None:
            initial_state = "gait" if self.planar else "paper"
        if initial_state not in INITIAL_STATES:
            raise ValueError(f"initial_state must be one of {INITIAL_STATES}, got {initial_state!r}")
        self.initial_state = initial_state

        self._idx = PLANAR_IDX if self.planar else np.arange(6)
        try:
            noise = np.broadcast_to(np.asarray(init_noise, dtype=float), (6,)).copy() \
                if np.ndim(init_noise) == 0 else np.asarray(init_noise, dtype=float)
        except (TypeError, ValueError):
            noise = np.full(1, np.nan)  # (refused just below, with the argument's name)
        if noise.shape == (len(self._idx),) and self.planar:
            full = np.zeros(6)
            full[self._idx] = noise
            noise = full
        if noise.shape != (6,) or not np.all(np.isfinite(noise)) or np.any(noise < 0):
            raise ValueError(f"init_noise must be a non-negative scalar or {len(self._idx)} "
                             f"values (one per state component), got {init_noise!r}")
        if self.planar:
            noise[[2, 5]] = 0.0
        self.init_noise = noise
        self._has_noise = bool(np.any(noise > 0))
        self._paper_state = np.asarray(PAPER_INITIAL_STATE, dtype=float)
        if self.planar:
            self._paper_state[[2, 5]] = 0.0

    def _check_pins(self, retracted: tuple[str, ...], decision: str,
                    init_heights: dict | None) -> None:
        """The pins: their ranges, retracted pins, the decision point and the start
        heights [m] (``__init__``)."""
        self._toe_range = self.params.toe_height_range()
        self._arch_range = self.params.arch_height_range()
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
        self.retracted = frozenset(retracted)
        self._toe_out = "toe" in self.retracted  # the toe never touches
        self._arch_out = "arch" in self.retracted or not self.use_arch  # nor the arch
        if decision not in DECISIONS:
            raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}")
        self.decision = decision
        if init_heights is None:
            if self.planar:
                init_heights = {"toe": self._toe_range[1]}
            elif self.use_arch:
                init_heights = {"toe": PAPER_TOE_HEIGHT,
                                "arch": 0.5 * (self._arch_range[0] + self._arch_range[1])}
            else:
                init_heights = {"toe": PAPER_TOE_HEIGHT}
        self.init_heights = self._parse_heights(init_heights, "init_heights")
        #: The heights [m] of the gait family (every stance of its gaits): ``init_heights``
        #: before any ``retracted`` pin is taken off, so that an env with a retracted pin
        #: starts on the same gait as its twin without; action 0 of ``action_mode="relative"``.
        self.nominal_heights: FootHeights = self._parse_heights(init_heights, "init_heights",
                                                                retract=False)

    def _check_forms(self, action_mode: str, relative_range: float, observation: str,
                     state_scale: float, height_scale: float) -> None:
        """The action and observation forms and their scales [m, rad] (``__init__``)."""
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        self.action_mode = action_mode
        self.relative_range = _number("relative_range", relative_range, "m")
        if not self.relative_range > 0.0:
            raise ValueError(f"relative_range must be > 0 m, got {relative_range!r}")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        self.observation = observation
        self.state_scale = _number("state_scale", state_scale, "rad")
        self.height_scale = _number("height_scale", height_scale, "m")
        for name, v in (("state_scale", self.state_scale), ("height_scale", self.height_scale)):
            if not v > 0.0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        for pin, out in (("toe", self._toe_out), ("arch", self._arch_out)):
            if not out and getattr(self.nominal_heights, pin) is None and (
                    action_mode == "relative" or observation == "deviation"):
                raise ValueError(f"action_mode='relative' and observation='deviation' need a "
                                 f"nominal {pin} height: init_heights['{pin}'] is None "
                                 f"(retract it with retracted=('{pin}',) instead)")

    def _check_reward(self, reward: str, fall_penalty: float, tracking_weight: float,
                      target_speed: float, speed_weight: float, push_prob: float,
                      push_std: float) -> None:
        """The reward mode and the pushes [m/s] (``__init__``)."""
        #: The reward mode (:mod:`toe_env.envs.vocabulary`): ``parts(step)`` by name.
        self.reward_mode: RewardMode = make_reward(
            reward, fall_penalty=fall_penalty, tracking_weight=tracking_weight,
            target_speed=target_speed, speed_weight=speed_weight)
        self._tracks_gait = "reward_tracking" in self.reward_mode.part_names
        self.push_prob = _number("push_prob", push_prob, "probability")
        if not 0.0 <= self.push_prob <= 1.0:
            raise ValueError(f"push_prob must lie in [0, 1], got {push_prob!r}")
        self.push_std = _number("push_std", push_std, "m/s")
        if self.push_std < 0.0:
            raise ValueError(f"push_std must be >= 0 m/s, got {push_std!r}")

    def _check_course(self, slope_course) -> None:
        """The slope course (``__init__``; docs/env.md, "Slope courses")."""
        #: The :class:`~toe_env.envs.course.SlopeCourse` the slope follows along an episode,
        #: or None (one slope per episode).
        self.slope_course: SlopeCourse | None = SlopeCourse.parse(slope_course)
        if self.slope_course is None:
            return
        if not self.planar:
            raise ValueError("slope_course needs model='planar': in the 3D model the roll "
                             "R(alpha) sits between the slope and the pitch, so a slope change "
                             "cannot keep the walker's pose by re-expressing its angles")
        if self.observation == "deviation" or self._tracks_gait:
            raise ValueError("slope_course cannot be combined with observation='deviation' or "
                             "reward='gait_tracking': both refer to the gait of one slope per "
                             "episode")
        self.slope_course.check_range(self.slope_range)

    def _check_rate_bound(self, rate_bound: float | None) -> None:
        """The observed rates' bound [rad/s] (``__init__``)."""
        self._time_unit = math.sqrt(self.params.l / self.params.g)
        self.rate_bound = _number("rate_bound", rate_bound, "rad/s") \
            if rate_bound is not None else 20.0 / self._time_unit
        if not self.rate_bound > 0:
            raise ValueError(f"rate_bound must be finite and > 0 rad/s, got {rate_bound!r}")

    def _make_spaces(self, observation: str) -> None:
        """The action and observation spaces, the observation's names and reference, and
        the action's per-pin maps (``__init__``)."""
        # Spaces.
        n_act = 2 if self.use_arch else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        # (sensed: the stance leg's pitch to gravity is theta minus the slope)
        pitch = 0.5 * math.pi + (SLOPE_LIMIT if observation == "sensed" else 0.0)
        state_lo = np.array([-pitch, -math.pi, -0.5 * math.pi,
                             -self.rate_bound, -self.rate_bound, -self.rate_bound])
        lows = list(state_lo[self._idx])
        highs = list(-state_lo[self._idx])
        lows.append(self._toe_range[0])
        highs.append(self._toe_range[1])
        if self.use_arch:
            lows.append(self._arch_range[0])
            highs.append(self._arch_range[1])
        if self.observe_slope:
            lows.append(-SLOPE_LIMIT)
            highs.append(SLOPE_LIMIT)
        low, high = np.array(lows), np.array(highs)
        # Deviation observation: (absolute entry - reference) / scale, the reference being
        # the gait's state, the nominal heights and the middle of the slope range.
        n_state = len(self._idx)
        self._deviation = observation == "deviation"
        self._obs_scale = np.full(low.size, self.state_scale)
        self._obs_scale[n_state:n_state + (2 if self.use_arch else 1)] = self.height_scale
        self._obs_ref = np.zeros(low.size)
        self._obs_ref[n_state] = self._shown(self.init_heights.toe, self._toe_range)
        if self.use_arch:  # (a retracted pin reads 0)
            self._obs_ref[n_state + 1] = self._shown(self.init_heights.arch, self._arch_range)
        if self.observe_slope:
            self._obs_ref[-1] = 0.5 * (self.slope_range[0] + self.slope_range[1])
        self._abs_low, self._abs_high = low[:n_state], high[:n_state]
        if self._deviation:
            span = (high - low) / self._obs_scale  # covers any clipped entry's deviation
            low, high = -span, span
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                            dtype=np.float32)
        self._sensed = observation == "sensed"
        names = [(SENSED_NAMES if self._sensed else STATE_NAMES)[i] for i in self._idx]
        names.append("toe_height")
        if self.use_arch:
            names.append("arch_height")
        if self.observe_slope:
            names.append("slope")
        self.observation_structure: dict[str, slice] = {
            name: slice(i, i + 1) for i, name in enumerate(names)}
        """Observation entry name -> its slice of the observation (units: ``OBS_UNITS``)."""
        # Per-step constants: the observed state entries' bounds, the action's scaling.
        self._n_state = n_state
        self._state_low = self._abs_low.astype(np.float32).astype(np.float64)
        self._state_high = self._abs_high.astype(np.float32).astype(np.float64)
        self._act_shape = (n_act,)  # the action space's shape
        # Action entry u -> height clip(base + gain * clip(u, -1, 1), range) [m], per pin:
        # absolute: base the middle of the range, gain its half-width; relative: base the
        # nominal height, gain relative_range.
        self._pin_maps = []
        for pin, r in (("toe", self._toe_range), ("arch", self._arch_range)):
            if self.action_mode == "relative" and getattr(self.nominal_heights, pin) is not None:
                base, gain = getattr(self.nominal_heights, pin), self.relative_range
            else:
                base, gain = 0.5 * (r[0] + r[1]), 0.5 * (r[1] - r[0])
            self._pin_maps.append((base, gain, r[0], r[1]))

    def _check_render(self, render_mode: str | None, decision: str, width: int,
                      height: int) -> None:
        """The render mode and frame size [px] and the per-step flags (``__init__``)."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._record = render_mode is not None  # keep each step's trajectory for render()
        self._obs_len = len(self.observation_structure)  # one entry per name
        self._mid = decision == "mid_stance"
        self._human = render_mode == "human"
        self.width, self.height = _pixels("width", width), _pixels("height", height)
        self._renderer = None

    @property
    def slope(self) -> float:
        """The slope [rad] under the current stance foot: the episode's, or with a
        ``slope_course`` the current stance's (before the first reset: the middle of
        ``slope_range``)."""
        return self._slope

    # ------------------------------------------------------------------ helpers
    def _make_params(self, params) -> AnalyticWalkerParams:
        if params is None:
            return AnalyticWalkerParams.planar_garcia() if self.planar else AnalyticWalkerParams()
        if isinstance(params, dict):
            known = {f.name for f in dataclasses.fields(AnalyticWalkerParams)}
            unknown = sorted(str(k) for k in params if k not in known)
            if unknown:
                raise ValueError(f"params: unknown fields {unknown}; AnalyticWalkerParams has "
                                 f"{sorted(known)}")
            try:
                if self.planar:
                    return AnalyticWalkerParams.planar_garcia(**params)
                return AnalyticWalkerParams(**params)
            except ParameterError as err:
                raise ParameterError(f"params: {err}") from None
        if not isinstance(params, AnalyticWalkerParams):
            raise TypeError(f"params must be an AnalyticWalkerParams, a dict or None, got "
                            f"{type(params).__name__}")
        if bool(params.planar) != self.planar:
            raise ValueError(f"params.planar = {params.planar} does not match model={self.model!r}")
        return params

    def _parse_heights(self, heights, where: str, retract: bool = True) -> FootHeights:
        """Validate stance-foot heights [m] against the action's physical ranges; a
        retracted pin's height becomes None unless ``retract`` is False."""
        if isinstance(heights, FootHeights):
            toe, arch = heights.toe, heights.arch
        elif isinstance(heights, dict):
            unknown = set(heights) - {"toe", "arch"}
            if unknown:
                raise ValueError(f"{where}: unknown keys {sorted(unknown)} (use 'toe', 'arch')")
            needed = ("toe", "arch") if self.use_arch else ("toe",)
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
        if not self.use_arch and arch is not None:
            raise ValueError(f"{where}: this env has no arch (use_arch=False or planar), "
                             f"got arch={arch!r}")
        # None means retracted (never touches).
        for name, value, (lo, hi) in (("toe", toe, self._toe_range), ("arch", arch, self._arch_range)):
            if value is None:
                continue
            v = value if isinstance(value, numbers.Real) else math.nan
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{where}: {name} height {value!r} m must be finite and in "
                                 f"[{lo}, {hi}] m, or None (retracted)")
        toe_out, arch_out = (self._toe_out, self._arch_out) if retract else (False, not self.use_arch)
        return FootHeights(toe=None if toe is None or toe_out else float(toe),
                           arch=None if arch is None or arch_out else float(arch))

    def _heights_from_action(self, action) -> FootHeights:
        """The swing foot's new heights [m] from an action: each value clipped to [-1, 1]
        and rescaled to its pin's range. Raises ``ValueError`` for a wrong shape, a
        non-real dtype or a non-finite value, before anything changes."""
        a = np.asarray(action)
        if a.shape != self._act_shape or a.dtype.kind not in "fiu":
            raise self._action_error(a)
        vals = [float(v) for v in a.tolist()]  # (Python floats, whatever the dtype)
        if not all(math.isfinite(v) for v in vals):
            raise self._action_error(a)
        toe = None if self._toe_out else _scaled_height(vals[0], *self._pin_maps[0])
        arch = None if self._arch_out else _scaled_height(vals[1], *self._pin_maps[1])
        return FootHeights(toe, arch)

    def action_for_heights(self, toe: float | None, arch: float | None = None) -> np.ndarray:
        """The action (float32, the action space's shape) that sets ``toe`` (and ``arch``)
        [m] on the next landing foot under this env's ``action_mode``: the inverse of the
        action's map, clipped to [-1, 1] (heights beyond the action's reach give its
        nearest end). ``None`` means the top of the pin's range."""
        vals = []
        # (the arch's map is there even when the action has no arch entry)
        for h, (base, gain, _lo, hi) in zip((toe, arch)[:self._act_shape[0]], self._pin_maps,
                                            strict=False):
            h = hi if h is None else _number("height", h, "m")
            vals.append((h - base) / gain)
        return np.clip(np.asarray(vals, dtype=np.float32), -1.0, 1.0)

    def _action_error(self, a: np.ndarray) -> ValueError:
        if a.shape != self._act_shape:
            names = "toe, arch" if self.use_arch else "toe"
            return ValueError(f"action must have shape {self._act_shape} ({names}), "
                              f"got shape {a.shape}")
        if a.dtype.kind not in "fiu":
            return ValueError(f"action must be real numbers (a float or integer array), "
                              f"got dtype {a.dtype}")
        return ValueError(f"action must be finite real numbers, got {a.tolist()}")

    def gait_family(self, heights: FootHeights | None = None):
        """The ``toe_env.analytic.gait.GaitFamily`` of this env's walker on ``heights``
        (default ``nominal_heights``) over ``slope_range``, made once per process, or None
        where it cannot be made. Planar: Newton from Garcia's estimate
        (``gait.cached_family``); 3D: from :data:`GAIT_GUESS_3D`, else the multi-start
        search (``gait.cached_family_from``)."""
        h = self.nominal_heights if heights is None else heights
        lo, hi = self.slope_range
        if not lo < hi:
            return None
        if self.planar:
            return cached_family(self.params, h, lo, hi)
        return cached_family_from(self.params, h, lo, hi, GAIT_GUESS_3D)

    def periodic_gait(self, slope: float | None = None,
                      heights: FootHeights | None = None) -> np.ndarray | None:
        """The post-strike state (6,) [rad, rad/s] of the periodic gait at ``slope`` [rad]
        (default: the episode's) on ``heights`` on every stance (default
        ``nominal_heights``), a new array, or None if none was found: the env's gait family
        within ``slope_range`` (no search), else Newton at this slope
        (``toe_env.analytic.gait.gait_state``, cached)."""
        slope = self._slope if slope is None else float(slope)
        heights = self.nominal_heights if heights is None else heights
        family = self.gait_family(heights)
        if family is not None and family.lo <= slope <= family.hi:
            return family.state(slope)
        return gait_state(self.params, heights, slope)

    @staticmethod
    def _shown(h: float | None, r: tuple[float, float]) -> float:
        """A height as observed [m]: a retracted pin (None) shows as the top of its range."""
        return r[1] if h is None else h

    def _obs(self, state: np.ndarray) -> np.ndarray:
        """Observation from a finite state (6,) and the stance foot's heights now: the
        observed state entries clipped to their bounds, the heights (a retracted pin shows
        as the top of its range) and the slope; with ``observation="deviation"``, each
        minus its reference and divided by its scale."""
        obs = np.empty(self._obs_len)
        n = self._n_state
        if self._sensed:
            state = self.sensed_state(state)
        obs[:n] = np.minimum(np.maximum(state[self._idx], self._state_low), self._state_high)
        h = self._heights
        obs[n] = self._shown(h.toe, self._toe_range)
        if self.use_arch:
            obs[n + 1] = self._shown(h.arch, self._arch_range)
        if self.observe_slope:
            obs[-1] = self._slope
        if self._deviation:
            obs -= self._obs_ref
            obs /= self._obs_scale
        return obs.astype(np.float32)

    def sensed_state(self, state) -> np.ndarray:
        """What the robot's sensors read (6,) for a walker state (6,) [rad, rad/s] on the
        current slope, in :data:`SENSED_NAMES` order (``observation="sensed"``):

        - ``leg_pitch`` [rad]: the stance leg's axis (foot to hip) to the vertical, in the
          sagittal plane, + = hip uphill of the foot: ``atan2(-d_x, d_z)`` of the axis ``d``
          in the world frame; planar: ``theta - slope``.
        - ``hip_angle`` [rad]: ``phi``, the angle between the legs (hip encoder).
        - ``leg_roll`` [rad]: the leg axis out of the sagittal plane, + = hip to the side of
          the stance foot: ``asin(d_y) = asin(sin(alpha) cos(theta))``.
        - ``leg_pitch_rate``, ``hip_rate``, ``leg_roll_rate`` [rad/s]: ``theta_dot`` (the
          stance leg's gyro about its axle), ``phi_dot`` (hip encoder), ``alpha_dot``.
        """
        th, ph, al = float(state[0]), float(state[1]), float(state[2])
        g = self._slope
        dx, dy, dz = -math.sin(th), math.sin(al) * math.cos(th), math.cos(al) * math.cos(th)
        # (slope frame -> world frame: a rotation by the slope about the lateral axis)
        wx = dx * math.cos(g) + dz * math.sin(g)
        wz = -dx * math.sin(g) + dz * math.cos(g)
        return np.array([math.atan2(-wx, wz), ph, math.asin(max(-1.0, min(1.0, dy))),
                         state[3], state[4], state[5]], dtype=float)

    def physical_observation(self, obs) -> np.ndarray:
        """An observation of this env in absolute units (float64, the same entries,
        ``observation_structure`` and ``OBS_UNITS``): the inverse of the deviation form's
        scaling (about the current episode's reference), a copy of an absolute one."""
        o = np.asarray(obs, dtype=float).reshape(-1)
        if o.shape != (self._obs_len,):
            raise ValueError(f"obs must have {self._obs_len} entries, got shape {o.shape}")
        return o * self._obs_scale + self._obs_ref if self._deviation else o.copy()

    @property
    def reference_state(self) -> np.ndarray | None:
        """With ``observation="deviation"``, the episode's gait (6,) the deviation is
        measured from: its post-strike state [rad, rad/s] (its mid-stance state with
        ``decision="mid_stance"``); None with ``observation="absolute"``."""
        return None if self._reference is None else self._reference.copy()

    def _push(self) -> tuple[float, float]:
        """Maybe push the hip (``dynamics.apply_hip_push``); returns the hip velocity
        change (forward, lateral) [m/s]."""
        if self.push_prob <= 0.0 or self.np_random.random() >= self.push_prob:
            return _NO_PUSH
        dv = self.np_random.normal(0.0, self.push_std, size=2)
        if self.planar:
            dv[1] = 0.0
        assert self._walker is not None  # (pushes happen in step(), after reset() made it)
        new = dyn.apply_hip_push(self._state, self._walker.par, float(dv[0]), float(dv[1]))
        if np.isfinite(new).all():
            self._state = new
        return (float(dv[0]), float(dv[1]))

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        slope, heights, state = self._reset_options(options) if options else _NO_OPTIONS
        if slope is None:
            slope = float(self.np_random.uniform(*self.slope_range))
        self._slope = slope
        self._stance = 0
        self._plan = None if self.slope_course is None else \
            self.slope_course.plan(slope, self.slope_range, self.np_random)
        if self._walker is None:
            self._walker = AnalyticWalker(self.params, slope)
        elif self._walker.slope != slope:
            self._walker.set_slope(slope)
        gait_heights = heights  # the heights the start's gait walks on
        if heights is None:
            heights, gait_heights = self.init_heights, self.nominal_heights
        self._heights = heights

        self._target = self.periodic_gait(slope, heights) if self._tracks_gait else None
        if self._mid:
            self.mid_stance_theta = self._episode_mid_theta(slope)
        self._reference = self._episode_reference(slope)
        if state is not None:
            source = "options"
        else:
            source = self.initial_state
            if source == "gait":
                state = self.periodic_gait(slope, gait_heights)
                if state is None:
                    source = "paper_fallback"
            if state is None:
                state = self._paper_state.copy()
            if self._has_noise:
                state = state + self.np_random.normal(0.0, 1.0, size=6) * self.init_noise
                lim = 0.5 * math.pi - 1e-3
                state[0] = np.clip(state[0], -lim, lim)
                state[2] = np.clip(state[2], -lim, lim)
        self._state = state
        self._fallen = False
        if self._record:  # what render() draws before the first step
            self._last_result, self._last_start, self._last_heights = None, state, heights
        info = {"slope": slope, "toe_height": heights.toe, "arch_height": heights.arch,
                "initial_state_source": source, "target_gait": self._target is not None}
        if self._mid:
            state = self._simulate_to_decision()
            info["at_mid_stance"] = self._pending is not None and self._pending.mid_state is not None
        if self._human:
            self.render()
        return self._obs(state), info

    def _episode_reference(self, slope: float) -> np.ndarray | None:
        """With ``observation="deviation"``: the gait of the episode's slope on the nominal
        heights (post-strike, or at mid-stance for ``decision="mid_stance"`` where the gait
        has one), set as the
        observation's reference state; ``ValueError`` if no gait exists (the deviation
        would be undefined). None otherwise."""
        if not self._deviation:
            return None
        ref = self.periodic_gait(slope, self.nominal_heights)
        if ref is not None and self._mid:
            assert self._walker is not None  # (reset() moved it to this slope)
            mid = self._walker.step(ref, self.nominal_heights,
                                    theta_mid=self.mid_stance_theta).mid_state
            if mid is None or not np.isfinite(mid).all():
                raise ValueError(f"decision='mid_stance': the gait at slope {slope!r} rad "
                                 f"never has theta falling through mid_stance_theta = "
                                 f"{self.mid_stance_theta!r} rad (its stance starts at "
                                 f"theta = {ref[0]!r} rad)")
            ref = mid
        if ref is None:
            raise ValueError(f"observation='deviation': no gait of {self.params} on "
                             f"{self.nominal_heights} at slope {slope!r} rad to measure "
                             "the deviation from; use observation='absolute'")
        self._obs_ref[:self._n_state] = ref[self._idx]
        return ref

    def _episode_mid_theta(self, slope: float) -> float:
        """``mid_stance_theta`` [rad] of an episode on ``slope`` [rad]: where the env walks
        about a gait (``initial_state="gait"`` or ``observation="deviation"``), the nominal
        gait's theta halfway through its step time (``control.mid_stance_theta``; within
        the gait family's slopes, interpolated linearly between its nodes), else 0 (the hip
        over the stance foot), as also where no gait is found."""
        if self.initial_state != "gait" and not self._deviation:
            return 0.0
        family = self.gait_family()
        if family is not None and family.lo <= slope <= family.hi:
            return float(np.interp(slope, family.nodes, _family_mid_thetas(family)))
        gait = self.periodic_gait(slope, self.nominal_heights)
        if gait is None:
            return 0.0
        assert self._walker is not None  # (reset() moved it to this slope)
        return mid_stance_theta(self._walker, gait, self.nominal_heights)

    def _reset_options(self, options: dict):
        """The validated (slope [rad], heights, state) of ``reset``'s options, None for
        each one not given."""
        if not _RESET_OPTIONS.issuperset(options):
            unknown = [k for k in options if k not in _RESET_OPTIONS]
            raise ValueError(f"reset options: unknown keys {sorted(unknown)} "
                             "(use 'slope', 'state', 'heights')")
        slope = heights = state = None
        if "slope" in options:
            slope = _number("options['slope']", options["slope"], "rad")
            if not abs(slope) < SLOPE_LIMIT:
                raise ValueError(f"options['slope'] = {options['slope']!r} rad must be finite and "
                                 f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
        if "heights" in options:
            heights = self._parse_heights(options["heights"], "options['heights']")
        if "state" in options:
            try:
                st = np.asarray(options["state"], dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"options['state'] must be {len(self._idx)} numbers (rad, "
                                 f"rad/s), got {options['state']!r}") from None
            if self.planar and st.shape == (4,):
                full = np.zeros(6)
                full[self._idx] = st
                st = full
            try:
                state = validate_state(st, self.params).copy()
            except ParameterError as err:
                raise ValueError(f"options['state']: {err}") from None
        return slope, heights, state

    def _simulate_to_decision(self) -> np.ndarray:
        """Mid-stance decisions: simulate the stance that starts now (its heights are set),
        keep it pending, and return the state at its mid-stance (theta falling through
        ``mid_stance_theta``, the swing foot in the air). A stance that falls before
        mid-stance returns its start state; the next ``step`` then reports the fall
        whatever the action. A stance that reaches its heel strike without a mid-stance
        (it starts with theta already below ``mid_stance_theta``) also returns its start
        state, and ``info["at_mid_stance"]`` is False."""
        assert self._walker is not None  # (called from reset() and step(), after the walker)
        res = self._walker.step(self._state, self._heights, record=self._record,
                                theta_mid=self.mid_stance_theta)
        self._pending = res
        if res.mid_state is not None and math.isfinite(float(res.mid_state.sum())):
            return res.mid_state
        return self._state

    def step(self, action):
        if self._fallen:  # also before the first reset
            raise RuntimeError("call reset() before step()" if self._walker is None else
                               "the walker has fallen (terminated=True): call reset()")
        new_heights = self._heights_from_action(action)  # (a bad action changes nothing)
        stance = self._heights
        if self._mid:
            # The stance was simulated up to and past this decision point already; the
            # action only sets the heights of the foot that lands at its end.
            start, res, push = self._state, self._pending, _NO_PUSH
        else:
            push = self._push()
            start = self._state  # after the push
            res = self._walker.step(start, stance, record=self._record)
        if self._record:  # what render() draws
            self._last_result, self._last_start, self._last_heights = res, start, stance
        finite = all(map(math.isfinite, res.state.tolist()))
        if finite:
            self._state = res.state
        heel = finite and not res.fell  # the step ended in a heel strike
        reason = None if heel else (res.fall_reason if res.fell else "non_finite_state")
        terminated = not heel
        duration = res.duration if math.isfinite(res.duration) else 0.0
        energy = res.energy_lost if math.isfinite(res.energy_lost) else 0.0
        length = speed = 0.0
        obs = None
        if heel:
            self._heights = new_heights
            if self._plan is not None:
                self._follow_course()
            length = res.step_length
            if duration > 0.0:
                speed = length / duration
            if self._mid:
                push = self._push()
                obs = self._obs(self._simulate_to_decision())
                if self._pending.fell and self._pending.mid_state is None:
                    # falls before the next decision point: this env step ends the episode
                    terminated, reason = True, self._pending.fall_reason
        if obs is None:
            obs = self._obs(self._state)
        if terminated:
            self._fallen = True
        parts = self.reward_mode.parts(StepRecord(
            fell=terminated, speed=speed, completed=heel,
            tracking_error=self._tracking_error() if heel else None))
        info = {
            "step_time": duration,
            "step_length": length,
            "speed": speed,
            "energy_lost": energy,
            "contacts": res.contacts,
            "toe_height": self._heights.toe,
            "arch_height": self._heights.arch,
            "n_nonlift": res.n_nonlift,
            "slope": self._slope,
            "fall_reason": reason,
            "push": push,
            "target_gait": self._target is not None,
            **parts,
        }
        if self._mid:  # (the observation is the next stance's state at its mid-stance)
            info["at_mid_stance"] = bool(heel and self._pending.mid_state is not None)
        if self._human:
            self.render()
        return obs, sum(parts.values()), terminated, False, info

    def _follow_course(self) -> None:
        """Slope courses, at a heel strike: put the walker on the slope of the stance that
        starts now. The walker's pose and velocities are kept in the world: ``theta`` is
        re-expressed in the new slope's frame (``theta += new - old``; ``phi`` and the rates
        are kept), so its energy is continuous (docs/env.md, "Slope courses")."""
        assert self._plan is not None and self._walker is not None  # (step(), after reset())
        self._stance += 1
        new = self._plan.slope(self._stance)
        if new != self._slope:
            state = self._state.copy()
            state[0] += new - self._slope
            self._state = state
            self._walker.set_slope(new)
            self._slope = new
            if self._mid:  # (the coming stance's mid-stance is that of the new slope)
                self.mid_stance_theta = self._episode_mid_theta(new)

    def _tracking_error(self) -> float | None:
        """The squared distance of the state to the target gait's (angles in rad, rates in
        the time unit sqrt(l/g); planar: the 4 planar components), None without a target."""
        if self._target is None:
            return None
        d = (self._state - self._target)[self._idx]
        d[len(self._idx) // 2:] *= self._time_unit
        return float(d @ d)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to the constructor")
            return None
        from .rendering import WalkerRenderer, walker_points

        if self._renderer is None:
            self._renderer = WalkerRenderer(self.render_mode, self.width, self.height)
        walker = self._walker if self._walker is not None else AnalyticWalker(self.params, self._slope)
        heights = self._last_heights if self._last_heights is not None else self._heights
        offsets = walker.offsets(heights)
        res = self._last_result
        frames = []
        if res is not None and res.trajectory is not None and len(res.trajectory.t) > 0:
            tr = res.trajectory
            picks = np.unique(np.linspace(0, len(tr.t) - 1, 5).astype(int))
            for i in picks:
                frames.append(walker_points(tr.y[i], walker.par, tr.pivot[i],
                                            tr.pivot_world[i], offsets))
            hip = np.array([walker_points(tr.y[i], walker.par, tr.pivot[i], tr.pivot_world[i],
                                          offsets)["hip"]
                            for i in range(0, len(tr.t), max(1, len(tr.t) // 60))])
            outcome = "fell: " + str(res.fall_reason) if res.fell else "walking"
            title = (f"step: {res.duration:.2f} s, {outcome}"
                     f", contacts {','.join(res.contacts) or '-'}")
        else:
            start = self._last_start if self._last_start is not None else self._state
            frames.append(walker_points(start, walker.par, np.zeros(3), np.zeros(3), offsets))
            hip = frames[-1]["hip"][None, :]
            title = "start"
        title += f", slope {math.degrees(self._slope):.2f} deg"
        return self._renderer.draw(frames, hip, self._slope, title)

    def height_ranges(self) -> tuple[tuple[float, float], tuple[float, float] | None]:
        """Physical ranges [m] the action maps to: (toe, arch), arch None without it."""
        return self._toe_range, (self._arch_range if self.use_arch else None)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
