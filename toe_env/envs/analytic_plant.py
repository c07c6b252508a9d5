"""The analytic env's plant: one :class:`toe_env.analytic.AnalyticWalker` and what an
episode draws for it (slope, start, pushes, slope course, the walker's and the slope's
errors, the servo's and the sensors' ones), and the decision point.

:class:`AnalyticPlant` knows no Gymnasium space: it walks one step on the heights it is
given and reports it (:class:`~toe_env.envs.base.PlantStep`). The rules and meanings of
its settings are :class:`~toe_env.envs.toe_walker.ToeWalkerEnv`'s ("Starting State",
"Slope course", "Decision point", "Disturbances"); model-based policies read the model
through its public members (``env.unwrapped.plant``).
"""

from __future__ import annotations

import functools
import math
from collections import deque
from typing import Any, NamedTuple

import numpy as np

from toe_env.analytic import (
    PAPER_INITIAL_STATE,
    AnalyticStepResult,
    AnalyticWalker,
    AnalyticWalkerParams,
    FootHeights,
)
from toe_env.analytic import dynamics as dyn
from toe_env.analytic.control import mid_stance_theta
from toe_env.analytic.gait import GaitFamily, cached_family, cached_family_from, gait_state

from .analytic_config import SLOPE_LIMIT, ToeWalkerConfig, number
from .base import PlantStep
from .course import CoursePlan, SlopeCourse
from .vocabulary import WALKING

#: A 3D gait of the default walker (k = 0.5 m) on the paper's slope, 1.5 degrees, with the
#: paper's toe (0.00894 m) and no arch: post-strike (theta, phi, alpha, theta_dot,
#: phi_dot, alpha_dot) [rad, rad/s], found by ``toe-walker gait --slope-deg 1.5
#: --toe-height 0.00894 --arch-height none`` (pivots heel -> toe, largest multiplier 2.07:
#: unstable). Newton's start for the 3D gait families (``gait.cached_family_from``), which
#: Garcia's estimate does not reach; walkers it does not lead to get the multi-start search.
GAIT_GUESS_3D = (-0.12191766712474525, 0.03191354128937971, 0.017392279486039153,
                 -0.15340484561255607, -0.06088128203141526, 0.40207431287516854)

NO_PUSH = (0.0, 0.0)
#: The walker parameters ``info["walker_params"]`` names (all lengths [m]).
WALKER_PARAM_FIELDS = ("l", "k", "l_fx", "w")
RESET_OPTIONS = frozenset(("slope", "state", "heights"))
_NEED_RESET = "call reset() before step()"
_FALLEN = "the walker has fallen (terminated=True): call reset()"


def info_height(height: float | None) -> float:
    """A pin height as ``info`` gives it [m]: ``math.inf`` for a retracted pin (``None``:
    out of reach at any height), so that ``info["toe_height"]`` and ``info["arch_height"]``
    are floats at every reset and step (inf, unlike NaN, equals itself: Gymnasium's
    determinism check compares infos with ``==``)."""
    return math.inf if height is None else float(height)


def limit_passed(state: np.ndarray) -> str | None:
    """The fall code of a new stance's start state that is past the physics' angle limits
    (``"theta_limit"``: theta outside (-pi/2, pi/2); ``"alpha_limit"``: alpha), None if it
    is a state the walker can step from. Far off any gait (a start with a large
    ``init_noise``, a walker already lying on the ground) the swing leg can swing round a
    whole turn and strike the ground with phi past 2 pi: the strike's new stance angle,
    theta - phi, is then no stance at all. Such a heel strike is a fall, not an error."""
    if not abs(state[0]) < 0.5 * math.pi:
        return "theta_limit"
    if not abs(state[2]) < 0.5 * math.pi:
        return "alpha_limit"
    return None


