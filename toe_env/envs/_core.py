"""The analytic env's step in one compiled call: action, offsets, step map, observation.

:class:`~toe_env.envs.toe_walker.ToeWalkerEnv` spends one walking step (~45 µs of compiled
integration) per env step, so every microsecond of Python around it is ~2 % of the env's
time. Its usual step (decision at the heel strike, nothing recorded for rendering)
therefore calls :func:`env_step` once instead of :meth:`AnalyticWalker.step
<toe_env.analytic.simulator.Walker.step>` plus Python bookkeeping: the call also clips
and rescales the action, keeps the stance heights and returns the step's figures ready
for ``info`` (non-finite ones zeroed). The physics is the same: the same compiled step
map (``walk_step``) on the same offsets (``fill_offsets``), tolerances and parameters;
the tests check that both paths give the same observations, rewards and infos bit for
bit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from toe_env.analytic.dynamics import G_HEEL
from toe_env.analytic.integrator import (O_HEEL, O_LOST, O_NEV, O_NONLIFT, O_T, O_Y,
                                         contact_key, fill_offsets, walk_step)

# Layout of the configuration array ``cfg`` (float64, one per env and slope).
C_RTOL, C_ATOL, C_LFX, C_W = 0, 1, 2, 3
C_N = 4            # number of state entries observed (6, or 4 for the planar model)
C_TOE_TOP = 5      # what a retracted toe shows in the observation [m]
C_ARCH_TOP = 6     # what a retracted arch shows, or NaN: no arch entry
C_SLOPE = 7        # the slope [rad] (set_slope)
C_PICK = 8         # (6,) which state entries, in order
C_LO = 14          # (6,) their lower bounds
C_HI = 20          # (6,) their upper bounds
C_TOE_LO, C_TOE_HALF = 26, 27    # toe height = lo + half * (u + 1) [m]; NaN: retracted
C_ARCH_LO, C_ARCH_HALF = 28, 29  # the same for the arch
C_MH = 30          # hip mass [kg]
C_OBS_SLOPE = 31   # 1: the observation ends with the slope, 0: it has no slope entry
C_SIZE = 32

#: ``env_step``'s fall code after a heel strike with a finite state.
NO_FALL = -1
#: ``env_step``'s fall code for a finite end code but a non-finite end state.
NON_FINITE = -2
#: ``env_step``'s fall code for a non-finite action value (nothing was changed).
BAD_ACTION = -3


def make_config(rtol: float, atol: float, l_fx: float, w: float, pick, bounds,
                toe_top: float, arch_top: float | None, observe_slope: bool,
                toe_scale: tuple[float, float] | None, arch_scale: tuple[float, float] | None,
                m_h: float) -> np.ndarray:
    """The ``cfg`` array of :func:`env_step`. ``bounds``: (low, high) of each observed
    state entry; ``arch_top`` None when the observation has no arch entry; the slope is
    set by :func:`set_slope`;
    ``toe_scale`` / ``arch_scale``: (lowest height, half the range) [m] that an action
    value in [-1, 1] is rescaled to, None when that pin is retracted."""
    cfg = np.full(C_SIZE, math.nan)
    n = len(pick)
    cfg[C_RTOL], cfg[C_ATOL], cfg[C_LFX], cfg[C_W], cfg[C_N] = rtol, atol, l_fx, w, n
    cfg[C_TOE_TOP] = toe_top
    cfg[C_ARCH_TOP] = math.nan if arch_top is None else arch_top
    cfg[C_OBS_SLOPE] = 1.0 if observe_slope else 0.0
    cfg[C_PICK:C_PICK + n] = pick
    cfg[C_LO:C_LO + n] = [lo for lo, _ in bounds]
    cfg[C_HI:C_HI + n] = [hi for _, hi in bounds]
    if toe_scale is not None:
        cfg[C_TOE_LO], cfg[C_TOE_HALF] = toe_scale
    if arch_scale is not None:
        cfg[C_ARCH_LO], cfg[C_ARCH_HALF] = arch_scale
    cfg[C_MH] = m_h
    return cfg


def set_slope(cfg: np.ndarray, slope: float) -> None:
    """Set the slope [rad] that ``cfg``'s observations show (if they show it)."""
    cfg[C_SLOPE] = slope


