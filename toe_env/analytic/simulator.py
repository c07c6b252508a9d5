"""The hybrid walker simulator: Python API over the compiled step map.

A step runs from one heel strike to the next: integration between events, located events
(toe contact, arch contact, heel strike, fall), the impact maps, the leg swap and the
mirroring. :class:`AnalyticWalker` returns :class:`AnalyticStepResult` objects with the events and, on
request, the dense trajectory for plotting.

Example::

    from toe_env.analytic import AnalyticWalker, PAPER_INITIAL_STATE, PAPER_TOE
    walker = AnalyticWalker()                       # paper's parameters, slope 1.5 deg
    walk = walker.walk(PAPER_INITIAL_STATE, PAPER_TOE, n_steps=10)
    print(walk.n_steps, walk.fall_reason)
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import numbers
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from . import dynamics as dyn
from .integrator import (
    EV_FAILURE,
    EV_ROW,
    MAX_EVENTS,
    O_EV,
    O_HEEL,
    O_MID,
    O_Y,
    OUT_SIZE,
    contact_key,
    fill_offsets,
    no_record,
    walk_step,
)
from .params import PAPER_SLOPE, AnalyticWalkerParams, FootHeights, ParameterError, validate_state

EVENT_KINDS = dyn.EVENT_NAMES + ("fall_integration",)
FALL_REASONS = {
    dyn.G_HIP: "hip_low",
    dyn.G_THETA: "theta_limit",
    dyn.G_ALPHA: "alpha_limit",
    dyn.EV_TIMEOUT: "no_heel_strike",
    EV_FAILURE: "integration_failure",
}

#: Default tolerances of the fast path (relative and absolute, per state component).
FAST_RTOL = 1e-10
FAST_ATOL = 1e-10


@dataclass
class Event:
    """One event of a step: kind, time since the step's heel strike [s], state before
    and after the impact (equal for falls)."""

    kind: str
    time: float
    state: np.ndarray
    state_after: np.ndarray

    def as_dict(self) -> dict:
        return {"kind": self.kind, "time": self.time, "state": self.state.tolist(),
                "state_after": self.state_after.tolist()}


@dataclass
class Trajectory:
    """Dense record of a step: times [s], states, stance pivot (foot frame) and the
    pivot's slope-frame position relative to the step's stance heel [m]."""

    t: np.ndarray
    y: np.ndarray
    pivot: np.ndarray
    pivot_world: np.ndarray


def contact_offsets(params: AnalyticWalkerParams, heights: FootHeights) -> np.ndarray:
    """Foot-frame offsets of (heel, toe tip, arch pin tip), shape (3, 3) [m], for validated
    ``heights`` (:func:`~toe_env.analytic.integrator.fill_offsets` has the geometry). A
    retracted point gets a NaN row (it never touches); so does the arch of the planar
    model."""
    heights.validate(params)
    out = np.empty((3, 3))
    fill_offsets(params.l_fx, params.w, math.nan if heights.toe is None else heights.toe,
                 math.nan if heights.arch is None or params.planar else heights.arch, out)
    return out


@functools.lru_cache(maxsize=256)
def contact_names(key: int) -> tuple[str, ...]:
    """("toe", "arch", ...): the contacts packed in ``key`` by
    :func:`~toe_env.analytic.integrator.contact_key`, in order."""
    names = []
    while key:
        names.append(EVENT_KINDS[(key & 15) - 1].split("_")[0])
        key >>= 4
    return tuple(names)


def contacts_in(out: np.ndarray, n_ev: int) -> tuple[str, ...]:
    """Which extra contacts (a subset of "toe", "arch", in order) a step whose
    ``walk_step`` output buffer is ``out`` and which had ``n_ev`` events made: every event
    before the last (the heel strike or the fall) is a contact."""
    return contact_names(contact_key(out, n_ev)) if n_ev > 1 else ()


class AnalyticStepResult:
    """What one step did.

    Attributes:
        fell: whether the step ended in a fall instead of a heel strike.
        fall_reason: why (a value of ``FALL_REASONS``), None after a heel strike.
        duration: time from heel strike to the next heel strike (or to the fall) [s].
        state: post-strike state (mirrored, new stance leg) or the state at the fall.
        events: the step's events in order (:class:`Event`).
        energy_lost: kinetic energy lost at this step's impacts, heel strike included [J].
        heel_offset: new stance heel relative to the old one, in the old slope frame [m];
            zero at a fall.
        step_length: down-slope distance between successive heel contacts,
            ``heel_offset[0]`` [m]; 0 at a fall.
        n_nonlift: pivot switches where the old pivot would not lift (``docs/model.md`` asks to
            count them).
        n_rhs: right-hand-side evaluations the integration took.
        trajectory: the dense record (:class:`Trajectory`) if it was asked for, else None.
        mid_time: time of mid-stance, the first time theta falls through the step's
            ``theta_mid`` (default 0: the hip over the stance foot) [s]; None if it never
            came.
        mid_state: state at mid-stance (the swing foot is in the air); None if it never
            came.

    The fast path (:meth:`AnalyticWalker.step`) fills it from the compiled step's output buffer
    and decodes ``events`` and the mid-stance data only when they are read (a plain class
    with slots rather than a dataclass: this runs at every ``AnalyticWalker.step``).
    """

    __slots__ = ("fell", "fall_reason", "duration", "state", "energy_lost", "heel_offset",
                 "step_length", "n_nonlift", "n_rhs", "trajectory", "_events", "_mid_time",
                 "_mid_state", "_out", "_n_ev")

    def __init__(self, fell: bool, fall_reason: str | None, duration: float,
                 state: np.ndarray, events: list[Event] | None, energy_lost: float,
                 heel_offset: np.ndarray, n_nonlift: int, n_rhs: int,
                 trajectory: Trajectory | None = None, mid_time: float | None = None,
                 mid_state: np.ndarray | None = None, _out: np.ndarray | None = None,
                 _n_ev: int | None = None):
        self.fell = fell
        self.fall_reason = fall_reason
        self.duration = duration
        self.state = state
        self._events = events
        self.energy_lost = energy_lost
        self.heel_offset = heel_offset
        self.step_length = float(heel_offset[0])
        self.n_nonlift = n_nonlift
        self.n_rhs = n_rhs
        self.trajectory = trajectory
        self._mid_time = mid_time
        self._mid_state = mid_state
        self._out = _out  # the compiled step's output buffer, decoded on demand
        # without the kernel's buffer (and its event count ``_n_ev``) the events are given
        self._n_ev = len(cast("list[Event]", events)) if _n_ev is None else _n_ev

    @classmethod
    def _from_kernel(cls, out: np.ndarray, m_h: float,
                     trajectory: Trajectory | None) -> AnalyticStepResult:
        """Wrap ``walk_step``'s output buffer (kept, not copied: give each step its own)."""
        code, n_ev, t, lost, n_nonlift, n_rhs = out[:O_Y].tolist()
        code = int(code)
        fell = code != dyn.G_HEEL
        # All positional (cheaper than keywords at every step); mid-stance data and events
        # are read from ``out`` when asked for.
        return cls(fell, FALL_REASONS.get(code) if fell else None, t, out[O_Y:O_Y + 6], None,
                   lost * m_h, out[O_HEEL:O_HEEL + 3], int(n_nonlift), int(n_rhs), trajectory,
                   None, None, out, min(int(n_ev), MAX_EVENTS))

    def __repr__(self) -> str:
        end = f"fell ({self.fall_reason})" if self.fell else "heel strike"
        return (f"AnalyticStepResult({end} after {self.duration:.4f} s, "
                f"events={[e.kind for e in self.events]}, energy_lost={self.energy_lost:.4g} J)")

    @property
    def events(self) -> list[Event]:
        if self._events is None:  # then the kernel's buffer holds them
            rows = cast(np.ndarray, self._out)[O_EV:O_EV + self._n_ev * EV_ROW].reshape(self._n_ev, EV_ROW)
            self._events = [Event(EVENT_KINDS[int(r[0])], float(r[1]), r[2:8].copy(),
                                  r[8:14].copy()) for r in rows]
        return self._events

    @property
    def mid_time(self) -> float | None:
        if self._out is None:
            return self._mid_time
        return float(self._out[O_MID + 1]) if self._out[O_MID] else None

    @property
    def mid_state(self) -> np.ndarray | None:
        if self._out is None:
            return self._mid_state
        return self._out[O_MID + 2:O_MID + 8] if self._out[O_MID] else None

    def contacts_before_mid(self) -> tuple[str, ...]:
        """The extra contacts that came before mid-stance (all of them if none came); the
        last one is the pivot at mid-stance (the heel if none)."""
        return self._contacts_until(self.mid_time if self.mid_time is not None else math.inf)

    def resume_at_mid(self) -> dict:
        """Keyword arguments of :meth:`AnalyticWalker.step` that resume this stance from its
        mid-stance state (``pivot``, ``visited``)."""
        before = self.contacts_before_mid()
        return {"pivot": before[-1] if before else "heel", "visited": before}

    @property
    def contacts(self) -> tuple[str, ...]:
        """Which extra contacts happened: a subset of ("toe", "arch"), in order."""
        if self._out is None:
            return self._contacts_until(math.inf)
        return contacts_in(self._out, self._n_ev)

    def _contacts_until(self, t_max: float) -> tuple[str, ...]:
        return tuple(e.kind.split("_")[0] for e in self.events
                     if e.kind in ("toe_contact", "arch_contact") and e.time <= t_max)