class Reading(NamedTuple):
    """What the sensors read at one decision (the interface observes it,
    ``sensor_delay`` decisions later): the walker ``state`` (6,) [rad, rad/s] at the
    decision point, the stance foot's ``heights`` as commanded [m], the nominal ``slope``
    [rad] (what the robot believes), the true slope ``gravity_slope`` [rad] (what the IMU
    measures against) and the sensor ``noise`` (6,) [rad, rad/s] or None."""

    state: np.ndarray
    heights: FootHeights
    slope: float
    gravity_slope: float
    noise: np.ndarray | None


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


class AnalyticPlant:
    """The analytic walker of one env and its episode (module docstring).

    Public members (units as in the env's docs): the settings ``config``, ``model``,
    ``planar``, ``use_arch``, ``params``, ``slope_range``, ``slope_course``,
    ``initial_state``, ``init_heights``, ``nominal_heights``, ``retracted``, ``decision``,
    ``push_prob``; ``init_noise`` (6,) [rad, rad/s] and ``push_std`` [m/s], which a
    disturbance curriculum may set between episodes; the episode's ``slope`` [rad],
    ``state`` (6,) (post-strike, the walker's frame), ``heights`` (reached, on the stance
    foot), ``commanded`` (the stance foot's heights as commanded), ``decision_state``
    (``state``, or the state at mid-stance), ``reading`` (the :class:`Reading` observed
    now), ``mid_stance_theta`` [rad], ``target_gait`` (the gait ``"gait_tracking"``
    tracks, or None), ``true_params`` and ``true_slope`` [rad] (the walker and slope the
    physics runs: ``params`` and ``slope`` unless ``params_error`` / ``slope_error``
    draw others) and ``walker`` (the :class:`AnalyticWalker` of those, None before the
    first reset); the nominal model's gaits ``periodic_gait(...)``, ``gait_family(...)``
    and ``gait_at_decision(...)`` (``params`` on ``slope``: what a controller knows).
    """

    def __init__(self, config: ToeWalkerConfig):
        c = self.config = config
        self.model, self.planar, self.use_arch = c.model, c.planar, c.use_arch
        self.params: AnalyticWalkerParams = c.params
        self.slope_range, self.initial_state = c.slope_range, c.initial_state
        #: The :class:`~toe_env.envs.course.SlopeCourse` the slope follows along an
        #: episode, or None (one slope per episode).
        self.slope_course: SlopeCourse | None = c.slope_course
        self.init_heights, self.retracted, self.decision = c.init_heights, c.retracted, c.decision
        #: The heights [m] of the gait family (every stance of its gaits): ``init_heights``
        #: before any ``retracted`` pin is taken off, so that an env with a retracted pin
        #: starts on the same gait as its twin without; action 0 of ``action_mode="relative"``.
        self.nominal_heights: FootHeights = c.nominal_heights
        self.init_noise: np.ndarray = c.init_noise.copy()
        self.push_prob, self.push_std = c.push_prob, c.push_std
        self._mid, self._record = c.decision == "mid_stance", c.render_mode is not None
        self.walker_errors, self.servo, self.sensors = c.walker_errors, c.servo, c.sensors
        # Episode state.
        self.walker: AnalyticWalker | None = None  # the env's own: moved to each slope
        # (the nominal walker on the nominal slope, for the model's gaits: ``walker``
        # itself unless the episode drew errors)
        self._model_walker: AnalyticWalker | None = None
        self._nominal_walker: AnalyticWalker | None = None
        self._slope = 0.5 * (c.slope_range[0] + c.slope_range[1])
        #: The walker the physics runs this episode (``params`` with the drawn errors).
        self.true_params: AnalyticWalkerParams = c.params
        self._slope_offset = 0.0  # (the true slope minus the nominal one [rad])
        self.state: np.ndarray = np.asarray(PAPER_INITIAL_STATE, dtype=float)
        self.heights: FootHeights = c.init_heights  # on the stance foot, as reached
        self.commanded: FootHeights = c.init_heights  # on the stance foot, as commanded
        self._swing: FootHeights = c.init_heights  # reached on the foot in the air
        self.decision_state: np.ndarray = self.state
        self._readings: deque[Reading] = deque(maxlen=c.sensors.delay + 1)
        self.reading = Reading(self.state, self.heights, self._slope, self._slope, None)
        self.target_gait: np.ndarray | None = None  # the gait tracked (its post-strike state)
        #: Where mid-stance is in this episode (``decision="mid_stance"``): theta falling
        #: through this stance angle [rad] (the env's "Decision point").
        self.mid_stance_theta = 0.0
        self._error: str | None = _NEED_RESET
        # (mid-stance decisions: the stance simulated past the decision point)
        self._pending: AnalyticStepResult | None = None
        # (slope courses: the episode's plan and the index of the stance now walked)
        self._plan: CoursePlan | None = None
        self._stance = 0
        # (kept for render() only when recording)
        self._last: tuple[AnalyticStepResult | None, np.ndarray, FootHeights] | None = None
        self._renderer: Any = None

    # ------------------------------------------------------------------ the model
    @property
    def slope(self) -> float:
        """The slope [rad] under the current stance foot: the episode's, or with a
        ``slope_course`` the current stance's (before the first reset: the middle of
        ``slope_range``). The nominal slope: the one observed, and the one a controller
        assumes; the walker walks on :attr:`true_slope`."""
        return self._slope

    @property
    def true_slope(self) -> float:
        """The slope [rad] the walker really walks on: :attr:`slope` plus the episode's
        drawn error (``slope_error``; without it, :attr:`slope`)."""
        return self._slope + self._slope_offset

    def walker_info(self) -> dict[str, Any]:
        """``info``'s entries of the walker the physics runs: ``walker_params`` (a dict of
        :data:`WALKER_PARAM_FIELDS`: ``l``, ``k``, ``l_fx``, ``w`` [m], the episode's drawn
        values) and ``true_slope`` [rad]."""
        p = self.true_params
        return {"walker_params": {f: float(getattr(p, f)) for f in WALKER_PARAM_FIELDS},
                "true_slope": self.true_slope}

    def gait_family(self, heights: FootHeights | None = None) -> GaitFamily | None:
        """The ``toe_env.analytic.gait.GaitFamily`` of this walker on ``heights``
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
        ``nominal_heights``), a new array, or None if none was found: the gait family
        within ``slope_range`` (no search), else Newton at this slope
        (``toe_env.analytic.gait.gait_state``, cached)."""
        slope = self._slope if slope is None else float(slope)
        heights = self.nominal_heights if heights is None else heights
        family = self.gait_family(heights)
        if family is not None and family.lo <= slope <= family.hi:
            return family.state(slope)
        return gait_state(self.params, heights, slope)

    def gait_at_decision(self) -> np.ndarray | None:
        """The nominal gait of the episode's slope at the decision point: its post-strike
        state (6,) [rad, rad/s], or with ``decision="mid_stance"`` its state at
        mid-stance (``ValueError`` if the gait never reaches ``mid_stance_theta``); None
        if there is no gait. (The deviation observation's reference.)"""
        ref = self.periodic_gait(self._slope, self.nominal_heights)
        if ref is not None and self._mid:
            assert self._model_walker is not None  # (reset() moved it to this slope)
            mid = self._model_walker.step(ref, self.nominal_heights,
                                   theta_mid=self.mid_stance_theta).mid_state
            if mid is None or not np.isfinite(mid).all():
                raise ValueError(f"decision='mid_stance': the gait at slope {self._slope!r} rad "
                                 f"never has theta falling through mid_stance_theta = "
                                 f"{self.mid_stance_theta!r} rad (its stance starts at "
                                 f"theta = {ref[0]!r} rad)")
            ref = mid
        return ref

    def _episode_mid_theta(self, slope: float) -> float:
        """``mid_stance_theta`` [rad] of an episode on ``slope`` [rad]: where the env walks
        about a gait (``initial_state="gait"`` or ``observation="deviation"``), the nominal
        gait's theta halfway through its step time (``control.mid_stance_theta``; within
        the gait family's slopes, interpolated linearly between its nodes), else 0 (the hip
        over the stance foot), as also where no gait is found."""
        if self.initial_state != "gait" and self.config.observation != "deviation":
            return 0.0
        family = self.gait_family()
        if family is not None and family.lo <= slope <= family.hi:
            return float(np.interp(slope, family.nodes, _family_mid_thetas(family)))
        gait = self.periodic_gait(slope, self.nominal_heights)
        if gait is None:
            return 0.0
        assert self._model_walker is not None  # (reset() moved it to this slope)
        return mid_stance_theta(self._model_walker, gait, self.nominal_heights)

    # ------------------------------------------------------------------ episodes
    @property
    def step_error(self) -> str | None:
        """Why ``step`` cannot run now, None while an episode runs."""
        return self._error

    def check_open(self, what: str) -> None:
        """(The analytic plant never closes for good.)"""

    def end_episode(self) -> None:
        self._error = _FALLEN

    def reset(self, rng: np.random.Generator, options: dict | None) -> dict[str, Any]:
        """Draw an episode from ``rng`` (the env's ``reset`` options replace the draws);
        returns the reset's ``info``."""
        slope, heights, state = self._reset_options(options) if options else (None, None, None)
        if slope is None:
            slope = float(rng.uniform(*self.slope_range))
        self._slope = slope
        self._stance = 0
        self._plan = None if self.slope_course is None else \
            self.slope_course.plan(slope, self.slope_range, rng)
        # The walker and slope the physics runs (the nominal ones without errors).
        self.true_params = self.walker_errors.draw_params(self.params, rng)
        self._slope_offset = self.walker_errors.draw_slope_offset(rng)
        self._place_walkers()
        gait_heights = heights  # the heights the start's gait walks on
        if heights is None:
            heights, gait_heights = self.init_heights, self.nominal_heights
        self.heights = self.commanded = self._swing = heights
        self.target_gait = self.periodic_gait(slope, heights) if self.config.tracks_gait else None
        if self._mid:
            self.mid_stance_theta = self._episode_mid_theta(slope)
        if state is not None:
            source = "options"
        else:
            source = self.initial_state
            if source == "gait":
                state = self.periodic_gait(slope, gait_heights)
                if state is None:
                    source = "paper_fallback"
            if state is None:
                state = self.config.paper_state.copy()
            if self.config.has_noise:
                state = state + rng.normal(0.0, 1.0, size=6) * self.init_noise
                lim = 0.5 * math.pi - 1e-3
                state[0] = np.clip(state[0], -lim, lim)
                state[2] = np.clip(state[2], -lim, lim)
        self.state = self.decision_state = state
        self._error = None
        if self._record:  # what render() draws before the first step
            self._last = (None, state, heights)
        info = {"slope": slope, "toe_height": info_height(heights.toe),
                "arch_height": info_height(heights.arch),
                "toe_command": info_height(heights.toe), "arch_command": info_height(heights.arch),
                "initial_state_source": source, "target_gait": self.target_gait is not None}
        if self._mid:
            self.decision_state = self._simulate_to_decision()
            info["at_mid_stance"] = self._pending is not None and self._pending.mid_state is not None
        info.update(self.walker_info())
        self._readings.clear()
        self._read(rng)
        return info

    def _place_walkers(self) -> None:
        """Put the physics' walker (``true_params`` on :attr:`true_slope`) and the model's
        (``params`` on :attr:`slope`; the same walker when they agree) in place."""
        true_slope = self.true_slope
        if self.walker is None or self.walker.params != self.true_params:
            self.walker = AnalyticWalker(self.true_params, true_slope)
        elif self.walker.slope != true_slope:
            self.walker.set_slope(true_slope)
        if self.true_params == self.params and self._slope_offset == 0.0:
            self._model_walker = self.walker
            return
        if self._nominal_walker is None:
            self._nominal_walker = AnalyticWalker(self.params, self._slope)
        elif self._nominal_walker.slope != self._slope:
            self._nominal_walker.set_slope(self._slope)
        self._model_walker = self._nominal_walker

    def _read(self, rng: np.random.Generator) -> None:
        """The sensors read the decision point (noise drawn from ``rng`` with
        ``sensor_noise``); :attr:`reading` becomes the reading of ``sensor_delay``
        decisions ago (at the start of an episode, its first)."""
        self._readings.append(Reading(self.decision_state, self.commanded, self._slope,
                                      self.true_slope, self.sensors.draw(rng)))
        self.reading = self._readings[0]

    def _reset_options(self, options: dict):
        """The validated (slope [rad], heights, state) of ``reset``'s options, None for
        each one not given."""
        if not RESET_OPTIONS.issuperset(options):
            unknown = [k for k in options if k not in RESET_OPTIONS]
            raise ValueError(f"reset options: unknown keys {sorted(unknown)} "
                             "(use 'slope', 'state', 'heights')")
        slope = heights = state = None
        if "slope" in options:
            slope = number("options['slope']", options["slope"], "rad")
            if not abs(slope) < SLOPE_LIMIT:
                raise ValueError(f"options['slope'] = {options['slope']!r} rad must be finite and "
                                 f"within (-{SLOPE_LIMIT}, {SLOPE_LIMIT})")
        if "heights" in options:
            heights = self.config.parse_heights(options["heights"], "options['heights']")
        if "state" in options:
            state = self.config.parse_state(options["state"], "options['state']")
        return slope, heights, state

    def push(self, rng: np.random.Generator) -> tuple[float, float]:
        """Maybe push the hip (probability ``push_prob``; ``dynamics.apply_hip_push``, on
        ``state``); returns the hip velocity change (forward, lateral) [m/s]."""
        if self.push_prob <= 0.0 or rng.random() >= self.push_prob:
            return NO_PUSH
        dv = rng.normal(0.0, self.push_std, size=2)
        if self.planar:
            dv[1] = 0.0
        assert self.walker is not None  # (pushes happen in step(), after reset() made it)
        new = dyn.apply_hip_push(self.state, self.walker.par, float(dv[0]), float(dv[1]))
        if np.isfinite(new).all():
            self.state = new
        return (float(dv[0]), float(dv[1]))

    def _simulate_to_decision(self) -> np.ndarray:
        """Mid-stance decisions: simulate the stance that starts now (its heights are set),
        keep it pending, and return the state at its mid-stance (theta falling through
        ``mid_stance_theta``, the swing foot in the air). A stance that falls before
        mid-stance returns its start state; the next ``step`` then reports the fall
        whatever the action. A stance that reaches its heel strike without a mid-stance
        (it starts with theta already below ``mid_stance_theta``) also returns its start
        state, and ``info["at_mid_stance"]`` is False."""
        assert self.walker is not None  # (called from reset() and step(), after the walker)
        res = self.walker.step(self.state, self.heights, record=self._record,
                               theta_mid=self.mid_stance_theta)
        self._pending = res
        if res.mid_state is not None and math.isfinite(float(res.mid_state.sum())):
            return res.mid_state
        return self.state

    def step(self, heights: FootHeights, rng: np.random.Generator) -> PlantStep:
        """Walk the stance now on the ground to its heel strike (or fall), ``heights``
        set on the foot that lands at its end; with ``decision="mid_stance"`` then
        simulate the next stance to its decision point."""
        assert self.walker is not None  # (step() runs after reset())
        stance = self.heights
        if self._mid:
            # The stance was simulated up to and past this decision point already; the
            # action only sets the heights of the foot that lands at its end.
            assert self._pending is not None
            start, res, push = self.state, self._pending, NO_PUSH
        else:
            push = self.push(rng)
            start = self.state  # after the push
            res = self.walker.step(start, stance, record=self._record)
        if self._record:  # what render() draws
            self._last = (res, start, stance)
        finite = all(map(math.isfinite, res.state.tolist()))
        if finite:
            self.state = res.state
        heel = finite and not res.fell  # the step ended in a heel strike
        reason = None if heel else (res.fall_reason if res.fell else "non_finite_state")
        if heel:
            # The servo moved the landing foot's pins from where they were (it lifted
            # two strikes ago) from the decision to this landing.
            dt = res.duration - (res.mid_time or 0.0) if self._mid else res.duration
            reached = self.servo.reach(self._swing, heights, dt,
                                       (self.config.toe_range, self.config.arch_range), rng)
            self._swing, self.heights, self.commanded = self.heights, reached, heights
            if self._plan is not None:
                self._follow_course()
            reason = limit_passed(self.state)
            heel = reason is None
        fell = not heel
        duration = res.duration if math.isfinite(res.duration) else 0.0
        energy = res.energy_lost if math.isfinite(res.energy_lost) else 0.0
        length = speed = 0.0
        decision = None  # (the next stance's mid-stance state)
        if heel:
            length = res.step_length
            if duration > 0.0:
                speed = length / duration
            if self._mid:
                push = self.push(rng)
                decision = self._simulate_to_decision()
                pending = self._pending
                assert pending is not None  # (set by _simulate_to_decision)
                if pending.fell and pending.mid_state is None:
                    # falls before the next decision point: this env step ends the episode
                    fell, reason = True, pending.fall_reason
        self.decision_state = self.state if decision is None else decision
        info = {
            "step_time": duration, "step_length": length, "speed": speed,
            "energy_lost": energy, "contacts": res.contacts,
            "toe_height": info_height(self.heights.toe),
            "arch_height": info_height(self.heights.arch),
            "toe_command": info_height(self.commanded.toe),
            "arch_command": info_height(self.commanded.arch),
            "n_nonlift": res.n_nonlift, "slope": self._slope, "fall_reason": reason or WALKING,
            "push": push, "target_gait": self.target_gait is not None,
            **self.walker_info(),
        }
        if self._mid:  # (the observation is the next stance's state at its mid-stance)
            info["at_mid_stance"] = bool(heel and self._pending is not None
                                         and self._pending.mid_state is not None)
        self._read(rng)
        return PlantStep(fell=fell, completed=heel, speed=speed,
                         tracking_error=self._tracking_error() if heel else None, info=info)

    def _follow_course(self) -> None:
        """Slope courses, at a heel strike: put the walker on the slope of the stance that
        starts now. The walker's pose and velocities are kept in the world: ``theta`` is
        re-expressed in the new slope's frame (``theta += new - old``; ``phi`` and the rates
        are kept), so its energy is continuous (docs/env.md, "Slope courses")."""
        assert self._plan is not None and self.walker is not None  # (step(), after reset())
        self._stance += 1
        new = self._plan.slope(self._stance)
        if new != self._slope:
            state = self.state.copy()
            state[0] += new - self._slope
            self.state = state
            self._slope = new
            self._place_walkers()
            if self._mid:  # (the coming stance's mid-stance is that of the new slope)
                self.mid_stance_theta = self._episode_mid_theta(new)

    def _tracking_error(self) -> float | None:
        """The squared distance of the state to the target gait's (angles in rad, rates in
        the time unit sqrt(l/g); planar: the 4 planar components), None without a target."""
        if self.target_gait is None:
            return None
        idx = self.config.idx
        d = (self.state - self.target_gait)[idx]
        d[len(idx) // 2:] *= self.config.time_unit
        return float(d @ d)

    # ------------------------------------------------------------------ drawing
    def render(self, mode: str, width: int, height: int) -> np.ndarray | None:
        """A frame of the last step (five poses and the hip's path), or of the start."""
        from .rendering import WalkerRenderer, walker_points

        if self._renderer is None:
            self._renderer = WalkerRenderer(mode, width, height)
        walker = self.walker if self.walker is not None else AnalyticWalker(self.params, self._slope)
        slope = walker.slope  # (the slope the walker walks on)
        res, start, heights = self._last if self._last is not None else (None, self.state,
                                                                           self.heights)
        offsets = walker.offsets(heights)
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
            frames.append(walker_points(start, walker.par, np.zeros(3), np.zeros(3), offsets))
            hip = frames[-1]["hip"][None, :]
            title = "start"
        title += f", slope {math.degrees(slope):.2f} deg"
        return self._renderer.draw(frames, hip, slope, title)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
