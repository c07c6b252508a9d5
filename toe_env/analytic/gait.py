"""Periodic gaits: fixed points of the step-to-step map and their Floquet multipliers.

The step map takes a post-strike state to the next post-strike state (coordinates
mirrored each step, so a period-one fixed point is a symmetric gait). Its image lies on
the manifold of post-strike states (the new swing foot's momentum fixed by the strike),
so its Jacobian has trivial zero eigenvalues; ``DP - I`` stays invertible and plain
Newton works on the full state. The Jacobian is a central finite difference of the
compiled step map.

In the planar limit the state is (theta, phi, theta_dot, phi_dot); alpha = alpha_dot = 0.

:func:`find_gait` is Newton from one guess; :func:`search_gaits` is the search for every
gait (Newton from continuation guesses and a seeded Sobol sample, duplicates merged) and
:func:`continue_gait` follows one gait through values of the slope, a height or k.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from . import _cache
from .params import NO_TOE, AnalyticWalkerParams, FootHeights, ParameterError
from .simulator import AnalyticWalker

PLANAR_IDX = np.array([0, 1, 3, 4])
FULL_IDX = np.arange(6)


class GaitNotFound(RuntimeError):
    """Newton did not converge to a periodic gait."""


@dataclass
class Gait:
    """A period-one gait of the step map."""

    state: np.ndarray
    """Post-strike fixed point (theta, phi, alpha, theta_dot, phi_dot, alpha_dot)."""
    multipliers: np.ndarray
    """Eigenvalues of the step map's Jacobian at the fixed point (complex), largest first."""
    jacobian: np.ndarray
    period: float
    """Step time [s]."""
    step_length: float
    """[m]"""
    energy_lost: float
    """Energy lost per step [J] (equals the potential energy released by the slope)."""
    contacts: tuple[str, ...]
    residual: float
    iterations: int
    slope: float
    planar: bool

    @property
    def speed(self) -> float:
        """Mean down-slope speed [m/s]."""
        return self.step_length / self.period

    @property
    def max_multiplier(self) -> float:
        """Largest modulus among the multipliers (< 1: stable)."""
        return float(np.max(np.abs(self.multipliers)))

    @property
    def stable(self) -> bool:
        return self.max_multiplier < 1.0

    @property
    def pivots(self) -> tuple[str, ...]:
        """The points that carry each stance, in order: the heel at landing, then the
        contacts (a period-one gait uses the same on every stance)."""
        return ("heel",) + tuple(self.contacts)

    def scaled_state(self, params: AnalyticWalkerParams) -> np.ndarray:
        """The fixed point with rates in Garcia's time unit sqrt(l/g)."""
        out = self.state.copy()
        out[3:] *= math.sqrt(params.l / params.g)
        return out

    def as_dict(self, params: AnalyticWalkerParams | None = None) -> dict:
        d = {
            "slope_rad": self.slope, "planar": self.planar, "state": self.state.tolist(),
            "multipliers_real": self.multipliers.real.tolist(),
            "multipliers_imag": self.multipliers.imag.tolist(),
            "max_multiplier": self.max_multiplier, "stable": self.stable,
            "period_s": self.period, "step_length_m": self.step_length,
            "speed_m_per_s": self.speed, "energy_lost_J": self.energy_lost,
            "contacts": list(self.contacts), "pivots": list(self.pivots), "residual": self.residual,
            "iterations": self.iterations,
        }
        if params is not None:
            d["state_scaled"] = self.scaled_state(params).tolist()
        return d


def reduced_index(walker: AnalyticWalker) -> np.ndarray:
    """Indices of the reduced state in the full 6-vector (4 planar, 6 in 3D)."""
    return PLANAR_IDX if walker.params.planar else FULL_IDX


def step_map(walker: AnalyticWalker, x: np.ndarray, heights: FootHeights) -> tuple[np.ndarray, bool]:
    """Reduced step map: returns (next reduced state, fell)."""
    idx = reduced_index(walker)
    y = np.zeros(6)
    y[idx] = x
    res = walker.step(y, heights)
    return res.state[idx], res.fell


