"""Gymnasium env: the kneed passive walker of the seed paper's section V, in PyBullet.

:class:`TreadmillWalkerEnv` is the generic env loop (:class:`~toe_env.envs.base.WalkerEnv`)
over three parts, built as the analytic env is: the plant
:class:`~toe_env.envs.treadmill_plant.TreadmillPlant` (one
:class:`toe_env.bullet.walk.TreadmillWalk` and the episode's draws from the env's own
``np_random``), the interface :class:`~toe_env.envs.treadmill_interface.TreadmillInterface`
(the action's map to pin heights, the observation and the spaces) and a reward mode of
:mod:`toe_env.envs.vocabulary`. Its arguments are checked in
:mod:`toe_env.envs.treadmill_config`; all physics lives in :mod:`toe_env.bullet`.
"""

from __future__ import annotations

from typing import Any

from gymnasium.utils import EzPickle

from toe_env.bullet.params import BulletWalkerParams, SimParams, TreadmillParams
from toe_env.bullet.tuned import TUNED_PINS
from toe_env.bullet.walker import LaunchState

from .base import WalkerEnv, delegate, delegate_settable
from .treadmill_config import (
    BELT_SPEED_LIMIT,
    DEFAULT_RELATIVE_RANGE,
    MAX_FRAME_SIZE,
    MAX_STEP_TIME_LIMIT,
    REWARD_MODES,
    SLOPE_RANGE,
    SLOPE_RANGE_DEG,
    make_config,
)
from .treadmill_interface import OBS_NAMES, OBS_UNITS, TreadmillInterface
from .treadmill_plant import CONTACT_KINDS, RESET_OPTIONS, TreadmillPlant, contact_kinds

__all__ = ["BELT_SPEED_LIMIT", "CONTACT_KINDS", "MAX_FRAME_SIZE", "MAX_STEP_TIME_LIMIT",
           "OBS_NAMES", "OBS_UNITS", "RESET_OPTIONS", "REWARD_MODES", "SLOPE_RANGE",
           "SLOPE_RANGE_DEG", "TreadmillWalkerEnv", "contact_kinds"]


