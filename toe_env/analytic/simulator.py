"""The hybrid walker simulator: Python API over the compiled step map.

A step runs from one heel strike to the next: integration between events, located events
(toe contact, arch contact, heel strike, fall), the impact maps, the leg swap and the
mirroring. :class:`Walker` returns :class:`StepResult` objects with the events and, on
request, the dense trajectory for plotting.

Example::

    from toe_env.analytic import Walker, PAPER_INITIAL_STATE, PAPER_TOE
    walker = Walker()                       # paper's parameters, slope 1.5 deg
    walk = walker.walk(PAPER_INITIAL_STATE, PAPER_TOE, n_steps=10)
    print(walk.n_steps, walk.fall_reason)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from . import dynamics as dyn
from .integrator import EV_FAILURE, MAX_EVENTS, walk_step
from .params import (PAPER_SLOPE, FootHeights, InvalidParameterError, WalkerParams,
                     contact_offsets, validate_state)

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


@dataclass
class StepResult:
    """What one step did."""

    fell: bool
    fall_reason: str | None
    duration: float
    """Time from heel strike to the next heel strike (or to the fall) [s]."""
    state: np.ndarray
    """Post-strike state (mirrored, new stance leg) or the state at the fall."""
    events: list[Event]
    energy_lost: float
    """Kinetic energy lost at this step's impacts, heel strike included [J]."""
    heel_offset: np.ndarray
    """New stance heel relative to the old one, in the old slope frame [m]; zero at a fall."""
    n_nonlift: int
    """Pivot switches where the old pivot would not lift (MODEL.md asks to count them)."""
    n_rhs: int
    trajectory: Trajectory | None = None
    mid_time: float | None = None
    """Time of mid-stance, theta falling through zero [s]; None if it never came."""
    mid_state: np.ndarray | None = None
    """State at mid-stance (the swing foot is in the air); None if it never came."""

    @property
    def step_length(self) -> float:
        """Down-slope distance between successive heel contacts [m]; 0 at a fall."""
        return float(self.heel_offset[0])

    def contacts_before_mid(self) -> tuple[str, ...]:
        """The extra contacts that came before mid-stance (all of them if none came); the
        last one is the pivot at mid-stance (the heel if none)."""
        return self._contacts_until(self.mid_time if self.mid_time is not None else math.inf)

    def resume_at_mid(self) -> dict:
        """Keyword arguments of :meth:`Walker.step` that resume this stance from its
        mid-stance state (``pivot``, ``visited``)."""
        before = self.contacts_before_mid()
        return {"pivot": before[-1] if before else "heel", "visited": before}

    @property
    def contacts(self) -> tuple[str, ...]:
        """Which extra contacts happened: a subset of ("toe", "arch"), in order."""
        return self._contacts_until(math.inf)

    def _contacts_until(self, t_max: float) -> tuple[str, ...]:
        return tuple(e.kind.split("_")[0] for e in self.events
                     if e.kind in ("toe_contact", "arch_contact") and e.time <= t_max)


@dataclass
class Walk:
    """A sequence of steps."""

    steps: list[StepResult] = field(default_factory=list)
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