def jacobian(walker: AnalyticWalker, x: np.ndarray, heights: FootHeights, eps: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian of the reduced step map."""
    n = x.size
    J = np.empty((n, n))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = eps * max(1.0, abs(x[j]))
        fp, fell_p = step_map(walker, x + dx, heights)
        fm, fell_m = step_map(walker, x - dx, heights)
        if fell_p or fell_m:
            raise GaitNotFound("the walker falls within the finite-difference stencil")
        J[:, j] = (fp - fm) / (2.0 * dx[j])
    return J


def garcia_guess(params: AnalyticWalkerParams, slope: float) -> np.ndarray:
    """Garcia et al. 1998's small-slope approximation of the fixed point (theta ~ 0.97
    gamma^(1/3), theta_dot ~ -0.961 gamma^(1/3) sqrt(g/l)), in SI units; good enough to
    start Newton on a planar or 3D walker."""
    th = 0.970 * slope ** (1.0 / 3.0) if slope > 0 else 0.2
    s = math.sqrt(params.g / params.l)
    thd = -0.961 * slope ** (1.0 / 3.0) * s if slope > 0 else -0.2 * s
    return np.array([th, 2 * th, 0.0, thd, thd * (1 - math.cos(2 * th)), 0.0])


def multipliers(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues of a step-to-step (Floquet) matrix, largest modulus first."""
    ev = np.linalg.eigvals(matrix)
    return ev[np.argsort(-np.abs(ev))]


def find_gait(walker: AnalyticWalker, heights: FootHeights = NO_TOE, guess=None, tol: float = 1e-10,
              max_iter: int = 40) -> Gait:
    """Newton's method on ``P(x) - x = 0``; raises :class:`GaitNotFound`."""
    idx = reduced_index(walker)
    y0 = np.asarray(guess if guess is not None else garcia_guess(walker.params, walker.slope),
                    dtype=float)
    if y0.shape != (6,):
        raise ValueError(f"guess must be a full state of shape (6,), got {y0.shape}")
    x = y0[idx].copy()
    residual = math.inf
    for it in range(1, max_iter + 1):
        fx, fell = step_map(walker, x, heights)
        if fell:
            raise GaitNotFound(f"the walker falls from the iterate {x.tolist()} (iteration {it})")
        r = fx - x
        residual = float(np.max(np.abs(r)))
        if residual < tol:
            break
        J = jacobian(walker, x, heights)
        dx = np.linalg.solve(J - np.eye(x.size), -r)
        # Damp long steps: the basin of Newton is small for unstable gaits.
        scale = min(1.0, 0.2 / max(1e-300, float(np.max(np.abs(dx)))))
        x = x + scale * dx
        if not np.all(np.isfinite(x)):
            raise GaitNotFound("Newton diverged")
    else:
        raise GaitNotFound(f"no convergence in {max_iter} iterations (residual {residual:.3g})")
    J = jacobian(walker, x, heights)
    mult = multipliers(J)
    y = np.zeros(6)
    y[idx] = x
    res = walker.step(y, heights)
    return Gait(state=y, multipliers=mult, jacobian=J, period=res.duration,
                step_length=res.step_length, energy_lost=res.energy_lost,
                contacts=res.contacts, residual=residual, iterations=it,
                slope=walker.slope, planar=bool(walker.params.planar))


#: Ranges of the multi-start sample (:func:`sample_guesses`): stance angle theta and roll
#: alpha [rad], their rates [rad per sqrt(l/g)]. theta < 0 (hip downhill of the stance
#: heel) is where the short gaits live whose landing foot rolls over its toe tip at once;
#: alpha of both signs reaches the arch pivot (outward roll) and the heel-only stances.
GUESS_RANGES = {"theta": (-0.45, 0.45), "alpha": (-0.3, 0.3), "theta_dot": (-1.2, 0.6),
                "alpha_dot": (-1.0, 1.0)}

