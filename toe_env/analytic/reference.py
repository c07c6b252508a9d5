"""The accurate reference path: scipy's DOP853 at tight tolerances.

Independent of the fast path in everything but the impact maps and the guard geometry:
the right-hand side is lambdified straight from the sympy derivation (not the generated
code), integration and event location are scipy's (``solve_ivp`` with terminal events).
Slow; the tests and the benchmark use it to check :class:`toe_env.analytic.Walker`.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from . import derive
from . import dynamics as dyn
from .integrator import rotate_foot_vector
from .params import AnalyticWalkerParams, FootHeights, validate_state
from .simulator import EVENT_KINDS, FALL_REASONS, AnalyticStepResult, Event, contact_offsets

REF_RTOL = 1e-13
REF_ATOL = 1e-13
_START_EPS = 1e-10   # a guard this close to zero at a phase start is "at" zero
_START_DT = 1e-7     # [s] stepped past such a guard before events are watched


@functools.lru_cache(maxsize=2)
def _lambdified(planar: bool):
    thdd, phdd, aldd = derive.accelerations_symbolic(planar=planar)
    return sp.lambdify(derive.ARGS, (thdd, phdd, aldd), modules="math", cse=True)


class ReferenceWalker:
    """Same interface as :class:`~toe_env.analytic.Walker` (``step``), on scipy."""

    def __init__(self, params: AnalyticWalkerParams | None = None, slope: float = 0.0,
                 rtol: float = REF_RTOL, atol: float = REF_ATOL):
        self.params = params if params is not None else AnalyticWalkerParams()
        self.slope = float(slope)
        self.par = dyn.model_array(self.params, self.slope)
        self.rtol, self.atol = rtol, atol
        self._acc = _lambdified(bool(self.params.planar))

    def _rhs(self, p):
        par = self.par
        acc = self._acc
        consts = (par[dyn.P_L], par[dyn.P_K], par[dyn.P_G], par[dyn.P_GAM], p[0], p[1], p[2])

        def f(t, y):
            a = acc(*y, *consts)
            return [y[3], y[4], y[5], a[0], a[1], a[2]]
        return f

    def _events(self, p, offsets, active):
        par = self.par
        gbuf = np.empty(dyn.N_GUARDS)
        events = []
        for j in range(dyn.N_GUARDS):
            def ev(t, y, j=j):
                dyn.guards(np.asarray(y), par, p, offsets, active, gbuf)
                return gbuf[j]
            ev.terminal = True
            ev.direction = -1
            events.append(ev)
        return events

    def _integrate(self, y, t, t_max, p, offsets, active, gbuf):
        """solve_ivp until the first guard fires; returns (code, t, y, nfev)."""
        # A guard that starts at zero (the point that just touched, the swing foot just
        # after a strike) would stop scipy at once: step a little past it first.
        dyn.guards(y, self.par, p, offsets, active, gbuf)
        if np.any(np.abs(gbuf) < _START_EPS):
            y, t = _advance(self._rhs(p), t, y, _START_DT), t + _START_DT
        sol = solve_ivp(self._rhs(p), (t, t_max), y, method="DOP853", rtol=self.rtol,
                        atol=self.atol, events=self._events(p, offsets, active))
        hits = [(te[0], j, ye[0]) for j, (te, ye) in enumerate(zip(sol.t_events, sol.y_events, strict=True))
                if len(te)]
        if not hits:
            return dyn.EV_TIMEOUT, float(sol.t[-1]), np.asarray(sol.y[:, -1], float), sol.nfev
        t_ev, code, y_ev = min(hits, key=lambda h: h[0])
        return code, float(t_ev), np.asarray(y_ev, dtype=float), sol.nfev

    def step(self, state, heights: FootHeights) -> AnalyticStepResult:
        y = validate_state(state, self.params)
        offsets = contact_offsets(self.params, heights)
        p = np.zeros(3)
        pivot_world = np.zeros(3)
        active = np.ones(dyn.N_GUARDS, dtype=np.bool_)
        t, lost, n_nonlift, n_rhs = 0.0, 0.0, 0, 0
        t_max = self.par[dyn.P_TMAX]
        events: list[Event] = []
        gbuf = np.empty(dyn.N_GUARDS)
        while True:
            code = dyn.contact_already_down(y, p, offsets, active)
            if code >= 0:  # the point is down at the phase start: it touches at once
                t_ev, y_ev = t, y
            else:
                code, t_ev, y_ev, nfev = self._integrate(y, t, t_max, p, offsets, active, gbuf)
                n_rhs += nfev
                if code == dyn.G_HEEL and not dyn.heel_strike_allowed(y_ev, self.par, p):
                    t, y = t_ev, y_ev  # scuffing: the foot is not ahead of the stance heel
                    continue
            if code in (dyn.G_TOE, dyn.G_ARCH):
                idx = dyn.TOE if code == dyn.G_TOE else dyn.ARCH
                p_new = offsets[idx].copy()
                yp, dl, lift = dyn.pivot_impact(y_ev, self.par, p, p_new)
                events.append(Event(EVENT_KINDS[code], t_ev, y_ev, yp))
                lost += dl
                n_nonlift += int(lift <= 0.0)
                pivot_world = pivot_world + rotate_foot_vector(y_ev, p_new - p)
                p, y, t = p_new, yp, t_ev
                active[code] = False
                continue
            if code == dyn.G_HEEL:
                yp, dl, r3 = dyn.heel_strike(y_ev, self.par, p)
                events.append(Event(EVENT_KINDS[code], t_ev, y_ev, yp))
                return AnalyticStepResult(False, None, t_ev, yp, events, (lost + dl) * self.params.m_h,
                                  pivot_world + r3, n_nonlift, n_rhs)
            events.append(Event(EVENT_KINDS[code], t_ev, y_ev, y_ev))
            return AnalyticStepResult(True, FALL_REASONS[code], t_ev, y_ev, events,
                              lost * self.params.m_h, np.zeros(3), n_nonlift, n_rhs)


def _advance(f, t, y, dt):
    sol = solve_ivp(f, (t, t + dt), y, method="DOP853", rtol=REF_RTOL, atol=REF_ATOL)
    return sol.y[:, -1]

