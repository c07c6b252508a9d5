"""The analytic env's step in one compiled call: contact offsets, the step map, observation.

:class:`~toe_env.envs.toe_walker.ToeWalkerEnv` spends one walking step (~45 µs of compiled
integration) per env step, so every microsecond of Python around it is ~2 % of the env's
time. Its usual step (decision at the heel strike, nothing recorded for rendering)
therefore calls :func:`env_step` once instead of :meth:`Walker.step
<toe_env.analytic.simulator.Walker.step>` plus Python bookkeeping. The physics is the
same: the same compiled step map (``walk_step``) on the same offsets
(``fill_offsets``), tolerances and parameters; the tests check that both paths give the
same observations, rewards and infos bit for bit.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from toe_env.analytic.dynamics import G_HEEL
from toe_env.analytic.integrator import (O_HEEL, O_LOST, O_NEV, O_NONLIFT, O_T, O_Y,
                                         fill_offsets, walk_step)

# Layout of the configuration array ``cfg`` (float64, one per env and slope).
C_RTOL, C_ATOL, C_LFX, C_W = 0, 1, 2, 3
C_N = 4            # number of state entries observed (6, or 4 for the planar model)
C_TOE_TOP = 5      # what a retracted toe shows in the observation [m]
C_ARCH_TOP = 6     # what a retracted arch shows, or NaN: no arch entry
C_SLOPE = 7        # the slope [rad], or NaN: no slope entry
C_PICK = 8         # (6,) which state entries, in order
C_LO = 14          # (6,) their lower bounds
C_HI = 20          # (6,) their upper bounds
C_SIZE = 26


def make_config(rtol: float, atol: float, l_fx: float, w: float, pick, bounds,
                toe_top: float, arch_top: float | None, slope: float | None) -> np.ndarray:
    """The ``cfg`` array of :func:`env_step`. ``bounds``: (low, high) of each observed
    state entry; ``arch_top`` / ``slope`` None when the observation has no such entry."""
    cfg = np.full(C_SIZE, math.nan)
    n = len(pick)
    cfg[C_RTOL], cfg[C_ATOL], cfg[C_LFX], cfg[C_W], cfg[C_N] = rtol, atol, l_fx, w, n
    cfg[C_TOE_TOP] = toe_top
    cfg[C_ARCH_TOP] = math.nan if arch_top is None else arch_top
    cfg[C_SLOPE] = math.nan if slope is None else slope
    cfg[C_PICK:C_PICK + n] = pick
    cfg[C_LO:C_LO + n] = [lo for lo, _ in bounds]
    cfg[C_HI:C_HI + n] = [hi for _, hi in bounds]
    return cfg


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
    if not math.isnan(cfg[C_SLOPE]):
        obs[n + 1] = cfg[C_SLOPE]


@_jit
def env_step(state, par, cfg, out, obs, toe, arch, new_toe, new_arch):
    """One walking step from the post-strike ``state`` with stance heights ``toe``,
    ``arch`` [m] (NaN: retracted) into ``out`` (``walk_step``'s buffer), and the
    observation that follows into ``obs`` (float32).

    A finite end state (a post-strike state, or the state at a fall) is written back into
    ``state``. After a heel strike with a finite state the observation is the new state
    with the swing foot's heights ``new_toe``, ``new_arch``, now on the stance foot;
    otherwise (a fall, or a non-finite state) it is the state the step ended in (finite)
    or began in (non-finite), with the old heights.
    Returns the end code of ``walk_step``, whether the end state is finite, and, read from
    ``out``, the number of events, the duration [s], the energy lost per unit hip mass
    [J/kg], the pivot switches that would not lift and the step length [m]."""
    off = np.empty((3, 3))
    fill_offsets(cfg[C_LFX], cfg[C_W], toe, arch, off)
    code = walk_step(state, par, off, cfg[C_RTOL], cfg[C_ATOL], np.empty(0),
                     np.empty((0, 6)), np.zeros(1, dtype=np.int64), np.empty((0, 3)),
                     np.empty((0, 3)), np.zeros(3), out)
    finite = True
    for i in range(6):
        if not math.isfinite(out[O_Y + i]):
            finite = False
    if finite:
        state[:] = out[O_Y:O_Y + 6]  # (walk_step works on a copy of its start state)
        if code == G_HEEL:
            toe, arch = new_toe, new_arch
    observe(state, cfg, toe, arch, obs)
    return (code, finite, int(out[O_NEV]), out[O_T], out[O_LOST], int(out[O_NONLIFT]),
            out[O_HEEL])