#: Two converged gaits closer than this in every state component [rad, rad/s] are one.
SAME_GAIT_TOL = 1e-6

#: Failures of one Newton start that mean "no gait from here" (any other error is a bug).
_NO_GAIT = (GaitNotFound, ParameterError, np.linalg.LinAlgError)


def sample_guesses(params: AnalyticWalkerParams, n: int, seed: int = 0,
                   ranges: dict | None = None) -> np.ndarray:
    """``n`` starting states (n, 6) for :func:`search_gaits`: a scrambled Sobol sample
    (``scipy.stats.qmc.Sobol``, seeded) of (theta, alpha, theta_dot, alpha_dot) over
    ``ranges`` (default :data:`GUESS_RANGES`; rates in Garcia's unit sqrt(l/g), turned to
    rad/s here), with the swing leg placed as at a level heel strike, ``phi = 2 theta``,
    and ``phi_dot = theta_dot (1 - cos 2 theta)`` (Garcia's post-strike swing rate). In the
    planar model alpha = alpha_dot = 0 (the sample is then over theta and theta_dot)."""
    from scipy.stats import qmc

    if int(n) != n or n < 0:
        raise ValueError(f"n (the number of starts) must be an integer >= 0, got {n!r}")
    r = dict(GUESS_RANGES, **(ranges or {}))
    for name, (lo, hi) in r.items():
        if name not in GUESS_RANGES or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"ranges[{name!r}] must be a known name with finite lo < hi, "
                             f"got {(lo, hi)!r}")
    n = int(n)
    out = np.zeros((n, 6))
    if n == 0:
        return out
    names = ("theta", "theta_dot") if params.planar else ("theta", "alpha", "theta_dot",
                                                          "alpha_dot")
    # Sobol points come in powers of two: draw the next one up and keep the first n (the
    # first n of a seeded sequence, so n + 1 starts extend n starts)
    m = 1 << max(0, (n - 1).bit_length())
    u = qmc.Sobol(len(names), scramble=True, seed=seed).random(m)[:n]
    lo = np.array([r[k][0] for k in names])
    hi = np.array([r[k][1] for k in names])
    v = dict(zip(names, (lo + u * (hi - lo)).T, strict=True))
    rate = math.sqrt(params.g / params.l)
    th, thd = v["theta"], v["theta_dot"] * rate
    out[:, 0], out[:, 1], out[:, 3] = th, 2.0 * th, thd
    out[:, 4] = thd * (1.0 - np.cos(2.0 * th))
    if not params.planar:
        out[:, 2], out[:, 5] = v["alpha"], v["alpha_dot"] * rate
    return out


@dataclass
class GaitSearch:
    """What :func:`search_gaits` found at one walker, slope and heights."""

    gaits: list[Gait]
    """The distinct gaits, least unstable (smallest largest multiplier) first."""
    n_starts: int
    """Newton starts tried (continuation guesses and the sample)."""
    n_converged: int
    """Starts that converged (duplicates included)."""
    seed: int
    ranges: dict
    """The sample's ranges (:data:`GUESS_RANGES` with overrides)."""

    @property
    def found(self) -> bool:
        return bool(self.gaits)

    def as_dict(self) -> dict:
        return {"n_starts": self.n_starts, "n_converged": self.n_converged,
                "n_gaits": len(self.gaits), "seed": self.seed,
                "ranges": {k: list(v) for k, v in self.ranges.items()}}


def merge_gaits(gaits, tol: float = SAME_GAIT_TOL) -> list[Gait]:
    """The distinct gaits of ``gaits`` (a gait within ``tol`` of an earlier one in every
    state component is dropped), least unstable first."""
    out: list[Gait] = []
    for g in gaits:
        if not any(np.max(np.abs(g.state - h.state)) < tol for h in out):
            out.append(g)
    return sorted(out, key=lambda g: g.max_multiplier)


