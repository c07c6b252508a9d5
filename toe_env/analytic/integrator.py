"""The fast path: a compiled Dormand-Prince 5(4) integrator with event location, and the
whole step-to-step map (one heel strike to the next) in one compiled call.

The integrator is Hairer & Wanner's DOPRI5 with its 4th-order dense output; an event is
a guard of :func:`toe_env.analytic.dynamics.guards` falling through zero between two
accepted steps, located on the dense output by the Illinois method to ~1e-14 in time.
The scipy reference path (:mod:`toe_env.analytic.reference`) checks it.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _cache
from .dynamics import (
    ARCH,
    EV_TIMEOUT,
    G_ARCH,
    G_HEEL,
    G_TOE,
    HEEL,
    N_GUARDS,
    P_PLANAR,
    P_TMAX,
    TOE,
    contact_already_down,
    guards,
    heel_strike,
    heel_strike_allowed,
    pivot_impact,
    rhs,
)

_jit = nb.njit(cache=_cache.CACHE, nogil=True, error_model="numpy")  # (dynamics configured it)

EV_FAILURE = 7  # the integrator could not proceed (step size underflow / non-finite state)
MAX_EVENTS = 8

# Dormand-Prince 5(4) tableau.
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0,
                           -5103.0 / 18656.0)
A71, A73, A74, A75, A76 = (35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0,
                           11.0 / 84.0)
E1, E3, E4, E5, E6, E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                          22.0 / 525.0, -1.0 / 40.0)
D1, D3, D4, D5, D6, D7 = (-12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0,
                          -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0,
                          -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0)


@_jit
def _interp(cont, s, out):
    """Dense output at fraction s in [0, 1] of the last step."""
    for i in range(6):
        out[i] = cont[0, i] + s * (cont[1, i] + (1.0 - s) * (
            cont[2, i] + s * (cont[3, i] + (1.0 - s) * cont[4, i])))


#: ``which`` value of :func:`_locate` for theta itself (the mid-stance observation).
THETA = -1


@_jit
def _guard_at(cont, s, par, p, offsets, active, which, theta_mid, ytmp, gtmp):
    _interp(cont, s, ytmp)
    if which == THETA:
        return ytmp[0] - theta_mid
    guards(ytmp, par, p, offsets, active, gtmp)
    return gtmp[which]


@_jit
def _locate(cont, g0, g1, par, p, offsets, active, which, theta_mid, ytmp, gtmp):
    """Illinois regula falsi for the guard's zero in s in [0, 1] (g0 > 0 >= g1); the guard
    is ``guards()[which]``, or ``theta - theta_mid`` for ``which == THETA``."""
    a, b = 0.0, 1.0
    fa, fb = g0, g1
    side = 0
    for _ in range(100):
        s = (a * fb - b * fa) / (fb - fa)
        fs = _guard_at(cont, s, par, p, offsets, active, which, theta_mid, ytmp, gtmp)
        if fs > 0.0:
            a, fa = s, fs
            if side == 1:
                fb *= 0.5
            side = 1
        else:
            b, fb = s, fs
            if side == -1:
                fa *= 0.5
            side = -1
        if b - a < 1e-15 or fs == 0.0:
            break
    return b


# C901: the adaptive stepper, guard location and recording are one compiled loop on purpose
# (numba inlines nothing across a split as cheaply, and the loop is the hot path)
@_jit
def integrate_phase(y0, t0, t_end, par, p, offsets, active, rtol, atol, h0,  # noqa: C901
                    rec_t, rec_y, rec_n, rec_pivot, rec_pw, pivot_world, theta_mid, mid):
    """Integrate from (t0, y0) with pivot p until a guard fires or t_end.

    Returns ``(code, t, y, h_last, n_rhs)``; code is the guard index, EV_TIMEOUT or
    EV_FAILURE. Accepted steps are appended to the recording buffers while there is room
    (``rec_n[0]`` counts them; ``rec_t.size == 0`` disables recording).

    ``mid`` observes mid-stance: while ``mid[0] == 0``, the first time theta falls through
    ``theta_mid`` [rad] (0: the hip passes over the stance foot) is located on the dense
    output and stored as ``mid = (1, t, y...)``. It is an observation only; integration
    goes on.
    """
    y = y0.copy()
    t = t0
    h = h0
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    k5 = np.empty(6)
    k6 = np.empty(6)
    k7 = np.empty(6)
    ytmp = np.empty(6)
    ynew = np.empty(6)
    g_old = np.empty(N_GUARDS)
    g_new = np.empty(N_GUARDS)
    gtmp = np.empty(N_GUARDS)
    cont = np.empty((5, 6))
    guards(y, par, p, offsets, active, g_old)
    rhs(y, par, p, k1)
    n_rhs = 1
    while True:
        if t >= t_end:
            return EV_TIMEOUT, t, y, h, n_rhs
        if t + h > t_end:
            h = t_end - t
        if h < 1e-13:
            return EV_FAILURE, t, y, h, n_rhs
        for i in range(6):
            ytmp[i] = y[i] + h * A21 * k1[i]
        rhs(ytmp, par, p, k2)
        for i in range(6):
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rhs(ytmp, par, p, k3)
        for i in range(6):
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rhs(ytmp, par, p, k4)
        for i in range(6):
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rhs(ytmp, par, p, k5)
        for i in range(6):
            ytmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i]
                                  + A65 * k5[i])
        rhs(ytmp, par, p, k6)
        for i in range(6):
            ynew[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i]
                                  + A76 * k6[i])
        rhs(ynew, par, p, k7)
        n_rhs += 6
        err = 0.0
        finite = True
        for i in range(6):
            e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i]
                     + E7 * k7[i])
            sc = atol + rtol * max(abs(y[i]), abs(ynew[i]))
            err += (e / sc) ** 2
            if not math.isfinite(ynew[i]):
                finite = False
        err = math.sqrt(err / 6.0)
        if not finite or not math.isfinite(err):
            h *= 0.2
            continue
        if err > 1.0:
            h *= max(0.2, 0.9 * err ** -0.2)
            continue
        # Accepted: dense output coefficients.
        for i in range(6):
            dy = ynew[i] - y[i]
            bspl = h * k1[i] - dy
            cont[0, i] = y[i]
            cont[1, i] = dy
            cont[2, i] = bspl
            cont[3, i] = dy - h * k7[i] - bspl
            cont[4, i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i]
                              + D7 * k7[i])
        guards(ynew, par, p, offsets, active, g_new)
        best_s = 2.0
        best = -1
        for j in range(N_GUARDS):
            if g_old[j] > 0.0 and g_new[j] <= 0.0:
                s = _locate(cont, g_old[j], g_new[j], par, p, offsets, active, j, 0.0, ytmp,
                            gtmp)
                if j == G_HEEL:
                    _interp(cont, s, ytmp)
                    if not heel_strike_allowed(ytmp, par, p):
                        continue  # scuffing: the swing foot is not ahead of the stance heel
                if s < best_s:
                    best_s = s
                    best = j
        if mid[0] == 0.0 and y[0] > theta_mid and ynew[0] <= theta_mid:
            s_mid = _locate(cont, y[0] - theta_mid, ynew[0] - theta_mid, par, p, offsets,
                            active, THETA, theta_mid, ytmp, gtmp)
            if s_mid <= best_s:
                _interp(cont, s_mid, ytmp)
                mid[0] = 1.0
                mid[1] = t + s_mid * h
                mid[2:] = ytmp
        if best >= 0:
            _interp(cont, best_s, ytmp)
            if rec_t.size > 0 and rec_n[0] < rec_t.size:
                _record(rec_t, rec_y, rec_n, rec_pivot, rec_pw, t + best_s * h, ytmp, p,
                        pivot_world)
            return best, t + best_s * h, ytmp.copy(), h, n_rhs
        t += h
        y[:] = ynew
        k1[:] = k7
        g_old[:] = g_new
        if rec_t.size > 0 and rec_n[0] < rec_t.size:
            _record(rec_t, rec_y, rec_n, rec_pivot, rec_pw, t, y, p, pivot_world)
        h = h * min(5.0, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else h * 5.0


@_jit
def _record(rec_t, rec_y, rec_n, rec_pivot, rec_pw, t, y, p, pivot_world):
    n = rec_n[0]
    rec_t[n] = t
    rec_y[n] = y
    rec_pivot[n] = p
    rec_pw[n] = pivot_world
    rec_n[0] = n + 1


@_jit
def rotate_foot_vector(y, v):
    """Slope-frame image S(theta, alpha) v of a foot-frame vector v."""
    th, al = y[0], y[2]
    ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
    x = ct * v[0] - st * v[2]
    z0 = st * v[0] + ct * v[2]
    return np.array([x, ca * v[1] + sa * z0, -sa * v[1] + ca * z0])


@_jit
def fill_offsets(l_fx, w, toe, arch, off):
    """Foot-frame offsets of (heel, toe tip, arch pin tip) into ``off``, shape (3, 3) [m].

    The toe tip of height ``toe`` sits at ``(sqrt(l_fx^2 - toe^2), 0, toe)``, so it touches
    after the foot has pitched forward by ``asin(toe / l_fx)``; the arch pin tip at
    ``(0, w, arch)`` on the outer (+y) edge. A NaN height (retracted) gives a NaN row: that
    point never touches. The one formula of both ``contact_offsets`` and the env's
    compiled step."""
    for j in range(3):
        off[0, j] = 0.0
        off[1, j] = math.nan
        off[2, j] = math.nan
    if not math.isnan(toe):
        off[1, 0] = math.sqrt(l_fx ** 2 - toe ** 2)
        off[1, 1] = 0.0
        off[1, 2] = toe
    if not math.isnan(arch):
        off[2, 0] = 0.0
        off[2, 1] = w
        off[2, 2] = arch


# Layout of walk_step's output buffer ``out`` (float64, OUT_SIZE entries). One flat buffer
# keeps the compiled call cheap (few arguments, nothing boxed on return) and lets the
# Python layer keep views of it instead of copies.
O_CODE, O_NEV, O_T, O_LOST, O_NONLIFT, O_NRHS = 0, 1, 2, 3, 4, 5
O_Y = 6            # (6,) post-strike state, or the state at the fall
O_HEEL = 12        # (3,) new stance heel relative to the old one [m]
O_MID = 15         # (8,) mid-stance observation (flag, t, state)
O_EV = 23          # MAX_EVENTS rows of EV_ROW: (code, t, state before (6), state after (6))
EV_ROW = 14
OUT_SIZE = O_EV + MAX_EVENTS * EV_ROW


@_jit
def contact_key(out, n_ev):
    """The contacts of a step whose output buffer is ``out`` and which had ``n_ev`` events
    (every event before the last, the heel strike or the fall, is a contact; the buffer
    keeps the first MAX_EVENTS) as one int: the event codes + 1, 4 bits each, the first
    contact in the lowest bits; 0 when there were none."""
    key = 0
    for i in range(min(n_ev, MAX_EVENTS) - 2, -1, -1):
        key = (key << 4) | (int(out[O_EV + i * EV_ROW]) + 1)
    return key


def no_record() -> tuple:
    """``walk_step``'s five recording buffers (``rec_t, rec_y, rec_n, rec_pivot, rec_pw``),
    empty: no dense trajectory is kept."""
    return (np.empty(0), np.empty((0, 6)), np.zeros(1, dtype=np.int64), np.empty((0, 3)),
            np.empty((0, 3)))


@_jit
def walk_step(y0, par, offsets, rtol, atol, rec_t, rec_y, rec_n, rec_pivot, rec_pw, start,
              theta_mid, out):
    """One walking step from a post-strike state ``y0`` (stance pivot at the heel), or,
    with ``start = (pivot index, toe visited, arch visited)`` other than (0, 0, 0), the rest
    of a stance from a state in mid-stance whose pivot is the toe or arch (the positions
    are then relative to that pivot).

    ``offsets``: (3, 3) foot-frame offsets of heel, toe and arch of the stance foot.
    Everything the step produced goes to ``out`` (OUT_SIZE floats, layout ``O_*`` above):
    the end code, the number of events, the duration t, the energy lost at the impacts per
    unit hip mass [J/kg], the number of pivot switches that would not lift, the number of
    right-hand-side evaluations, the end state (the mirrored post-strike state on a heel
    strike, else the state at the fall), the new stance heel relative to the old one in the
    old slope frame [m] (zero at a fall: no new contact was made), the mid-stance
    observation (theta falling through ``theta_mid`` [rad], see :func:`integrate_phase`)
    and the first MAX_EVENTS events.

    Returns the end code: G_HEEL on a heel strike, otherwise a fall code.
    """
    p = np.zeros(3) if start[0] == HEEL else offsets[int(start[0])].copy()
    pivot_world = np.zeros(3)
    active = np.ones(N_GUARDS, dtype=np.bool_)
    active[G_TOE] = start[1] == 0 and start[0] != TOE
    active[G_ARCH] = start[2] == 0 and start[0] != ARCH
    mid = out[O_MID:O_MID + 8]
    mid[0] = 0.0
    ev = out[O_EV:].reshape((MAX_EVENTS, EV_ROW))
    y = y0.copy()
    t = 0.0
    h = 1e-3
    lost = 0.0
    n_ev = 0
    n_nonlift = 0
    n_rhs = 0
    t_max = par[P_TMAX]
    heel_offset = np.zeros(3)
    if rec_t.size > 0 and rec_n[0] < rec_t.size:
        _record(rec_t, rec_y, rec_n, rec_pivot, rec_pw, 0.0, y, p, pivot_world)
    while True:
        code = contact_already_down(y, p, offsets, active)
        if code < 0:
            code, t, y, h, nr = integrate_phase(y, t, t_max, par, p, offsets, active, rtol,
                                                atol, h, rec_t, rec_y, rec_n, rec_pivot,
                                                rec_pw, pivot_world, theta_mid, mid)
            n_rhs += nr
        if n_ev < MAX_EVENTS:
            ev[n_ev, 0] = code
            ev[n_ev, 1] = t
            ev[n_ev, 2:8] = y
        if code == G_TOE or code == G_ARCH:
            idx = TOE if code == G_TOE else ARCH
            p_new = offsets[idx].copy()
            yp, dl, lift = pivot_impact(y, par, p, p_new)
            lost += dl
            if lift <= 0.0:
                n_nonlift += 1
            pivot_world = pivot_world + rotate_foot_vector(y, p_new - p)
            p = p_new
            active[code] = False
            y = yp
            if n_ev < MAX_EVENTS:
                ev[n_ev, 8:14] = yp
            n_ev += 1
            h = min(h, 1e-3)
            continue
        if code == G_HEEL:
            y, dl, r3 = heel_strike(y, par, p)
            lost += dl
            heel_offset = pivot_world + r3
        if n_ev < MAX_EVENTS:
            ev[n_ev, 8:14] = y
        n_ev += 1
        out[O_CODE] = code
        out[O_NEV] = n_ev
        out[O_T] = t
        out[O_LOST] = lost
        out[O_NONLIFT] = n_nonlift
        out[O_NRHS] = n_rhs
        out[O_Y:O_Y + 6] = y
        out[O_HEEL:O_HEEL + 3] = heel_offset
        return code


__all__ = ["walk_step", "no_record", "fill_offsets", "contact_key", "integrate_phase",
           "EV_FAILURE", "MAX_EVENTS", "OUT_SIZE", "HEEL", "P_PLANAR"]
