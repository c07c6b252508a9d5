"""Compiled (numba) pieces of the hybrid walker: continuous dynamics, guards, impacts.

Everything here works on plain float arrays so that it compiles with numba:

- ``y``: the state ``(theta, phi, alpha, theta_dot, phi_dot, alpha_dot)`` (see
  :mod:`toe_env.analytic.params`);
- ``par``: ``model_array(params, gamma)``, the packed parameters (index constants below);
- ``p``: the stance pivot, an offset in the foot frame [m] (heel = 0);
- ``offsets``: (3, 3) foot-frame offsets of heel, toe tip and arch pin tip of the stance
  foot, a NaN row for a retracted point.

The continuous dynamics come from the generated code (``_generated.py``, derived in
``derive.py``). The impacts follow one rule (``docs/model.md``): plastic, no slip; the hip's
velocity loses its component along the line from the new contact point to the hip and
keeps the rest, so the hip's angular momentum about the new contact is kept in 3D. The
massless swing foot keeps its momentum conjugate to phi (its velocity along dr3/dphi):
the hip hinge passes no torque about the axle, and the new contact gives phi no
generalised impulse.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import _cache

_cache.configure()  # the cache folder, fresh: before the first compiled function (_cache.py)

from . import _generated  # noqa: E402
from .params import AnalyticWalkerParams, ParameterError  # noqa: E402

# Packed parameter layout.
(P_L, P_K, P_G, P_GAM, P_PLANAR, P_HIPMIN, P_THMARGIN, P_ALMAX, P_TMAX, P_MH, P_GX,
 P_GZ) = range(12)
N_PAR = 12

# Contact-point indices.
HEEL, TOE, ARCH = 0, 1, 2

_jit = nb.njit(cache=_cache.CACHE, nogil=True, error_model="numpy")

eom_terms = _jit(_generated.eom_terms)
eom_terms_planar = _jit(_generated.eom_terms_planar)
hip_kinematics = _jit(_generated.hip_kinematics)
swing_kinematics = _jit(_generated.swing_kinematics)


def model_array(params: AnalyticWalkerParams, gamma: float) -> np.ndarray:
    """Pack parameters and slope [rad] into the array the compiled code reads."""
    par = np.empty(N_PAR)
    par[P_L] = params.l
    par[P_K] = 0.0 if params.planar else params.k
    par[P_G] = params.g
    par[P_PLANAR] = 1.0 if params.planar else 0.0
    par[P_HIPMIN] = params.hip_height_min_frac
    par[P_THMARGIN] = params.theta_margin
    par[P_ALMAX] = params.alpha_max
    par[P_TMAX] = params.max_step_time
    par[P_MH] = params.m_h
    set_slope(par, gamma)
    return par


def set_slope(par: np.ndarray, gamma: float) -> float:
    """Write the slope [rad] and gravity's slope-frame components [m/s^2] into ``par``;
    returns the slope as a float. A slope that is not finite and within (-0.5, 0.5) rad
    raises ``ParameterError`` and leaves ``par`` alone."""
    gamma = float(gamma)
    if not math.isfinite(gamma) or abs(gamma) >= 0.5:
        raise ParameterError(
            f"slope gamma = {gamma!r} rad must be finite and within (-0.5, 0.5) rad")
    par[P_GAM] = gamma
    par[P_GX] = par[P_G] * math.sin(gamma)
    par[P_GZ] = par[P_G] * math.cos(gamma)
    return gamma


@_jit
def rhs(y, par, p, out):
    """Write dy/dt into ``out`` (stance pivot ``p``)."""
    if par[P_PLANAR] != 0.0:
        M00, f0, cth, cph, d = eom_terms_planar(
            y[0], y[1], 0.0, y[3], y[4], 0.0,
            par[P_L], 0.0, par[P_GX], par[P_GZ], p[0], p[1], p[2])
        thdd = f0 / M00
        out[0] = y[3]
        out[1] = y[4]
        out[2] = 0.0
        out[3] = thdd
        out[4] = (d - cth * thdd) / cph
        out[5] = 0.0
        return
    (M00, M01, M11, f0, f1, cth, cph, cal, d) = eom_terms(
        y[0], y[1], y[2], y[3], y[4], y[5],
        par[P_L], par[P_K], par[P_GX], par[P_GZ], p[0], p[1], p[2])
    det = M00 * M11 - M01 * M01
    thdd = (M11 * f0 - M01 * f1) / det
    aldd = (M00 * f1 - M01 * f0) / det
    phdd = (d - cth * thdd - cal * aldd) / cph
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = thdd
    out[4] = phdd
    out[5] = aldd


@_jit
def body_point(y, par, p, b):
    """Position (3,) and Jacobian on (theta, alpha) (3, 2) of foot-frame point ``b``,
    relative to the pivot ``p``. Reuses the hip's generated kinematics: the hip is the
    foot-frame point (0, -k, l), so a pivot shifted by h - b puts b where the hip was."""
    k = par[P_K]
    l = par[P_L]
    out = hip_kinematics(y[0], y[1], y[2], y[3], y[4], y[5], l, k, par[P_GX], par[P_GZ],
                         p[0] - b[0], p[1] - k - b[1], p[2] + l - b[2])
    r = np.array([out[0], out[1], out[2]])
    J = np.array([[out[3], out[4]], [out[5], out[6]], [out[7], out[8]]])
    return r, J


@_jit
def hip_state(y, par, p):
    """Hip position relative to the pivot (3,), Jacobian (3, 2)."""
    out = hip_kinematics(y[0], y[1], y[2], y[3], y[4], y[5], par[P_L], par[P_K], par[P_GX],
                         par[P_GZ], p[0], p[1], p[2])
    r = np.array([out[0], out[1], out[2]])
    J = np.array([[out[3], out[4]], [out[5], out[6]], [out[7], out[8]]])
    return r, J


@_jit
def swing_state(y, par, p):
    """Swing-foot position relative to the pivot (3,), Jacobian on (theta, phi, alpha) (3, 3)."""
    out = swing_kinematics(y[0], y[1], y[2], y[3], y[4], y[5], par[P_L], par[P_K], par[P_GX],
                           par[P_GZ], p[0], p[1], p[2])
    r = np.array([out[0], out[1], out[2]])
    J = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            J[i, j] = out[3 + 3 * i + j]
    return r, J


@_jit
def point_height(y, b_minus_p):
    """Height above the slope of a foot-frame point at offset ``b - p`` from the pivot."""
    th, al = y[0], y[2]
    return (math.cos(al) * math.sin(th) * b_minus_p[0] - math.sin(al) * b_minus_p[1]
            + math.cos(al) * math.cos(th) * b_minus_p[2])


@_jit
def point_x(y, b_minus_p):
    """Down-slope coordinate of a foot-frame point at offset ``b - p`` from the pivot."""
    th = y[0]
    return math.cos(th) * b_minus_p[0] - math.sin(th) * b_minus_p[2]


@_jit
def energy(y, par, p, pivot_world):
    """Mechanical energy [J] of the hip (the feet are massless); ``pivot_world`` is the
    pivot's slope-frame position [m]."""
    r, J = hip_state(y, par, p)
    v = J[:, 0] * y[3] + J[:, 1] * y[5]
    pos = r + pivot_world
    potential = -(par[P_GX] * pos[0] - par[P_GZ] * pos[2])
    return par[P_MH] * (0.5 * (v[0] ** 2 + v[1] ** 2 + v[2] ** 2) + potential)