def search_gaits(walker: AnalyticWalker, heights: FootHeights = NO_TOE, n_starts: int = 64,
                 seed: int = 0, guesses=(), ranges: dict | None = None, tol: float = 1e-10,
                 max_iter: int = 40) -> GaitSearch:
    """Every period-one gait that Newton (:func:`find_gait`) reaches from ``guesses``
    (e.g. neighbours' gaits: continuation) and from ``n_starts`` starts of
    :func:`sample_guesses` (seeded: the same starts give the same gaits), merged by
    :func:`merge_gaits`. Heights outside their ranges raise ``ParameterError`` here,
    before any start (a start that fails is skipped, bad heights fail every start)."""
    heights.validate(walker.params)
    starts = [np.asarray(g, dtype=float) for g in guesses if g is not None]
    starts += list(sample_guesses(walker.params, n_starts, seed, ranges))
    found = []
    for y0 in starts:
        try:
            found.append(find_gait(walker, heights, guess=y0, tol=tol, max_iter=max_iter))
        except _NO_GAIT:
            continue
    return GaitSearch(gaits=merge_gaits(found), n_starts=len(starts),
                      n_converged=len(found), seed=seed,
                      ranges=dict(GUESS_RANGES, **(ranges or {})))


CONTINUATION_PARAMETERS = ("slope", "toe", "arch", "k")


def continue_gait(gait: Gait, params: AnalyticWalkerParams, heights: FootHeights,
                  along: str, values, tol: float = 1e-10) -> list[tuple[float, Gait]]:
    """Follow ``gait`` (found with ``params``, ``heights`` on the slope ``gait.slope``)
    through ``values`` of one parameter: ``along`` is "slope" [rad], "toe" or "arch"
    (height [m]) or "k" [m]. Newton at each value starts from the last two gaits'
    secant extrapolation, else from the last gait. Stops where Newton fails (a fold, a
    change of contacts, a fall); returns the (value, gait) pairs reached, in order."""
    if along not in CONTINUATION_PARAMETERS:
        raise ValueError(f"along must be one of {CONTINUATION_PARAMETERS}, got {along!r}")
    walker = AnalyticWalker(params, gait.slope)
    out: list[tuple[float, Gait]] = []
    start = {"slope": gait.slope, "k": params.k, "toe": heights.toe, "arch": heights.arch}
    prev = [(start[along], gait.state)]  # (a retracted height has no value: no secant)
    for v in values:
        v = float(v)
        if along == "slope":
            walker.set_slope(v)
        elif along == "k":
            walker = AnalyticWalker(params.replace(k=v), gait.slope)
        else:
            heights = heights._replace(**{along: v})
        guesses = [prev[-1][1]]
        if len(prev) == 2:
            (v0, x0), (v1, x1) = prev
            if v0 is not None and v1 is not None and v1 != v0:
                guesses.insert(0, x1 + (x1 - x0) * (v - v1) / (v1 - v0))
        g = None
        for y0 in guesses:
            try:
                g = find_gait(walker, heights, guess=y0, tol=tol)
                break
            except _NO_GAIT:
                continue
        if g is None:
            break
        out.append((v, g))
        prev = [prev[-1], (v, g.state)]
    return out


@nb.njit(cache=_cache.CACHE, nogil=True)
def _clenshaw(coef, t, idx, out):
    """``out[idx[j]] = sum_k coef[k, j] T_k(t)`` (Chebyshev polynomials T_k, Clenshaw's
    sum)."""
    n, m = coef.shape
    for j in range(m):
        b1 = 0.0
        b2 = 0.0
        for k in range(n - 1, 0, -1):
            b1, b2 = 2.0 * t * b1 - b2 + coef[k, j], b1
        out[idx[j]] = t * b1 - b2 + coef[0, j]