class Walker:
    """The analytic walker on a slope.

    Args:
        params: physical parameters (validated).
        slope: slope angle gamma [rad]; valid (-0.5, 0.5).
        rtol, atol: integration tolerances of the compiled DOPRI5 path.
    """

    def __init__(self, params: WalkerParams | None = None, slope: float = PAPER_SLOPE,
                 rtol: float = FAST_RTOL, atol: float = FAST_ATOL):
        self.params = params if params is not None else WalkerParams()
        if not isinstance(self.params, WalkerParams):
            raise TypeError(f"params must be a WalkerParams, got {type(self.params).__name__}")
        for name, tol in (("rtol", rtol), ("atol", atol)):
            if not (math.isfinite(tol) and 1e-15 <= tol <= 1e-2):
                raise InvalidParameterError(f"{name} = {tol!r} must lie in [1e-15, 1e-2]")
        self.slope = float(slope)
        self.par = dyn.model_array(self.params, self.slope)
        self.rtol = rtol
        self.atol = atol
        self._ev_code = np.empty(MAX_EVENTS, dtype=np.int64)
        self._ev_t = np.empty(MAX_EVENTS)
        self._ev_y = np.empty((MAX_EVENTS, 6))
        self._ev_yp = np.empty((MAX_EVENTS, 6))
        self._mid = np.zeros(8)
        self._start = np.zeros(3)
        self._start_heel = np.zeros(3)  # (heel, nothing visited): never written
        self._empty = (np.empty(0), np.empty((0, 6)), np.zeros(1, dtype=np.int64),
                       np.empty((0, 3)), np.empty((0, 3)))

    def with_slope(self, slope: float) -> "Walker":
        return Walker(self.params, slope, self.rtol, self.atol)

    def offsets(self, heights: FootHeights) -> np.ndarray:
        return contact_offsets(self.params, heights)

    def step(self, state, heights: FootHeights, record: bool = False,
             max_samples: int = 20000, offsets: np.ndarray | None = None,
             pivot: str = "heel", visited: tuple[str, ...] = ()) -> StepResult:
        """One step from a post-strike ``state`` with ``heights`` on the stance foot.

        ``pivot`` and ``visited`` restart a stance part-way (e.g. from its mid-stance
        state): the point now carrying the walker ("heel", "toe" or "arch") and the points
        that touched already (they are not revisited)."""
        y0 = validate_state(state, self.params)
        off = self.offsets(heights) if offsets is None else offsets
        start = self._start_heel
        if pivot != "heel" or visited:
            start = self._start
            names = ("heel", "toe", "arch")
            if pivot not in names or any(v not in names[1:] for v in visited):
                raise InvalidParameterError(
                    f"pivot must be one of {names} and visited a subset of {names[1:]}, "
                    f"got {pivot!r}, {visited!r}")
            start[0] = names.index(pivot)
            if pivot != "heel" and math.isnan(off[int(start[0]), 0]):
                raise InvalidParameterError(f"the {pivot} is retracted: it cannot be the pivot")
            start[1] = 1 if "toe" in visited else 0
            start[2] = 1 if "arch" in visited else 0
        if record:
            rec = (np.empty(max_samples), np.empty((max_samples, 6)),
                   np.zeros(1, dtype=np.int64), np.empty((max_samples, 3)),
                   np.empty((max_samples, 3)))
        else:
            rec = self._empty
        code, n_ev, t, yp, lost, heel_off, n_nonlift, n_rhs = walk_step(
            y0, self.par, off, self.rtol, self.atol, *rec,
            self._ev_code, self._ev_t, self._ev_y, self._ev_yp, self._mid, start)
        n = min(n_ev, MAX_EVENTS)
        codes, times = self._ev_code[:n].tolist(), self._ev_t[:n].tolist()
        ys, yps = self._ev_y[:n].copy(), self._ev_yp[:n].copy()
        events = [Event(EVENT_KINDS[codes[i]], times[i], ys[i], yps[i]) for i in range(n)]
        fell = code != dyn.G_HEEL
        traj = None
        if record:
            n = int(rec[2][0])
            traj = Trajectory(rec[0][:n].copy(), rec[1][:n].copy(), rec[3][:n].copy(),
                              rec[4][:n].copy())
        return StepResult(
            fell=fell, fall_reason=FALL_REASONS.get(int(code)) if fell else None,
            duration=float(t), state=yp, events=events,
            energy_lost=float(lost) * self.params.m_h, heel_offset=heel_off,
            n_nonlift=int(n_nonlift), n_rhs=int(n_rhs), trajectory=traj,
            mid_time=float(self._mid[1]) if self._mid[0] else None,
            mid_state=self._mid[2:].copy() if self._mid[0] else None)

    def walk(self, state, heights: FootHeights | Sequence[FootHeights], n_steps: int,
             record: bool = False) -> Walk:
        """Up to ``n_steps`` steps, stopping at a fall. ``heights`` is one FootHeights for
        every stance or a sequence, item i for the stance foot of step i."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise InvalidParameterError(f"n_steps must be a non-negative integer, got {n_steps!r}")
        seq = [heights] * n_steps if isinstance(heights, FootHeights) else list(heights)
        if len(seq) < n_steps:
            raise InvalidParameterError(
                f"heights has {len(seq)} entries for {n_steps} steps")
        walk = Walk(initial_state=validate_state(state, self.params))
        y = walk.initial_state
        for i in range(n_steps):
            res = self.step(y, seq[i], record=record)
            walk.steps.append(res)
            if res.fell:
                break
            y = res.state
        return walk

    def energy(self, state, pivot=(0.0, 0.0, 0.0), pivot_world=(0.0, 0.0, 0.0)) -> float:
        """Mechanical energy [J] with the given pivot (foot frame) and its position."""
        return float(dyn.energy(np.asarray(state, float), self.par, np.asarray(pivot, float),
                                np.asarray(pivot_world, float)))
