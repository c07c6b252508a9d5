"""Gymnasium env over the analytic walker: one env step is one walking step.

:class:`ToeWalkerEnv` is the generic env loop (:class:`~toe_env.envs.base.WalkerEnv`)
over three parts: the plant :class:`~toe_env.envs.analytic_plant.AnalyticPlant` (one
:class:`toe_env.analytic.AnalyticWalker`, the slope, start, pushes, slope course and the
decision point, drawn from the env's own ``np_random``), the interface
:class:`~toe_env.envs.analytic_interface.AnalyticInterface` (the action's map to heights,
the observation's form and the spaces) and a reward mode of
:mod:`toe_env.envs.vocabulary` (the reward modes, part names and fall codes both envs
share). Its arguments are checked, and the rules that tie them together kept, in
:mod:`toe_env.envs.analytic_config`. The physics lives in :mod:`toe_env.analytic`. See
:class:`ToeWalkerEnv` and ``docs/env.md``.
"""

from __future__ import annotations

from typing import Any

from gymnasium.utils import EzPickle

from toe_env.analytic import AnalyticWalkerParams

from .analytic_config import (
    ACTION_MODES,
    DECISIONS,
    DEFAULT_HEIGHT_SCALE,
    DEFAULT_RELATIVE_RANGE,
    DEFAULT_SLOPE_RANGE_3D,
    DEFAULT_SLOPE_RANGE_PLANAR,
    DEFAULT_STATE_SCALE,
    INITIAL_STATES,
    MODELS,
    OBSERVATIONS,
    SLOPE_LIMIT,
    make_config,
)
from .analytic_interface import OBS_UNITS, SENSED_NAMES, STATE_NAMES, AnalyticInterface
from .analytic_plant import GAIT_GUESS_3D, AnalyticPlant
from .base import WalkerEnv, delegate, delegate_settable
from .course import SlopeCourse

__all__ = ["ACTION_MODES", "DECISIONS", "DEFAULT_HEIGHT_SCALE", "DEFAULT_RELATIVE_RANGE",
           "DEFAULT_SLOPE_RANGE_3D", "DEFAULT_SLOPE_RANGE_PLANAR", "DEFAULT_STATE_SCALE",
           "GAIT_GUESS_3D", "INITIAL_STATES", "MODELS", "OBSERVATIONS", "OBS_UNITS",
           "SENSED_NAMES", "SLOPE_LIMIT", "STATE_NAMES", "ToeWalkerEnv"]