class GaitFamily:
    """The period-one gaits of one walker and stance heights over a slope interval, as a
    Chebyshev interpolant of the fixed point in the slope.

    The fixed point is a smooth function of the slope wherever the gait's contacts do not
    change, so a Chebyshev interpolant through ``n_nodes`` gaits found by Newton
    (:func:`find_gait`, each started from its neighbour's, or from Garcia's estimate if
    Newton fails from there) gives the fixed point at any slope of the interval without a
    search. The interpolant is checked when it is made: at the ``n_nodes - 1`` slopes
    halfway between the nodes its state must be a fixed point to ``check_tol`` (the largest
    ``|P(x) - x|`` of one step, rad and rad/s); if it is not (the contacts change within
    the interval, or no gait exists somewhere in it), :class:`GaitNotFound` is raised and
    per-slope Newton is the way.

    Args:
        params: the walker's parameters.
        heights: the stance heights the gait walks on (those of every stance).
        slopes: (lowest, highest) slope [rad], lowest < highest.
        n_nodes: interpolation nodes (Chebyshev points of the second kind, ends included).
        tol: Newton's tolerance at the nodes (:func:`find_gait`).
        check_tol: the check's tolerance at the midpoints.
        guess: a full post-strike state (6,) [rad, rad/s] where Newton at the first (lowest)
            node starts, e.g. a 3D gait that Garcia's estimate does not reach (a
            :func:`search_gaits` result); None: Garcia's estimate.

    Attributes:
        nodes: the slopes of the nodes [rad], ascending.
        residual: the largest ``|P(x) - x|`` the check found.
    """

    def __init__(self, params: AnalyticWalkerParams, heights: FootHeights,
                 slopes: tuple[float, float], n_nodes: int = 16, tol: float = 1e-10,
                 check_tol: float = 1e-9, guess=None):
        lo, hi = (float(v) for v in slopes)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"slopes must be finite with lowest < highest, got {slopes!r}")
        if int(n_nodes) != n_nodes or n_nodes < 2:
            raise ValueError(f"n_nodes must be an integer >= 2, got {n_nodes!r}")
        if not (check_tol > 0.0 and math.isfinite(check_tol)):
            raise ValueError(f"check_tol must be finite and > 0, got {check_tol!r}")
        n = int(n_nodes)
        self.params, self.heights, self.lo, self.hi = params, heights, lo, hi
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        t = np.cos(np.pi * np.arange(n - 1, -1, -1) / (n - 1))  # -1 .. 1
        self.nodes = self._mid + self._half * t
        walker = AnalyticWalker(params, float(self.nodes[0]))  # moved to each slope in turn
        self._idx = reduced_index(walker)
        xs = []
        if guess is not None:
            guess = np.asarray(guess, dtype=float)
            if guess.shape != (6,) or not np.all(np.isfinite(guess)):
                raise ValueError(f"guess must be a finite full state of shape (6,), got {guess!r}")
        for slope in self.nodes:
            walker.set_slope(slope)
            try:  # from the neighbour's gait, else from Garcia's estimate
                gait = find_gait(walker, heights, guess=guess, tol=tol)
            except GaitNotFound:
                if guess is None:
                    raise
                gait = find_gait(walker, heights, tol=tol)
            guess = gait.state
            xs.append(gait.state[self._idx])
        self._coef = np.ascontiguousarray(np.polynomial.chebyshev.chebfit(t, np.array(xs),
                                                                          n - 1))
        self.residual = 0.0
        for k in range(n - 1):
            slope = self._mid + self._half * math.cos(math.pi * (k + 0.5) / (n - 1))
            x = self.state(slope)[self._idx]
            walker.set_slope(slope)
            fx, fell = step_map(walker, x, heights)
            r = math.inf if fell else float(np.max(np.abs(fx - x)))
            self.residual = max(self.residual, r)
            if not r <= check_tol:
                raise GaitNotFound(
                    f"the interpolated gait at slope {slope:.6g} rad is no fixed point: "
                    f"|P(x) - x| = {r:.3g} > {check_tol:.3g} ({n} nodes over [{lo}, {hi}] rad)")

    def state(self, slope: float) -> np.ndarray:
        """The post-strike fixed point (6,) at ``slope`` [rad], within the interval."""
        if not self.lo <= slope <= self.hi:
            raise ValueError(f"slope {slope!r} rad is outside the family's interval "
                             f"[{self.lo}, {self.hi}] rad")
        y = np.zeros(6)
        _clenshaw(self._coef, (slope - self._mid) / self._half, self._idx, y)
        return y


