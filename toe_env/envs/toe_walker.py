"""Gymnasium env over the analytic walker: one env step is one walking step.

The physics (equations of motion, events, impacts, gait search) lives in
:mod:`toe_env.analytic`; this module only maps actions to foot heights, draws the slope,
the initial state and the pushes from the env's own ``np_random``, and builds the
observation, reward and info. Its usual step makes one compiled call for the step and the
observation (``_core.py``); mid-stance decisions and rendering go through ``AnalyticWalker.step``.
See :class:`ToeWalkerEnv` and ``docs/env.md``.
"""

from __future__ import annotations

import functools
import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from toe_env.analytic import (
    PAPER_INITIAL_STATE,
    PAPER_TOE_HEIGHT,
    AnalyticWalker,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    validate_state,
)
from toe_env.analytic import dynamics as dyn
from toe_env.analytic.gait import PLANAR_IDX, Gait, GaitFamily, GaitNotFound, find_gait
from toe_env.analytic.integrator import OUT_SIZE
from toe_env.analytic.simulator import FALL_REASONS, contact_names

from ._core import (
    BAD_ACTION,
    NO_FALL,
    NON_FINITE,
    env_step,
    make_config,
    observe,
    scaled_height,
    set_slope,
)

MODELS = ("3d", "planar")
DECISIONS = ("strike", "mid_stance")
REWARDS = ("steps", "gait_tracking", "speed")
INITIAL_STATES = ("paper", "gait")

#: Default slope ranges [rad]: 1.25 to 1.75 degrees around the paper's 1.5 degrees for the
#: 3D walker; Garcia's stable range for the planar one.
DEFAULT_SLOPE_RANGE_3D = (math.radians(1.25), math.radians(1.75))
DEFAULT_SLOPE_RANGE_PLANAR = (0.004, 0.012)

#: Slopes the physics accepts [rad] (open interval).
SLOPE_LIMIT = 0.5

_GAIT_CACHE_SIZE = 128
_MISSING = object()
_NO_OPTIONS = (None, None, None)
_NO_PUSH = (0.0, 0.0)
_NAN = math.nan
_F32 = np.float32
#: FootHeights from a (toe, arch) tuple, skipping the named tuple's Python-level __new__
#: (half its cost; the result is the same).
_new_heights = tuple.__new__
_RESET_OPTIONS = frozenset(("slope", "state", "heights"))

#: Unit of each observation entry (``ToeWalkerEnv.observation_structure`` names them).
OBS_UNITS: dict[str, str] = {
    "theta": "rad", "phi": "rad", "alpha": "rad",
    "theta_dot": "rad/s", "phi_dot": "rad/s", "alpha_dot": "rad/s",
    "toe_height": "m", "arch_height": "m", "slope": "rad",
}
_STATE_NAMES = ("theta", "phi", "alpha", "theta_dot", "phi_dot", "alpha_dot")


@functools.lru_cache(maxsize=16)
def _gait_family(params: AnalyticWalkerParams, heights: FootHeights, lo: float,
                 hi: float) -> GaitFamily | None:
    """The gaits over a slope range (one family per process for all envs alike), or None
    where they cannot be interpolated (then each slope gets its own Newton search)."""
    try:
        return GaitFamily(params, heights, (lo, hi))
    except (GaitNotFound, ParameterError, np.linalg.LinAlgError):
        return None