@_jit
def _solve_hip_rates(J, v, planar):
    """Least-squares (theta_dot, alpha_dot) with J @ qd = v (exact for v in J's range)."""
    if planar:
        a = J[0, 0] ** 2 + J[1, 0] ** 2 + J[2, 0] ** 2
        return (J[0, 0] * v[0] + J[1, 0] * v[1] + J[2, 0] * v[2]) / a, 0.0
    a = J[0, 0] ** 2 + J[1, 0] ** 2 + J[2, 0] ** 2
    b = J[0, 0] * J[0, 1] + J[1, 0] * J[1, 1] + J[2, 0] * J[2, 1]
    c = J[0, 1] ** 2 + J[1, 1] ** 2 + J[2, 1] ** 2
    r0 = J[0, 0] * v[0] + J[1, 0] * v[1] + J[2, 0] * v[2]
    r1 = J[0, 1] * v[0] + J[1, 1] * v[1] + J[2, 1] * v[2]
    det = a * c - b * b
    return (c * r0 - b * r1) / det, (a * r1 - b * r0) / det


@_jit
def _strip_along(v, r):
    """v minus its component along r (the plastic-impact rule)."""
    n = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2)
    u = r / n
    s = v[0] * u[0] + v[1] * u[1] + v[2] * u[2]
    return v - s * u