# ---------------------------------------------------------------------------------------
# Gait cache: the one place where gaits are kept between searches (the envs' resets ask
# for the same gaits again and again). Kept apart from the search code above.

#: What a failed search raises; :func:`gait_state` answers None for these.
_SEARCH_ERRORS = (GaitNotFound, ParameterError, np.linalg.LinAlgError)


@functools.lru_cache(maxsize=16)
def cached_family(params: AnalyticWalkerParams, heights: FootHeights, lo: float,
                  hi: float) -> GaitFamily | None:
    """The :class:`GaitFamily` of ``params`` and ``heights`` over the slopes ``[lo, hi]``
    [rad], made once per process (the 16 latest are kept), or None where it cannot be
    made (the gait's contacts change within the range, or no gait exists somewhere in
    it). Shared by every caller: do not change it."""
    try:
        return GaitFamily(params, heights, (lo, hi))
    except _SEARCH_ERRORS:
        return None


@functools.lru_cache(maxsize=256)
def cached_gait(params: AnalyticWalkerParams, heights: FootHeights,
                slope: float) -> Gait | None:
    """:func:`find_gait` for ``params`` on ``slope`` [rad] with ``heights`` (from Garcia's
    estimate, default tolerances), once per process (the 256 latest are kept); None if no
    gait was found. Shared by every caller: do not change it."""
    try:
        return find_gait(AnalyticWalker(params, slope), heights)
    except _SEARCH_ERRORS:
        return None


def gait_state(params: AnalyticWalkerParams, heights: FootHeights, slope: float,
               family_slopes: tuple[float, float] | None = None) -> np.ndarray | None:
    """The post-strike state (6,) of the period-one gait on ``slope`` [rad] with
    ``heights`` on every stance foot, as a new array, or None if none was found.

    With ``family_slopes`` = (lo, hi) [rad], lo < hi, a slope within them is read off the
    range's :class:`GaitFamily` (no search; :func:`cached_family`) where it can be made;
    any other slope, or a range without a family, gets Newton's gait at that slope
    (:func:`cached_gait`). Both are cached per process."""
    slope = float(slope)
    if family_slopes is not None:
        lo, hi = (float(v) for v in family_slopes)
        if lo < hi and lo <= slope <= hi:
            family = cached_family(params, heights, lo, hi)
            if family is not None:
                return family.state(slope)
    gait = cached_gait(params, heights, slope)
    return None if gait is None else gait.state.copy()


@functools.lru_cache(maxsize=16)
def cached_family_from(params: AnalyticWalkerParams, heights: FootHeights, lo: float,
                       hi: float, guess: tuple[float, ...] | None = None,
                       n_starts: int = 64, seed: int = 0) -> GaitFamily | None:
    """The :class:`GaitFamily` of ``params`` and ``heights`` over ``[lo, hi]`` [rad] for a
    walker whose gait Garcia's estimate does not reach (the 3D walker): Newton at the
    lowest slope starts from ``guess`` (a full post-strike state, rad and rad/s, e.g. a
    known gait at a nearby slope); if there is none or no family follows from it, from each
    gait :func:`search_gaits` finds at ``lo`` (``n_starts`` starts, ``seed``), least
    unstable first, until one gives a family. Made once per process (the 16 latest are
    kept); None if none does. Kept apart from :func:`cached_family`, whose callers rely on
    Garcia's start."""
    starts = [] if guess is None else [np.asarray(guess, dtype=float)]
    for attempt in range(2):
        if attempt == 1:  # the guess gave no family: search the lowest slope
            found = search_gaits(AnalyticWalker(params, lo), heights, n_starts=n_starts,
                                 seed=seed)
            starts = [g.state for g in found.gaits]
        for y0 in starts:
            try:
                return GaitFamily(params, heights, (lo, hi), guess=y0)
            except _SEARCH_ERRORS:
                continue
    return None