_jit = nb.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def observe(state, cfg, toe, arch, obs):
    """The observation of a (finite) post-strike ``state`` with stance heights ``toe``,
    ``arch`` [m] (NaN: retracted) into ``obs`` (float32): the observed state entries
    clipped to their bounds, the heights (a retracted pin shows as the top of its range)
    and the slope, as ``cfg`` says."""
    n = int(cfg[C_N])
    for i in range(n):
        x = state[int(cfg[C_PICK + i])]
        lo, hi = cfg[C_LO + i], cfg[C_HI + i]
        obs[i] = lo if x < lo else (hi if x > hi else x)
    obs[n] = cfg[C_TOE_TOP] if math.isnan(toe) else toe
    if not math.isnan(cfg[C_ARCH_TOP]):
        n += 1
        obs[n] = cfg[C_ARCH_TOP] if math.isnan(arch) else arch
    if cfg[C_OBS_SLOPE] != 0.0:
        obs[n + 1] = cfg[C_SLOPE]


@_jit
def scaled_height(u, lo, half):
    """An action value ``u`` clipped to [-1, 1] and rescaled to ``lo + half * (u + 1)``
    [m]; NaN when the pin is retracted (``lo`` NaN)."""
    if math.isnan(lo):
        return math.nan
    return lo + half * (2.0 if u > 1.0 else (0.0 if u < -1.0 else u + 1.0))


@_jit
def env_step(state, par, cfg, out, obs, heights, u_toe, u_arch):
    """One env step: the walking step from the post-strike ``state`` on the stance heights
    ``heights`` = (toe, arch) [m] (NaN: retracted), with the action values ``u_toe``,
    ``u_arch`` (in [-1, 1], clipped) setting the swing foot's heights. ``out`` is
    ``walk_step``'s buffer; the observation that follows goes into ``obs`` (float32).

    A non-finite action value changes nothing and returns the fall code ``BAD_ACTION``.
    Otherwise a finite end state (a post-strike state, or the state at a fall) is written
    back into ``state``. After a heel strike with a finite state the swing foot's new
    heights are written into ``heights`` (now the stance foot's) and the observation is
    the new state with them; otherwise (a fall, or a non-finite state) it is the state the
    step ended in (finite) or began in (non-finite), with the old heights.

    Returns (fall code, the contacts as ``contact_key`` packs them, duration [s], energy
    lost [J], pivot switches that would not lift, step length [m], speed [m/s], toe,
    arch). The fall code is ``NO_FALL`` after a heel strike, ``walk_step``'s end code at
    a fall, ``NON_FINITE`` for a heel strike into a non-finite state; duration and energy
    are 0 when not finite; step length and speed are 0 at a fall; toe and arch are the
    stance heights after the step [m], None when retracted."""
    if not (math.isfinite(u_toe) and math.isfinite(u_arch)):
        return BAD_ACTION, 0, 0.0, 0.0, 0, 0.0, 0.0, None, None
    new_toe = scaled_height(u_toe, cfg[C_TOE_LO], cfg[C_TOE_HALF])
    new_arch = scaled_height(u_arch, cfg[C_ARCH_LO], cfg[C_ARCH_HALF])
    off = np.empty((3, 3))
    fill_offsets(cfg[C_LFX], cfg[C_W], heights[0], heights[1], off)
    code = walk_step(state, par, off, cfg[C_RTOL], cfg[C_ATOL], np.empty(0),
                     np.empty((0, 6)), np.zeros(1, dtype=np.int64), np.empty((0, 3)),
                     np.empty((0, 3)), np.zeros(3), out)
    finite = True
    for i in range(6):
        if not math.isfinite(out[O_Y + i]):
            finite = False
    fall = code
    if finite:
        state[:] = out[O_Y:O_Y + 6]  # (walk_step works on a copy of its start state)
        if code == G_HEEL:
            fall = NO_FALL
            heights[0], heights[1] = new_toe, new_arch
    elif code == G_HEEL:
        fall = NON_FINITE
    observe(state, cfg, heights[0], heights[1], obs)
    duration = out[O_T] if math.isfinite(out[O_T]) else 0.0
    energy = out[O_LOST] * cfg[C_MH]
    if not math.isfinite(energy):
        energy = 0.0
    length = speed = 0.0
    if fall == NO_FALL:
        length = out[O_HEEL]
        if duration > 0.0:
            speed = length / duration
    toe = None if math.isnan(heights[0]) else heights[0]
    arch = None if math.isnan(heights[1]) else heights[1]
    return (fall, contact_key(out, int(out[O_NEV])), duration, energy, int(out[O_NONLIFT]),
            length, speed, toe, arch)