@_jit
def _swing_rate_keeping_momentum(y_new, par, p_new, v_foot):
    """phi_dot that keeps the swing foot's velocity along dr3/dphi equal to v_foot's."""
    _, J3 = swing_state(y_new, par, p_new)
    a3 = J3[:, 1]
    rest = J3[:, 0] * y_new[3] + J3[:, 2] * y_new[5]
    aa = a3[0] ** 2 + a3[1] ** 2 + a3[2] ** 2
    return (a3[0] * (v_foot[0] - rest[0]) + a3[1] * (v_foot[1] - rest[1])
            + a3[2] * (v_foot[2] - rest[2])) / aa


@_jit
def pivot_impact(y, par, p_old, p_new):
    """Impact of another point ``p_new`` of the stance foot (toe or arch).

    Returns ``(y_plus, energy_lost_per_unit_mass, old_pivot_lift_speed)``; the last is
    the normal velocity of the old pivot just after the impact (it should be positive:
    the old pivot lifts; ``docs/model.md``: any switch where it would not is counted).
    """
    planar = par[P_PLANAR] != 0.0
    _, J2_old = hip_state(y, par, p_old)
    v_hip = J2_old[:, 0] * y[3] + J2_old[:, 1] * y[5]
    _, J3_old = swing_state(y, par, p_old)
    v_foot = J3_old[:, 0] * y[3] + J3_old[:, 1] * y[4] + J3_old[:, 2] * y[5]
    r_new, J2_new = hip_state(y, par, p_new)
    v_plus = _strip_along(v_hip, r_new)
    thd, ald = _solve_hip_rates(J2_new, v_plus, planar)
    yp = y.copy()
    yp[3] = thd
    yp[5] = ald
    yp[4] = _swing_rate_keeping_momentum(yp, par, p_new, v_foot)
    lost = 0.5 * ((v_hip ** 2).sum() - (v_plus ** 2).sum())
    _, Jold = body_point(yp, par, p_new, p_old)
    lift = Jold[2, 0] * thd + Jold[2, 1] * ald
    return yp, lost, lift


@_jit
def heel_strike(y, par, p_old):
    """Heel strike of the swing foot: the legs swap and coordinates mirror (y -> -y).

    Returns ``(y_plus, energy_lost_per_unit_mass, new_heel_offset)`` where
    ``new_heel_offset`` is the new stance heel's position relative to the old pivot in
    the old (unmirrored) slope frame.
    """
    planar = par[P_PLANAR] != 0.0
    _, J2 = hip_state(y, par, p_old)
    v_hip = J2[:, 0] * y[3] + J2[:, 1] * y[5]
    r3, _ = swing_state(y, par, p_old)
    # The old stance foot's mass point is its heel; it moves if the pivot is the toe/arch.
    _, Jheel = body_point(y, par, p_old, np.zeros(3))
    v_heel = Jheel[:, 0] * y[3] + Jheel[:, 1] * y[5]
    yp = np.empty(6)
    yp[0] = y[0] - y[1]
    yp[1] = -y[1]
    yp[2] = -y[2]
    mirror = np.array([1.0, -1.0, 1.0])
    zero = np.zeros(3)
    r_new, J2_new = hip_state(yp, par, zero)
    v_plus = _strip_along(v_hip * mirror, r_new)
    thd, ald = _solve_hip_rates(J2_new, v_plus, planar)
    yp[3] = thd
    yp[5] = ald
    yp[4] = 0.0
    yp[4] = _swing_rate_keeping_momentum(yp, par, zero, v_heel * mirror)
    lost = 0.5 * ((v_hip ** 2).sum() - (v_plus ** 2).sum())
    return yp, lost, r3


# Guard (witness) indices. Each guard fires when its function falls through zero.
G_HEEL, G_TOE, G_ARCH, G_HIP, G_THETA, G_ALPHA = range(6)
N_GUARDS = 6
EVENT_NAMES = ("heel_strike", "toe_contact", "arch_contact", "fall_hip_low",
               "fall_theta", "fall_alpha", "fall_timeout")
EV_TIMEOUT = 6