@dataclass
class Walk:
    """A sequence of steps."""

    steps: list[AnalyticStepResult] = field(default_factory=list)
    initial_state: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        """Completed steps (heel strikes)."""
        return sum(1 for s in self.steps if not s.fell)

    @property
    def fell(self) -> bool:
        return bool(self.steps) and self.steps[-1].fell

    @property
    def fall_reason(self) -> str | None:
        return self.steps[-1].fall_reason if self.fell else None

    @classmethod
    def run(cls, step: Callable[[np.ndarray, FootHeights], AnalyticStepResult],
            initial_state: np.ndarray, heights: Iterable[FootHeights]) -> Walk:
        """Step from ``initial_state`` (a validated state) with ``step(state, heights)``,
        once per item of ``heights``, stopping at the first fall. Both walkers' ``walk``."""
        walk = cls(initial_state=initial_state)
        y = initial_state
        for h in heights:
            res = step(y, h)
            walk.steps.append(res)
            if res.fell:
                break
            y = res.state
        return walk


class AnalyticWalker:
    """The analytic walker on a slope.

    Args:
        params: physical parameters (validated).
        slope: slope angle gamma [rad]; valid (-0.5, 0.5).
        rtol, atol: integration tolerances of the compiled DOPRI5 path.
    """

    def __init__(self, params: AnalyticWalkerParams | None = None, slope: float = PAPER_SLOPE,
                 rtol: float = FAST_RTOL, atol: float = FAST_ATOL):
        self.params = params if params is not None else AnalyticWalkerParams()
        if not isinstance(self.params, AnalyticWalkerParams):
            raise TypeError(f"params must be an AnalyticWalkerParams, got {type(self.params).__name__}")
        for name, tol in (("rtol", rtol), ("atol", atol)):
            if not (math.isfinite(tol) and 1e-15 <= tol <= 1e-2):
                raise ParameterError(f"{name} = {tol!r} must lie in [1e-15, 1e-2]")
        self.slope = float(slope)
        self.par = dyn.model_array(self.params, self.slope)
        self.rtol = rtol
        self.atol = atol
        self._start = np.zeros(3)
        self._start_heel = np.zeros(3)  # (heel, nothing visited): never written
        self._off_key: tuple | None = None  # heights of the last step's offsets
        self._off = np.empty((3, 3))
        self._empty = no_record()

    def with_slope(self, slope: float) -> AnalyticWalker:
        """The same walker (parameters, tolerances) on another slope [rad], as a new
        walker. Cheaper than a new ``AnalyticWalker``: the parameters are not validated again."""
        w = AnalyticWalker.__new__(AnalyticWalker)
        w.__dict__.update(self.__dict__)  # (the empty recording buffers are never read)
        w.par = self.par.copy()
        w._start = np.zeros(3)
        w._off_key = None
        w._off = np.empty((3, 3))
        w.set_slope(slope)
        return w

    def set_slope(self, slope: float) -> None:
        """Put this walker on another slope [rad], in place (a step already taken keeps its
        result)."""
        self.slope = dyn.set_slope(self.par, slope)  # (checks the slope before writing)

    def offsets(self, heights: FootHeights) -> np.ndarray:
        return contact_offsets(self.params, heights)

    def step(self, state, heights: FootHeights, record: bool = False,
             max_samples: int = 20000, offsets: np.ndarray | None = None,
             pivot: str = "heel", visited: tuple[str, ...] = (),
             theta_mid: float = 0.0) -> AnalyticStepResult:
        """One step from a post-strike ``state`` with ``heights`` on the stance foot.

        ``pivot`` and ``visited`` restart a stance part-way (e.g. from its mid-stance
        state): the point now carrying the walker ("heel", "toe" or "arch") and the points
        that touched already (they are not revisited). ``theta_mid`` [rad], in (-pi/2,
        pi/2), places the mid-stance observation (``mid_time``, ``mid_state``): the first
        time theta falls through it; 0, the default, is the hip passing over the stance
        foot, which a stance that starts with theta < 0 never reaches."""
        y0 = validate_state(state, self.params)
        if not (isinstance(theta_mid, numbers.Real) and abs(float(theta_mid)) < 0.5 * math.pi):
            raise ParameterError(f"theta_mid must be a finite angle in (-pi/2, pi/2) rad, "
                                 f"got {theta_mid!r}")
        if offsets is not None:
            off = offsets
        elif (heights.toe, heights.arch) == self._off_key:  # same heights as last step
            off = self._off
        else:
            off = self._off = self.offsets(heights)
            self._off_key = (heights.toe, heights.arch)
        start = self._start_heel
        if pivot != "heel" or visited:
            start = self._start
            names = ("heel", "toe", "arch")
            if pivot not in names or any(v not in names[1:] for v in visited):
                raise ParameterError(
                    f"pivot must be one of {names} and visited a subset of {names[1:]}, "
                    f"got {pivot!r}, {visited!r}")
            start[0] = names.index(pivot)
            if pivot != "heel" and math.isnan(off[int(start[0]), 0]):
                raise ParameterError(f"the {pivot} is retracted: it cannot be the pivot")
            start[1] = 1 if "toe" in visited else 0
            start[2] = 1 if "arch" in visited else 0
        if record:
            rec = (np.empty(max_samples), np.empty((max_samples, 6)),
                   np.zeros(1, dtype=np.int64), np.empty((max_samples, 3)),
                   np.empty((max_samples, 3)))
        else:
            rec = self._empty
        out = np.empty(OUT_SIZE)  # a new one per step: the result keeps views of it
        walk_step(y0, self.par, off, self.rtol, self.atol, *rec, start, float(theta_mid), out)
        traj = None
        if record:
            n = int(rec[2][0])
            traj = Trajectory(rec[0][:n].copy(), rec[1][:n].copy(), rec[3][:n].copy(),
                              rec[4][:n].copy())
        return AnalyticStepResult._from_kernel(out, self.params.m_h, traj)

    def state_at(self, state, heights: FootHeights, t: float) -> np.ndarray:
        """The state (6,) [rad, rad/s] ``t`` seconds into the step from the post-strike
        ``state`` with ``heights`` on the stance foot: the same compiled step, stopped at
        ``t`` (a walker whose ``max_step_time`` is ``t``). ``ParameterError`` if the step
        ends (heel strike or fall) before ``t``."""
        t = float(t)
        if not (math.isfinite(t) and 0.0 < t < self.params.max_step_time):
            raise ParameterError(f"t = {t!r} s must lie in (0, max_step_time = "
                                 f"{self.params.max_step_time} s)")
        short = AnalyticWalker(dataclasses.replace(self.params, max_step_time=t), self.slope,
                               self.rtol, self.atol)
        res = short.step(state, heights)
        # (stopped by the time limit; the clipped last step can end a rounding short of it)
        if res.fall_reason not in ("no_heel_strike", "integration_failure") \
                or abs(res.duration - t) > 1e-9:
            raise ParameterError(f"the step ends ({res.fall_reason or 'heel strike'}) after "
                                 f"{res.duration:.6g} s, before t = {t:.6g} s")
        return res.state.copy()

    def walk(self, state, heights: FootHeights | Sequence[FootHeights], n_steps: int,
             record: bool = False) -> Walk:
        """Up to ``n_steps`` steps, stopping at a fall. ``heights`` is one FootHeights for
        every stance or a sequence, item i for the stance foot of step i."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ParameterError(f"n_steps must be a non-negative integer, got {n_steps!r}")
        # One FootHeights is repeated lazily (no list of n_steps copies: a walk asked for
        # 1e9 steps that falls at the first costs one step).
        seq: Iterable[FootHeights]
        if isinstance(heights, FootHeights):
            seq = itertools.repeat(heights)
        else:
            seq = list(heights)
            if len(seq) < n_steps:
                raise ParameterError(f"heights has {len(seq)} entries for {n_steps} steps")
        return Walk.run(lambda y, h: self.step(y, h, record=record),
                        validate_state(state, self.params), itertools.islice(seq, n_steps))

    def energy(self, state, pivot=(0.0, 0.0, 0.0), pivot_world=(0.0, 0.0, 0.0)) -> float:
        """Mechanical energy [J] with the given pivot (foot frame) and its position."""
        return float(dyn.energy(np.asarray(state, float), self.par, np.asarray(pivot, float),
                                np.asarray(pivot_world, float)))