class ToeWalkerEnv(WalkerEnv, EzPickle):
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

    The registered variants (``toe_env/tasks.py``; the planar ones also as a slope course):

    | id                    | model    | action           | note                         |
    |-----------------------|----------|------------------|------------------------------|
    | `ToeWalker-v1`        | `"3d"`   | toe, arch (relative) | the project's extension  |
    | `ToeWalkerToeOnly-v1` | `"3d"`   | toe (relative; arch off) | the paper's configuration |
    | `ToeWalkerRobust-v1`  | `"3d"`   | toe (relative; arch off) | ToeOnly, a real walker's errors |
    | `ToeWalkerPlanar-v1`  | `"planar"` | toe            | sagittal limit (Garcia 1998) |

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

    ``Box(float32)`` of shape ``(9,)`` for ``ToeWalker-v1``, ``(8,)`` for
    ``ToeWalkerToeOnly-v1`` and ``(6,)`` for ``ToeWalkerPlanar-v1`` (one less each with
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
    :mod:`toe_env.envs.vocabulary`, shared with ``TreadmillWalker-v1``; the env's mode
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
    Noise on the angles lifts or sinks the swing foot off the ground at the start. Any
    ``init_noise`` is accepted: a large one (0.3 and more) starts many episodes far off
    any gait, even lying on the ground, and they end in falls (``info["fall_reason"]``,
    below), never in an error from ``step()``.

    The stance foot's heights at the start are ``init_heights`` (default: the paper's toe
    ``h_t = 0.00894`` m for the 3D model, with the arch at mid-range 0.025 m for
    ``use_arch``; the top of the toe range, 0.06 m, out of reach of Garcia's gait, for the
    planar model).

    ``reset(options=...)`` takes a dict (anything else: ``TypeError``) of ``"slope"``
    [rad], ``"state"`` (6 values, or 4 for the planar model) and ``"heights"`` (``{"toe":
    m, "arch": m}`` or a sequence); these replace the drawn values exactly (no noise) and
    are validated (``ValueError`` naming the entry): a state's theta and alpha in (-pi/2,
    pi/2), phi in [-pi, pi] and its rates within +-``rate_bound``, as observed.

    ## Retracted pins

    ``retracted=("toe",)`` (and/or ``"arch"``) retracts that pin on every foot whatever
    the action: the baseline "no toe at all". ``init_heights`` and ``options["heights"]``
    also take ``None`` for a retracted pin. A retracted pin shows in the observation as
    the top of its range and as ``math.inf`` in ``info``.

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

    ## Robustness

    What a real walker gets wrong (:mod:`toe_env.envs.robustness`), each off by default
    and drawn from the env's ``np_random`` (nothing is drawn while off):

    - ``params_error``: a dict of walker lengths (``"l"`` leg length, ``"k"`` half hip
      width, ``"l_fx"`` toe length, i.e. where the toe tip sits, ``"w"`` arch offset) to
      half-widths [m]. At each reset the physics' walker (``plant.true_params``) is
      ``params`` with each of them moved by a uniform draw in +-its half-width; ``params``
      stays the nominal walker the model-based members (``periodic_gait``, the gait
      family, the start, ``mid_stance_theta``, the deviation's reference) and a controller
      know. The hip mass is not drawn: with massless feet the motion does not depend on it.
    - ``slope_error`` [rad]: the true slope (``plant.true_slope``) is the drawn (nominal)
      slope plus a uniform draw in +-``slope_error``. The nominal slope is the one
      observed, in ``info["slope"]`` and ``env.unwrapped.slope``; the walker walks on the
      true one, and the sensed IMU angles are measured against its gravity.
    - ``servo_rate`` [m/s] and ``servo_error`` [m]: the pin height reached on landing is
      the commanded one plus Gaussian noise of std ``servo_error`` (clipped to the pin's
      range), then moved at most ``servo_rate`` times the time from the decision to the
      landing [s] from the height that foot had before. The observation shows the
      commanded heights (``info["toe_command"]``); the physics, and ``info["toe_height"]``,
      the reached ones.
    - ``sensor_noise`` (a scalar or one value per state entry, rad and rad/s): Gaussian
      noise added to the observed state entries at each decision (with
      ``observation="sensed"``, to the sensors' readings), before their clipping.
    - ``sensor_delay``: whole decisions between a reading and its observation: with 1,
      each step returns the observation of the previous decision (the reset's, and the
      first step's, are the reset's reading).

    ``info["walker_params"]`` (``l``, ``k``, ``l_fx``, ``w`` [m]) and
    ``info["true_slope"]`` [rad] name the episode's drawn walker and slope, at reset and
    at every step. The ranges ``ToeWalkerRobust-v1`` draws, and why, are on its page
    (``docs/envs/ToeWalkerRobust-v1.md``, from ``toe_env/tasks.py``).

    ## Episode End

    - Termination: a fall (``docs/model.md``: the hip drops below half the leg length,
      the stance angle or the roll leaves its limits, no heel strike within
      ``max_step_time``, or an integration failure or non-finite state).
      ``info["fall_reason"]`` names it: ``"hip_low"``, ``"theta_limit"``,
      ``"alpha_limit"``, ``"no_heel_strike"``, ``"integration_failure"`` or
      ``"non_finite_state"`` (codes of ``vocabulary.FALL_CODES``). A heel strike that
      leaves the new stance angle outside (-pi/2, pi/2) (far off any gait, e.g. after a
      start with a large ``init_noise``, the swing leg can swing round a whole turn
      before it strikes) is a fall too, ``"theta_limit"`` (``"alpha_limit"`` for the
      roll): ``analytic_plant.limit_passed``.
    - Truncation: only by the registered step limit (``max_episode_steps``: 1,000 for every
      analytic id, through Gymnasium's ``TimeLimit``); the env itself never
      truncates.

    ## Info

    ``step_time`` [s], ``step_length`` [m] (down-slope heel-to-heel; 0 at a fall),
    ``speed`` [m/s], ``energy_lost`` [J], ``contacts`` (tuple, subset of "toe", "arch",
    in order), ``toe_height`` / ``arch_height`` [m] now on the stance foot (``inf`` when
    retracted; reached), ``toe_command`` / ``arch_command`` [m] (as commanded, ``inf``
    when retracted), ``walker_params`` (dict, [m]) and ``true_slope`` [rad] (see
    "Robustness"), ``n_nonlift`` (pivot switches where the old pivot would not lift),
    ``slope`` [rad] (of the stance that starts), ``fall_reason`` (a fall code, ``""``
    while walking), ``push`` [m/s], the ``reward_<part>`` entries and ``target_gait``.
    The reset's ``info`` has ``slope``, the heights and commands, ``walker_params``,
    ``true_slope``, ``initial_state_source`` (str), ``target_gait`` (and, with
    ``decision="mid_stance"``, ``at_mid_stance``).

    Each entry keeps one type at every reset and step (what a reader that takes its
    format from the first ``info``, such as TorchRL's, needs): ``numpy.float64`` for the
    top-level numbers (a subclass of Python's ``float``, whose ``dtype`` TorchRL's
    reader needs): those in units above and the reward parts, ``int`` for ``n_nonlift``,
    ``bool`` for ``target_gait`` and ``at_mid_stance``, ``str`` for ``fall_reason``, a
    dict of floats for ``walker_params``, and tuples of ``str`` (``contacts``) or of two
    floats (``push``).

    ## Arguments

    ```python
    gymnasium.make("toe_env:ToeWalker-v1", reward="speed", target_speed=0.8)
    ```

    | Argument        | Default                   | Description |
    |-----------------|---------------------------|-------------|
    | `model`         | `"3d"`                    | `"3d"` or `"planar"` (sagittal, k = 0, no roll) |
    | `use_arch`      | `None`                    | arch height in the action: 3D only, default there (2) |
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
    | `params_error`  | `None`                    | {field: half-width [m]} of the walker's drawn lengths |
    | `slope_error`   | `0.0`                     | [rad] half-width of the true slope's drawn error |
    | `servo_rate`    | `None`                    | [m/s] fastest pin height change (None: no bound) |
    | `servo_error`   | `0.0`                     | [m] std of the reached height about the command |
    | `sensor_noise`  | `0.0`                     | [rad, rad/s] std of the observed state's noise |
    | `sensor_delay`  | `0`                       | decisions between a reading and its observation |
    | `render_mode`   | `None`                    | `"rgb_array"` or `"human"` |
    | `width`, `height` | `640`, `360`            | frame size [px] |

    (1) For the planar model a dict's fields go on top of
    `AnalyticWalkerParams.planar_garcia()`. (2) None: True in 3D, False on the planar model,
    which has no arch; `use_arch=True` there raises `ValueError`.

    ## Version History

    - v0: first version; the 3D ids then start on their gait, with relative actions,
      deviation observations and a 1,000-step limit (the absolute forms are options).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 1}
    """One frame per walking step; a step takes about 1 s of simulated time."""

    def __init__(
        self,
        model: str = "3d",
        use_arch: bool | None = None,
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
        params_error: dict | None = None,
        slope_error: float = 0.0,
        servo_rate: float | None = None,
        servo_error: float = 0.0,
        sensor_noise: float | Any = 0.0,
        sensor_delay: int = 0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 360,
    ):
        kwargs: dict[str, Any] = dict(
            model=model, use_arch=use_arch, params=params, slope_range=slope_range,
            slope_course=slope_course, initial_state=initial_state, init_noise=init_noise,
            init_heights=init_heights, observe_slope=observe_slope, reward=reward,
            fall_penalty=fall_penalty, tracking_weight=tracking_weight,
            target_speed=target_speed, speed_weight=speed_weight, push_prob=push_prob,
            push_std=push_std, rate_bound=rate_bound, retracted=retracted, decision=decision,
            action_mode=action_mode, relative_range=relative_range, observation=observation,
            state_scale=state_scale, height_scale=height_scale, params_error=params_error,
            slope_error=slope_error, servo_rate=servo_rate, servo_error=servo_error,
            sensor_noise=sensor_noise, sensor_delay=sensor_delay, render_mode=render_mode,
            width=width, height=height)
        # Pickles as its constructor arguments; a copy made mid-episode replays the
        # episode and goes on from the original's state (toe_env/envs/base.py).
        EzPickle.__init__(self, **kwargs)
        #: The checked settings (:class:`~toe_env.envs.analytic_config.ToeWalkerConfig`).
        self.config = make_config(**kwargs)
        plant = AnalyticPlant(self.config)
        self._compose(plant, AnalyticInterface(self.config, plant), self.config.reward_mode)
        #: The reward mode (:mod:`toe_env.envs.vocabulary`): ``parts(step)`` by name.
        self.reward_mode = self.config.reward_mode
        self.render_mode = self.config.render_mode
        self.width, self.height = self.config.width, self.config.height

    #: The disturbance curriculum sets these between episodes: a copy takes them over.
    copied_settings = ("init_noise", "push_std")

    # Thin views of the plant's and the interface's public members, kept while agents
    # read them through ``env.unwrapped``; new code reads ``plant`` and ``interface``.
    # (The disturbance curriculum sets init_noise and push_std, so those two write through.)
    model = delegate("plant", "model")
    planar = delegate("plant", "planar")
    use_arch = delegate("plant", "use_arch")
    params = delegate("plant", "params")
    slope = delegate("plant", "slope")
    slope_range = delegate("plant", "slope_range")
    slope_course = delegate("plant", "slope_course")
    initial_state = delegate("plant", "initial_state")
    init_noise = delegate_settable("plant", "init_noise")
    init_heights = delegate("plant", "init_heights")
    nominal_heights = delegate("plant", "nominal_heights")
    retracted = delegate("plant", "retracted")
    decision = delegate("plant", "decision")
    mid_stance_theta = delegate("plant", "mid_stance_theta")
    push_prob = delegate("plant", "push_prob")
    push_std = delegate_settable("plant", "push_std")
    periodic_gait = delegate("plant", "periodic_gait")
    gait_family = delegate("plant", "gait_family")
    action_mode = delegate("interface", "action_mode")
    relative_range = delegate("interface", "relative_range")
    observation = delegate("interface", "observation")
    observe_slope = delegate("interface", "observe_slope")
    state_scale = delegate("interface", "state_scale")
    height_scale = delegate("interface", "height_scale")
    rate_bound = delegate("interface", "rate_bound")
    observation_structure = delegate("interface", "observation_structure")
    reference_state = delegate("interface", "reference_state")
    height_ranges = delegate("interface", "height_ranges")
    action_for_heights = delegate("interface", "action_for_heights")
    physical_observation = delegate("interface", "physical_observation")
    sensed_state = delegate("interface", "sensed_state")