@_jit
def guards(y, par, p, offsets, active, out):
    """Evaluate every guard into ``out``; inactive ones get +1 (never fire).

    - heel strike: the swing foot's height; it counts only ahead of the stance heel
      (the scuffing near mid-stance that Garcia ignores happens with the swing foot
      beside or behind the stance foot and is skipped by that condition, see
      ``heel_strike_allowed``);
    - toe / arch contact: that point's height;
    - falls: hip height minus its minimum, the margin left on |theta| and on |alpha|.

    The heights are written out by hand (this runs at every integration step): a
    foot-frame offset ``v`` from the pivot is at height ``z(v) = cos(alpha) sin(theta) v_x
    - sin(alpha) v_y + cos(alpha) cos(theta) v_z``; the hip is ``v = (0, -k, l) - p`` and
    the swing foot is the hip plus ``R(alpha) (-l sin(phi - theta), -k, -l cos(phi - theta))``
    (the generated kinematics give the same, a test checks it).
    """
    st, ct = math.sin(y[0]), math.cos(y[0])
    if par[P_PLANAR] != 0.0:
        sa, ca = 0.0, 1.0
    else:
        sa, ca = math.sin(y[2]), math.cos(y[2])
    l, k = par[P_L], par[P_K]
    hip_z = ca * st * (-p[0]) - sa * (-k - p[1]) + ca * ct * (l - p[2])
    if active[G_HEEL]:
        out[G_HEEL] = hip_z + sa * k - ca * l * math.cos(y[1] - y[0])
    else:
        out[G_HEEL] = 1.0
    for i in (TOE, ARCH):
        gi = G_TOE if i == TOE else G_ARCH
        if active[gi] and not math.isnan(offsets[i, 0]):
            b = offsets[i]
            out[gi] = ca * st * (b[0] - p[0]) - sa * (b[1] - p[1]) + ca * ct * (b[2] - p[2])
        else:
            out[gi] = 1.0
    out[G_HIP] = hip_z - par[P_HIPMIN] * l
    out[G_THETA] = (0.5 * math.pi - par[P_THMARGIN]) - abs(y[0])
    out[G_ALPHA] = par[P_ALMAX] - abs(y[2])


@_jit
def contact_already_down(y, p, offsets, active):
    """Index of the guard (G_TOE / G_ARCH) of a contact point that is already at or below
    the slope at the start of a phase, the lowest one first; -1 if none.

    This happens when a foot lands pitched (or rolled) past its toe's (arch's) contact
    angle: the point touches at once, at the strike, and becomes the pivot."""
    best = -1
    lowest = 0.0
    for i in (TOE, ARCH):
        gi = G_TOE if i == TOE else G_ARCH
        if active[gi] and not math.isnan(offsets[i, 0]):
            z = point_height(y, offsets[i] - p)
            if z <= lowest:
                lowest = z
                best = gi
    return best


#: A touchdown counts as a heel strike only this far ahead of the stance heel [fraction of l].
#: Below it the swing foot is beside the stance foot (legs together, phi ~ 0): that is the
#: mid-stance scuffing Garcia ignores, or a walker falling back onto its legs.
STRIKE_AHEAD_FRAC = 0.01


@_jit
def heel_strike_allowed(y, par, p):
    """A swing-foot touchdown counts as heel strike only ahead of the stance heel."""
    r3, _ = swing_state(y, par, p)
    heel_x = point_x(y, -p)
    return r3[0] - heel_x > STRIKE_AHEAD_FRAC * par[P_L]


def apply_hip_push(y, par, forward: float, lateral: float) -> np.ndarray:
    """The state (6,) just after a push that changes the hip's velocity by ``forward``
    (down the slope, x) and ``lateral`` (y) [m/s], from the state ``y`` with the stance
    pivot at the heel, as a new array.

    The push acts on the stance leg's rates (theta_dot, alpha_dot) through the hip
    Jacobian :func:`hip_state`: the change whose hip velocity is closest to the push
    (least squares: the hip cannot move along the stance leg, so the push's part along
    it is lost); ``phi_dot`` is kept (the swing leg is massless). The planar model
    (``par[P_PLANAR]``) has no roll: only ``forward`` acts, on theta_dot."""
    y = np.asarray(y, dtype=np.float64)
    _, J = hip_state(y, par, np.zeros(3))
    v = np.array([forward, lateral, 0.0], dtype=np.float64)
    if par[P_PLANAR] != 0.0:
        v[1] = 0.0
        d_thd, d_ald = float(J[:, 0] @ v) / float(J[:, 0] @ J[:, 0]), 0.0
    else:
        sol, *_ = np.linalg.lstsq(J, v, rcond=None)
        d_thd, d_ald = float(sol[0]), float(sol[1])
    new = y.copy()
    new[3] += d_thd
    new[5] += d_ald
    return new