class ToeWalkerEnv(gym.Env):
    r"""The seed paper's 3D point-mass passive walker with an unactuated toe (and, as this
    project's extension, a lateral arch pin) whose heights an agent sets step by step.

    ## Description

    A passive dynamic walker (hip point mass, massless feet, legs of length ``l``, hip
    half-width ``k``) walks down a slope of angle :math:`\gamma` with no actuation at all
    (``shared/MODEL.md``). Each foot carries a toe (tip at height ``h_t`` above the sole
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
    | `ToeWalker-v0`        | `"3d"`   | toe, arch        | the project's extension      |
    | `ToeWalkerToeOnly-v0` | `"3d"`   | toe (arch off)   | the paper's configuration    |
    | `ToeWalkerPlanar-v0`  | `"planar"` | toe            | sagittal limit (Garcia 1998) |

    The 3D walker with ``k = 0.5`` m is laterally very unstable (Kuo's lateral
    instability): from the paper's initial state it falls in its second step with any
    fixed heights, so surviving steps is a real control problem. The planar walker starts
    on Garcia's stable period-one gait by default.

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
    numbers are for the default parameters. Without ``use_arch`` the arch is retracted and
    never touches; the planar model has no arch.) A toe of height ``h_t`` touches once the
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

    ## Rewards

    Chosen by ``reward`` and returned by parts in ``info`` (``info["reward_<part>"]``;
    their sum is the reward):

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

    The slope is drawn uniformly from ``slope_range``. The walker state is the paper's
    initial state (theta, phi, alpha, theta_dot, phi_dot, alpha_dot) = (pi/6, pi/3, 0,
    -1.79, -1.79, 1.1) (``initial_state="paper"``, the default for the 3D model) or the
    period-one gait for the slope and the initial heights (``"gait"``, default for the
    planar model). For slopes within ``slope_range`` the gait comes from
    ``toe_env.analytic.gait.GaitFamily``: Newton's gaits at 16 slopes of the range,
    interpolated in the slope and checked to be fixed points to 1e-9 rad and rad/s, made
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

    ## Decision point

    ``decision="strike"`` (default): the observation is the post-strike state and the
    action is taken at the heel strike; it acts one whole stance later, when the foot now
    in the air lands. ``decision="mid_stance"``: the observation is the state at
    mid-stance of the current stance (theta falling through zero; the swing foot is in
    the air there too) and the action sets the heights of the foot that lands at the end
    of this stance: half a step less delay. One env step still completes one heel strike
    and ``info`` describes the step that ended at it. A fall after mid-stance ends the
    next env step whatever its action; a fall before mid-stance ends the current one.

    ## Disturbances

    With probability ``push_prob`` per step, a push on the hip changes the hip's velocity
    by a Gaussian amount of standard deviation ``push_std`` [m/s], forward (down-slope)
    and laterally (3D only), just after the heel strike that starts the step. It is
    applied to the post-strike rates through the hip Jacobian on (theta_dot, alpha_dot)
    (least squares, since the hip cannot move along the stance leg); ``phi_dot`` is kept.
    The push of the step is in ``info["push"]`` ((forward, lateral) m/s, zeros when none).
    The agent does not observe it in advance.

    ## Episode End

    - Termination: a fall (``shared/MODEL.md``: the hip drops below half the leg length,
      the stance angle or the roll leaves its limits, no heel strike within
      ``max_step_time``, or an integration failure or non-finite state).
      ``info["fall_reason"]`` names it.
    - Truncation: only by the registered step limit (``max_episode_steps=100`` through
      Gymnasium's ``TimeLimit``); the env itself never truncates.

    ## Info

    ``step_time`` [s], ``step_length`` [m] (down-slope heel-to-heel; 0 at a fall),
    ``speed`` [m/s], ``energy_lost`` [J], ``contacts`` (tuple, subset of "toe", "arch",
    in order), ``toe_height`` / ``arch_height`` [m] now on the stance foot (``None`` when
    retracted), ``n_nonlift`` (pivot switches where the old pivot would not lift),
    ``slope`` [rad], ``fall_reason`` (``None`` while walking), ``push`` [m/s], the
    ``reward_<part>`` entries and ``target_gait``.

    ## Arguments

    ```python
    gymnasium.make("toe_env:ToeWalker-v0", reward="speed", target_speed=0.8)
    ```

    | Argument        | Default                   | Description |
    |-----------------|---------------------------|-------------|
    | `model`         | `"3d"`                    | `"3d"` or `"planar"` (sagittal, k = 0, no roll) |
    | `use_arch`      | `True`                    | arch height in the action (3D only) |
    | `params`        | `None`                    | `AnalyticWalkerParams` or a dict of its fields (planar: on top of `AnalyticWalkerParams.planar_garcia()`) |
    | `slope_range`   | 1.25-1.75 deg / (0.004, 0.012) rad | slope drawn at reset [rad] |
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
    | `render_mode`   | `None`                    | `"rgb_array"` or `"human"` |
    | `width`, `height` | `640`, `360`            | frame size [px] |

    ## Version History

    - v0: first version (this project's issue 3).
    """

    metadata: ClassVar[dict] = {"render_modes": ["human", "rgb_array"], "render_fps": 1}
    """One frame per walking step; a step takes about 1 s of simulated time."""

    def __init__(
        self,
        model: str = "3d",
        use_arch: bool = True,
        params: AnalyticWalkerParams | dict | None = None,
        slope_range: tuple[float, float] | None = None,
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
        render_mode: str | None = None,
        width: int = 640,
        height: int = 360,
    ):
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        self.model = model
        self.planar = model == "planar"
        self.use_arch = bool(use_arch) and not self.planar
        self.params = self._make_params(params)
        self.observe_slope = bool(observe_slope)

        lo, hi = slope_range if slope_range is not None else (
            DEFAULT_SLOPE_RANGE_PLANAR if self.planar else DEFAULT_SLOPE_RANGE_3D)
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi
                and -SLOPE_LIMIT < lo and hi < SLOPE_LIMIT):
            raise ValueError(f"slope_range = {slope_range!r} rad must be finite, low <= high, "
                             f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
        self.slope_range = (lo, hi)

        if initial_state is None:
            initial_state = "gait" if self.planar else "paper"
        if initial_state not in INITIAL_STATES:
            raise ValueError(f"initial_state must be one of {INITIAL_STATES}, got {initial_state!r}")
        self.initial_state = initial_state

        self._idx = PLANAR_IDX if self.planar else np.arange(6)
        noise = np.broadcast_to(np.asarray(init_noise, dtype=float), (6,)).copy() \
            if np.ndim(init_noise) == 0 else np.asarray(init_noise, dtype=float)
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

        self._toe_range = self.params.toe_height_range()
        self._arch_range = self.params.arch_height_range()
        retracted = tuple(retracted)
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

        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")
        self.reward_mode = reward
        self._extra_key = {"steps": None, "gait_tracking": "reward_tracking",
                           "speed": "reward_speed"}[reward]
        for name, value in (("fall_penalty", fall_penalty), ("tracking_weight", tracking_weight),
                            ("target_speed", target_speed), ("speed_weight", speed_weight),
                            ("push_std", push_std)):
            if not math.isfinite(float(value)):
                raise ValueError(f"{name} must be finite, got {value!r}")
        self.fall_penalty = float(fall_penalty)
        self.tracking_weight = float(tracking_weight)
        self.target_speed = float(target_speed)
        self.speed_weight = float(speed_weight)
        if not 0.0 <= float(push_prob) <= 1.0:
            raise ValueError(f"push_prob must lie in [0, 1], got {push_prob!r}")
        if float(push_std) < 0.0:
            raise ValueError(f"push_std must be >= 0 m/s, got {push_std!r}")
        self.push_prob = float(push_prob)
        self.push_std = float(push_std)

        self._time_unit = math.sqrt(self.params.l / self.params.g)
        self.rate_bound = float(rate_bound) if rate_bound is not None else 20.0 / self._time_unit
        if not (math.isfinite(self.rate_bound) and self.rate_bound > 0):
            raise ValueError(f"rate_bound must be finite and > 0 rad/s, got {rate_bound!r}")

        # Spaces.
        n_act = 2 if self.use_arch else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        state_lo = np.array([-0.5 * math.pi, -math.pi, -0.5 * math.pi,
                             -self.rate_bound, -self.rate_bound, -self.rate_bound])
        low = list(state_lo[self._idx])
        high = list(-state_lo[self._idx])
        low.append(self._toe_range[0])
        high.append(self._toe_range[1])
        if self.use_arch:
            low.append(self._arch_range[0])
            high.append(self._arch_range[1])
        if self.observe_slope:
            low.append(-SLOPE_LIMIT)
            high.append(SLOPE_LIMIT)
        self.observation_space = spaces.Box(np.array(low, dtype=np.float32),
                                            np.array(high, dtype=np.float32), dtype=np.float32)
        names = [_STATE_NAMES[i] for i in self._idx] + ["toe_height"]
        if self.use_arch:
            names.append("arch_height")
        if self.observe_slope:
            names.append("slope")
        self.observation_structure: dict[str, slice] = {
            name: slice(i, i + 1) for i, name in enumerate(names)}
        """Observation entry name -> its slice of the observation (units: ``OBS_UNITS``)."""
        # Per-step constants (the step is plain float arithmetic: at one walking step per
        # env step every microsecond here is ~2% of the step's time; benchmarks/bench_env.py).
        n_state = len(self._idx)
        self._obs_state_bounds = list(zip(
            self.observation_space.low[:n_state].astype(np.float64).tolist(),
            self.observation_space.high[:n_state].astype(np.float64).tolist()))
        self._act_shape = self.action_space.shape
        self._toe_lo = self._toe_range[0]
        self._toe_half = 0.5 * (self._toe_range[1] - self._toe_range[0])
        self._arch_lo = self._arch_range[0]
        self._arch_half = 0.5 * (self._arch_range[1] - self._arch_range[0])

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._record = render_mode is not None  # keep each step's trajectory for render()
        # The usual step goes through one compiled call (_core.py); mid-stance decisions
        # and rendering need AnalyticWalker.step's full result.
        self._fast = decision == "strike" and not self._record
        self._obs_len = self.observation_space.shape[0]
        self._mid = decision == "mid_stance"
        self._human = render_mode == "human"
        self._out = np.empty(OUT_SIZE)  # the compiled step's output buffer
        self._cfg: np.ndarray | None = None
        self._par: np.ndarray | None = None  # the AnalyticWalker's parameter array
        self.width, self.height = int(width), int(height)
        self._renderer = None

        # Episode state.
        self._gait_cache: dict[tuple, Gait | None] = {}
        self._families: dict[FootHeights, GaitFamily | None] = {}  # (from _gait_family)
        self._walker: AnalyticWalker | None = None
        self._slope = 0.5 * (lo + hi)
        self._state = np.asarray(PAPER_INITIAL_STATE, dtype=float)
        self._hs = np.empty(2)  # the stance heights [m] as the compiled step reads them
        self._set_heights(self.init_heights)
        self._target: np.ndarray | None = None  # the gait tracked (its post-strike state)
        self._fallen = True  # no episode yet: step() needs a reset() first
        self._last_result = None
        self._last_start = None
        self._last_heights = None
        self._pending = None

    @property
    def slope(self) -> float:
        """The current episode's slope [rad] (before the first reset: the middle of
        ``slope_range``)."""
        return self._slope

    # ------------------------------------------------------------------ helpers
    def _make_params(self, params) -> AnalyticWalkerParams:
        if params is None:
            return AnalyticWalkerParams.planar_garcia() if self.planar else AnalyticWalkerParams()
        if isinstance(params, dict):
            if self.planar:
                return AnalyticWalkerParams.planar_garcia(**params)
            return AnalyticWalkerParams(**params)
        if not isinstance(params, AnalyticWalkerParams):
            raise TypeError(f"params must be an AnalyticWalkerParams, a dict or None, got "
                            f"{type(params).__name__}")
        if bool(params.planar) != self.planar:
            raise ValueError(f"params.planar = {params.planar} does not match model={self.model!r}")
        return params

    def _parse_heights(self, heights, where: str) -> FootHeights:
        """Validate stance-foot heights [m] against the action's physical ranges."""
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
            seq = list(np.atleast_1d(np.asarray(heights, dtype=float)))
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
            v = float(value)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{where}: {name} height {value!r} m must be finite and in "
                                 f"[{lo}, {hi}] m, or None (retracted)")
        return FootHeights(toe=None if toe is None or self._toe_out else float(toe),
                           arch=None if arch is None or self._arch_out else float(arch))

    def _heights_from_action(self, action) -> FootHeights:
        a = action if type(action) is np.ndarray else np.asarray(action)
        if a.shape != self._act_shape or a.dtype.kind not in "fiu":
            raise self._action_error(a)
        vals = a.tolist()
        u = vals[0]
        if not math.isfinite(u) or (self.use_arch and not math.isfinite(vals[1])):
            raise self._action_error(a)
        # Clip to [-1, 1] and rescale to the physical range [m] (the compiled step's formula).
        toe = None if self._toe_out else scaled_height(float(u), self._toe_lo, self._toe_half)
        arch = None if self._arch_out else scaled_height(float(vals[1]), self._arch_lo,
                                                         self._arch_half)
        return _new_heights(FootHeights, (toe, arch))

    def _real_action(self, a: np.ndarray) -> np.ndarray:
        """An action of the right shape: a float array as it is, an integer one as
        float64; anything else raises."""
        if a.shape != self._act_shape or a.dtype.kind not in "fiu":
            raise self._action_error(a)
        return a if a.dtype.kind == "f" else a.astype(np.float64)

    def _set_heights(self, heights: FootHeights) -> None:
        """Set the stance foot's heights (the compiled step reads them from ``_hs``)."""
        self._heights = heights
        self._hs[0] = _NAN if heights.toe is None else heights.toe
        self._hs[1] = _NAN if heights.arch is None else heights.arch

    def _action_error(self, a: np.ndarray) -> ValueError:
        if a.shape != self._act_shape:
            names = "toe, arch" if self.use_arch else "toe"
            return ValueError(f"action must have shape {self._act_shape} ({names}), "
                              f"got shape {a.shape}")
        return ValueError(f"action must be finite real numbers, got {a.tolist()}")

    def _gait_state(self, slope: float, heights: FootHeights) -> np.ndarray | None:
        """The post-strike state of the periodic gait at ``slope`` on ``heights`` (a new
        array), or None if none was found: from the slope range's gait family where it
        has one (no search), else from Newton at this slope."""
        lo, hi = self.slope_range
        if lo < hi and lo <= slope <= hi:
            family = self._families.get(heights, _MISSING)
            if family is _MISSING:
                family = self._families[heights] = _gait_family(self.params, heights, lo, hi)
            if family is not None:
                return family.state(slope)
        gait = self._gait(slope, heights)
        return None if gait is None else gait.state.copy()

    def _gait(self, slope: float, heights: FootHeights) -> Gait | None:
        key = (slope, heights.toe, heights.arch)
        if key not in self._gait_cache:
            if len(self._gait_cache) >= _GAIT_CACHE_SIZE:
                self._gait_cache.pop(next(iter(self._gait_cache)))
            try:
                self._gait_cache[key] = find_gait(self._walker, heights)
            except (GaitNotFound, ParameterError, np.linalg.LinAlgError):
                self._gait_cache[key] = None
        return self._gait_cache[key]

    def _obs(self, state: np.ndarray) -> np.ndarray:
        """Observation from a finite state (6,) and the stance foot's heights now."""
        obs = np.empty(self._obs_len, _F32)
        h = self._heights
        observe(state, self._cfg, _NAN if h.toe is None else h.toe,
                _NAN if h.arch is None else h.arch, obs)
        return obs

    def _push(self) -> tuple[float, float]:
        """Maybe push the hip; returns the hip velocity change (forward, lateral) [m/s]."""
        if self.push_prob <= 0.0 or self.np_random.random() >= self.push_prob:
            return _NO_PUSH
        dv = self.np_random.normal(0.0, self.push_std, size=2)
        if self.planar:
            dv[1] = 0.0
        _, J = dyn.hip_state(self._state, self._walker.par, np.zeros(3))
        v = np.array([dv[0], dv[1], 0.0])
        if self.planar:
            d_thd, d_ald = float(J[:, 0] @ v) / float(J[:, 0] @ J[:, 0]), 0.0
        else:
            sol, *_ = np.linalg.lstsq(J, v, rcond=None)
            d_thd, d_ald = float(sol[0]), float(sol[1])
        new = self._state.copy()
        new[3] += d_thd
        new[5] += d_ald
        if np.isfinite(new).all():
            self._state = new
        return (float(dv[0]), float(dv[1]))

    # ---------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        slope, heights, state = self._reset_options(options) if options else _NO_OPTIONS
        if slope is None:
            # = self.np_random.uniform(lo, hi), the same number and random state, without
            # numpy's argument handling (tests/envs/test_toe_walker.py checks it)
            lo, hi = self.slope_range
            slope = lo + (hi - lo) * self.np_random.random()
        self._slope = slope
        if self._walker is None:
            self._walker = AnalyticWalker(self.params, slope)  # the env's own: moved to each slope
            self._par = self._walker.par
            self._cfg = make_config(
                self._walker.rtol, self._walker.atol, self.params.l_fx, self.params.w,
                self._idx, self._obs_state_bounds, self._toe_range[1],
                self._arch_range[1] if self.use_arch else None, self.observe_slope,
                None if self._toe_out else (self._toe_lo, self._toe_half),
                None if self._arch_out else (self._arch_lo, self._arch_half),
                self.params.m_h)
            set_slope(self._cfg, slope)
        elif self._walker.slope != slope:
            self._walker.set_slope(slope)  # (self._par is its parameter array)
            set_slope(self._cfg, slope)
        if heights is None:
            heights = self.init_heights
        if heights is not self._heights:
            self._set_heights(heights)

        self._target = self._gait_state(slope, heights) \
            if self._extra_key == "reward_tracking" else None
        if state is not None:
            source = "options"
        else:
            source = self.initial_state
            if source == "gait":
                state = self._gait_state(slope, heights)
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
        if self._human:
            self.render()
        return self._obs(state), info

    def _reset_options(self, options: dict):
        """The validated (slope [rad], heights, state) of ``reset``'s options, None for
        each one not given."""
        if not _RESET_OPTIONS.issuperset(options):
            unknown = [k for k in options if k not in _RESET_OPTIONS]
            raise ValueError(f"reset options: unknown keys {sorted(unknown)} "
                             "(use 'slope', 'state', 'heights')")
        slope = heights = state = None
        if "slope" in options:
            slope = float(options["slope"])
            if not (math.isfinite(slope) and abs(slope) < SLOPE_LIMIT):
                raise ValueError(f"options['slope'] = {options['slope']!r} rad must be finite and "
                                 f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
        if "heights" in options:
            heights = self._parse_heights(options["heights"], "options['heights']")
        if "state" in options:
            st = np.asarray(options["state"], dtype=float)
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
        keep it pending, and return the state at its mid-stance (theta through zero, the
        swing foot in the air). A stance that falls before mid-stance returns its start
        state; the next ``step`` then reports the fall whatever the action."""
        res = self._walker.step(self._state, self._heights, record=self._record)
        self._pending = res
        if res.mid_state is not None and math.isfinite(float(res.mid_state.sum())):
            return res.mid_state
        return self._state

    def step(self, action):
        if self._fallen:  # also before the first reset
            raise RuntimeError("call reset() before step()" if self._walker is None else
                               "the walker has fallen (terminated=True): call reset()")
        if self._fast:
            # The usual step in one compiled call (the same physics as AnalyticWalker.step; _core.py):
            # it checks and rescales the action, writes the new state into self._state, the
            # new stance heights into self._hs and the observation into obs.
            a = action if type(action) is np.ndarray else np.asarray(action)
            if a.shape != self._act_shape or a.dtype.kind != "f":
                a = self._real_action(a)
            u = a.tolist()
            push = _NO_PUSH
            if self.push_prob > 0.0:
                self._heights_from_action(a)  # (a bad action raises before the push)
                push = self._push()
            obs = np.empty(self._obs_len, _F32)
            fall, ckey, duration, energy, n_nonlift, length, speed, toe, arch = env_step(
                self._state, self._par, self._cfg, self._out, obs, self._hs, u[0], u[-1])
            heel = fall == NO_FALL
            if heel:
                reason = None
                self._heights = _new_heights(FootHeights, (toe, arch))
            elif fall == BAD_ACTION:
                raise self._action_error(a)
            else:
                reason = "non_finite_state" if fall == NON_FINITE else FALL_REASONS.get(fall)
            terminated = not heel
            contacts = contact_names(ckey) if ckey else ()
        else:
            (obs, heel, terminated, reason, contacts, duration, energy, n_nonlift, length,
             speed, push) = self._walker_step(action)
            toe, arch = self._heights
        if terminated:
            self._fallen = True
        extra = 0.0
        if heel and self._extra_key is not None:
            extra = self._extra_reward(speed)
        alive = 1.0 if heel else 0.0  # the step ended in a heel strike
        fall = 0.0 - self.fall_penalty if terminated else 0.0  # (0.0 - 0.0 is +0.0, not -0.0)
        info = {
            "step_time": duration,
            "step_length": length,
            "speed": speed,
            "energy_lost": energy,
            "contacts": contacts,
            "toe_height": toe,
            "arch_height": arch,
            "n_nonlift": n_nonlift,
            "slope": self._slope,
            "fall_reason": reason,
            "push": push,
            "target_gait": self._target is not None,
            "reward_alive": alive,
            "reward_fall": fall,
        }
        if self._extra_key is not None:
            info[self._extra_key] = extra
        if self._human:
            self.render()
        return obs, alive + fall + extra, terminated, False, info

    def _walker_step(self, action):
        """The step through ``AnalyticWalker.step``, for mid-stance decisions and rendering. Returns
        (obs, heel strike?, terminated, fall reason, contacts, duration [s], energy lost [J],
        pivot switches that would not lift, step length [m], speed [m/s], push)."""
        new_heights = self._heights_from_action(action)
        stance = self._heights
        if self._mid:
            # The stance was simulated up to and past this decision point already; the
            # action only sets the heights of the foot that lands at its end.
            start, res, push = self._state, self._pending, _NO_PUSH
        else:
            push = self._push() if self.push_prob > 0.0 else _NO_PUSH
            start = self._state  # after the push
            res = self._walker.step(start, stance, record=self._record)
        if self._record:  # what render() draws
            self._last_result, self._last_start, self._last_heights = res, start, stance
        finite = math.isfinite(float(res.state.sum()))  # one NaN/inf makes the sum so
        if finite:
            self._state = res.state
        heel = finite and not res.fell
        reason = None if heel else (res.fall_reason if res.fell else "non_finite_state")
        terminated = not heel
        duration = res.duration if math.isfinite(res.duration) else 0.0
        energy = res.energy_lost if math.isfinite(res.energy_lost) else 0.0
        length = speed = 0.0
        obs = None
        if heel:
            self._set_heights(new_heights)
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
        return (obs, heel, terminated, reason, res.contacts, duration, energy, res.n_nonlift,
                length, speed, push)

    def _extra_reward(self, speed: float) -> float:
        """The reward part besides alive and fall, for a step that ended in a heel strike."""
        if self._extra_key == "reward_tracking":
            if self._target is None:
                return 0.0
            d = (self._state - self._target)[self._idx]
            d[len(self._idx) // 2:] *= self._time_unit
            return -self.tracking_weight * float(d @ d)
        return -self.speed_weight * abs(speed - self.target_speed)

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
            title = (f"step: {res.duration:.2f} s, {'fell: ' + str(res.fall_reason) if res.fell else 'walking'}"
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

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_renderer"] = None  # figures do not pickle; a new one is made on render()
        return state