class TreadmillWalkerEnv(WalkerEnv, EzPickle):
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

    ``Box(-1, 1, (2,), float32)``: the pin heights (toe, arch) of the foot that just left
    the belt (the new swing foot). They take effect while that foot is in the air and are
    held from the moment it touches the belt. Values are clipped to [-1, 1]; the map to
    heights [m] is ``action_mode``'s:

    - ``"absolute"`` (class default): linearly onto each pin's travel, -1 flush (0 m), +1
      retracted (``toe_travel``, ``arch_travel``: 0.02 m).
    - ``"relative"`` (``TreadmillWalker-v1``): ``h = NOMINAL_PINS + a * relative_range``,
      clipped to the travel; action 0 is the hand-tuned pins
      (:data:`toe_env.envs.treadmill_config.NOMINAL_PINS`, toe 0.8 mm, arch flush) and the
      default ``relative_range`` is the whole travel (0.02 m), so -1 is still flush and +1
      retracted. A fresh policy, whose mean action is 0, starts on the tuned pins instead
      of mid-travel (10 mm), which walks a third as far on ``TreadmillWalker-v1`` (action
      0 held on held-out launches 1,000,000-1,000,004: 34.8 mean steps absolute, 107.6
      relative).

    | Num | Action | Min | Max | Unit after mapping |
    |-----|--------|-----|-----|--------------------|
    | 0 | toe pin height above the sole plane | -1 (0 m) | 1 (``toe_travel``, retracted) | m |
    | 1 | arch pin height above the sole plane | -1 (0 m) | 1 (``arch_travel``, retracted) | m |

    ``env.unwrapped.interface.action_for_heights(toe, arch)`` gives the action for heights
    [m] under either form.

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

    ## Disturbances

    ``lateral_push_std`` > 0 [m/s]: right after the launch and after every heel strike the
    hip axle gets a sideways push, ``N(0, lateral_push_std^2)`` m/s added to its velocity
    along y (to the walker's left; the legs move with it through their joints), drawn
    from the env's ``np_random``. It acts before the observation, which shows it, and
    the stance just begun meets it on the pins set one decision earlier: the lean the
    paper's pins are there to brake. ``info["lateral_push"]`` is the push [m/s] applied
    after that step (0.0 if none). ``TreadmillWalker-v1`` has 0.03 m/s (docs/bullet.md,
    "Headroom": with these pushes per-swing heights beat the best fixed pins, without
    them not).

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
    Truncated only by the registered ``max_episode_steps`` (300 for ``TreadmillWalker-v1``).

    ## Lifecycle

    As in the analytic env, ``step()`` before the first ``reset()`` raises
    ``RuntimeError("call reset() before step()")``, and after a fall ``RuntimeError("the
    walker has fallen (terminated=True): call reset()")``; after ``close()``, ``step``,
    ``reset`` and ``render`` raise ``RuntimeError`` ("the env is closed"). The env pickles
    (and deep-copies) through its constructor arguments (``gymnasium.utils.EzPickle``):
    the copy has its own PyBullet client and a new world, and a copy made mid-episode
    replays the episode there (the same reset, the same heights), so it goes on from the
    original's state bit for bit (:mod:`toe_env.envs.base`, "Copies go on"). Changes made
    to the physics outside ``step`` (e.g. a push through ``plant.walk``) are not replayed.

    ## Info

    ``step_time`` [s], ``step_length`` [m] (between footprints, along the belt), ``speed``
    [m/s] (relative to the belt), ``toe_height``/``arch_height`` [m] now on the stance foot,
    ``contacts`` (tuple of the pin kinds that touched the belt this step, a subset of
    ``("toe", "arch")`` in that order, either foot: the analytic env's vocabulary),
    ``contact_pins`` (the same contacts by link, e.g. ``("left_toe_pin",)``, sorted),
    ``fall_reason`` (a fall code, ``""`` while walking),
    ``stance`` ("left"/"right"), ``belt_speed`` [m/s], ``scuffs``, ``time`` [s], ``slope``
    [rad], ``lateral_push`` [m/s] (Disturbances), ``touch_angles`` (per pin kind that
    touched in the step, the body's (roll, pitch) [rad] at its first touch, as in the
    observation: whether the pin catches a lean or bears weight), and the
    ``reward_<part>`` terms. The reset's ``info`` has the same entries but the reward
    parts (no step yet: zeros, empty tuples and dict, ``""``).

    Each entry keeps one type at every reset and step (what a reader that takes its
    format from the first ``info``, such as TorchRL's, needs): ``numpy.float64`` for the
    top-level numbers (a subclass of Python's ``float``, whose ``dtype`` TorchRL's
    reader needs): those in units above and the reward parts, ``int`` for ``scuffs``,
    ``str`` for ``fall_reason`` and ``stance``, tuples of ``str`` (``contacts``,
    ``contact_pins``) and a dict of (float, float) tuples (``touch_angles``).

    ## Arguments

    Every argument is checked at construction (``ValueError`` or, for a wrong type,
    ``TypeError``, naming it), before a physics client exists.

    | argument | default | meaning |
    |---|---|---|
    | ``render_mode`` | None | "rgb_array" (a following camera) or "human" (GUI; headless without display) |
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
    | ``action_mode`` | "absolute" | "absolute" or "relative" (see Action Space) |
    | ``relative_range`` | 0.02 | a relative action's step per unit [m], in (0, 1] |
    | ``lateral_push_std`` | 0 | sideways hip push after launch and strikes [m/s], in [0, 1] (Disturbances) |
    | ``max_step_time`` | 1.5 | a step longer than this is a fall [s], in (0, 60] |
    | ``width``, ``height`` | 320, 240 | rgb_array frame size [px], whole numbers in [1, 4096] |

    ## Version History

    * v1: the id draws its launch (``launch_noise`` 0.05) and a sideways hip push after
      each strike (``lateral_push_std`` 0.03 m/s) from the seed, and acts relative to the
      tuned pins (``action_mode="relative"``); the constructor's defaults are unchanged
      (absolute action, no randomisation), see :mod:`toe_env.tasks`.
    * v0: initial version; reward parts, fall codes, ``slope``, ``slope_range`` and
      ``observation_structure`` shared with the analytic env. Its step limit was raised
      from 50 to 300 steps once the tuned pins walked most noisy launches past 50.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 4}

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
                 lateral_push_std: float = 0.0, action_mode: str = "absolute",
                 relative_range: float = DEFAULT_RELATIVE_RANGE, max_step_time: float = 1.5,
                 width: int = 320, height: int = 240):
        kwargs: dict[str, Any] = dict(
            render_mode=render_mode, slope_deg=slope_deg, belt_speed=belt_speed,
            reward=reward, target_speed=target_speed, speed_weight=speed_weight,
            fall_penalty=fall_penalty, launch=launch, launch_pins=launch_pins,
            walker_params=walker_params, treadmill_params=treadmill_params,
            sim_params=sim_params, slope_range_deg=slope_range_deg,
            belt_speed_range=belt_speed_range, mass_range=mass_range,
            friction_range=friction_range, launch_noise=launch_noise,
            lateral_push_std=lateral_push_std, action_mode=action_mode,
            relative_range=relative_range, max_step_time=max_step_time, width=width,
            height=height)
        EzPickle.__init__(self, **kwargs)
        # Every argument is checked here, before a physics client exists.
        #: The checked settings (:class:`~toe_env.envs.treadmill_config.TreadmillConfig`).
        self.config = make_config(**kwargs)
        plant = TreadmillPlant(self.config)
        self._compose(plant, TreadmillInterface(plant), self.config.reward_fn)
        #: The reward mode's name (``reward``).
        self.reward_mode = self.config.reward
        self.target_speed, self.speed_weight = self.config.target_speed, self.config.speed_weight
        self.fall_penalty = self.config.fall_penalty
        self.render_mode = self.config.render_mode
        self.width, self.height = self.config.width, self.config.height

    # Thin views of the plant's and the interface's public members, kept while agents
    # read them through ``env.unwrapped``; new code reads ``plant`` and ``interface``.
    walk = delegate("plant", "walk")
    slope = delegate("plant", "slope")
    slope_deg = delegate("plant", "slope_deg")
    belt_speed = delegate("plant", "belt_speed")
    ranges = delegate("plant", "ranges")
    slope_range = delegate("plant", "slope_range")
    launch = delegate("plant", "launch")
    launch_pins = delegate("plant", "launch_pins")
    max_step_time = delegate("plant", "max_step_time")
    lateral_push_std = delegate("plant", "lateral_push_std")
    frame_observer = delegate_settable("plant", "frame_observer")
    frame_every = delegate_settable("plant", "frame_every")
    observation_structure = delegate("interface", "observation_structure")
    height_ranges = delegate("interface", "height_ranges")
    action_mode = delegate("interface", "action_mode")
