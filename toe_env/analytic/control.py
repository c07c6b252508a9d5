"""The step-to-step map linearised in the state and the foot heights, and a discrete LQR
step-to-step controller on it. Physics only: no Gymnasium here.

Action timing (as in the envs, ``docs/env.md``): the heights chosen at heel strike ``k`` go on the new
swing foot and act one stance later. With ``x_k`` the post-strike state (reduced
coordinates: 4 planar, 6 in 3D), ``u_k`` the heights on the current stance foot and
``a_k`` the heights chosen now, the augmented state ``z_k = (x_k, u_k)`` evolves as

    z_{k+1} = (P(x_k, u_k), a_k)

Linearised about a period-one gait ``(x*, u*)`` with ``A = dP/dx``, ``B = dP/du``:

    dz_{k+1} = [[A, B], [0, 0]] dz_k + [[0], [I]] da_k

:class:`StepToStepLQR` solves the discrete algebraic Riccati equation of that system
(:func:`scipy.linalg.solve_discrete_are`) and sets ``a_k = u* - K dz_k``, clipped to the
heights' physical range. It is a policy: ``reset()`` and ``act(state, stance_heights)``
returning :class:`~toe_env.analytic.params.FootHeights`.

Units: angles [rad], rates [rad/s], heights [m]. The default weights measure the rates in
Garcia's time unit ``sqrt(l/g)`` so that angle and rate errors weigh alike.

Differentiability: the linearisation needs every contact of the nominal stance to be
transversal. An arch at height 0 touches at the start of the stance (not differentiable);
use a nominal arch height whose contact happens during the stance, or leave the arch out of
``inputs`` (it then stays at its nominal value, possibly retracted).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .gait import Gait, multipliers, reduced_index, step_map  # noqa: F401  (step_map: re-export)
from .params import FootHeights, ParameterError
from .simulator import AnalyticWalker

INPUT_NAMES = ("toe", "arch")
SCHEMES = ("central", "forward", "central4")


class ControlError(ValueError):
    """Bad input to the linearisation or the controller; the message names the problem."""


def _check_inputs(inputs: Sequence[str], walker: AnalyticWalker) -> tuple[str, ...]:
    inputs = tuple(inputs)
    if not inputs:
        raise ControlError("inputs must name at least one of 'toe', 'arch'")
    for name in inputs:
        if name not in INPUT_NAMES:
            raise ControlError(f"unknown input {name!r}; inputs are among {INPUT_NAMES}")
    if len(set(inputs)) != len(inputs):
        raise ControlError(f"inputs {inputs} repeat a name")
    if "arch" in inputs and walker.params.planar:
        raise ControlError("the planar model has no arch; use inputs=('toe',)")
    return inputs


def height_ranges(walker: AnalyticWalker, inputs: Sequence[str]) -> np.ndarray:
    """(m, 2) array of [low, high] [m] for each input."""
    p = walker.params
    rng = {"toe": p.toe_height_range(), "arch": p.arch_height_range()}
    return np.array([rng[n] for n in inputs], dtype=float)


def heights_vector(heights: FootHeights, inputs: Sequence[str]) -> np.ndarray:
    """The inputs' heights [m] as a vector; raises if one of them is retracted."""
    out = []
    for n in inputs:
        h = getattr(heights, n)
        if h is None:
            raise ControlError(f"the {n} is retracted in {heights}; a controlled input needs "
                               "a nominal height in metres")
        out.append(float(h))
    return np.array(out)


def heights_from_vector(u: np.ndarray, inputs: Sequence[str], base: FootHeights) -> FootHeights:
    """``base`` with the inputs replaced by the entries of ``u`` [m]."""
    vals = {"toe": base.toe, "arch": base.arch}
    for n, v in zip(inputs, np.asarray(u, dtype=float), strict=True):
        vals[n] = float(v)
    return FootHeights(toe=vals["toe"], arch=vals["arch"])


@dataclass
class Linearization:
    """``P(x* + dx, u* + du) ~ f0 + A dx + B du`` in reduced coordinates."""

    x: np.ndarray
    """Reduced state the map was linearised at [rad, rad/s]."""
    u: np.ndarray
    """Input heights there [m]."""
    inputs: tuple[str, ...]
    heights: FootHeights
    """Full nominal heights (inputs and the fixed rest)."""
    f0: np.ndarray
    """``P(x, u)``."""
    A: np.ndarray
    """dP/dx, (n, n)."""
    B: np.ndarray
    """dP/du, (n, m) [per m]."""
    eps: float
    scheme: str

    def predict(self, dx: np.ndarray, du: np.ndarray | None = None) -> np.ndarray:
        """Linear prediction of ``P(x + dx, u + du)``."""
        out = self.f0 + self.A @ np.asarray(dx, float)
        if du is not None:
            out = out + self.B @ np.asarray(du, float)
        return out

    def augmented(self) -> tuple[np.ndarray, np.ndarray]:
        """(Az, Bz) of the delayed-action system ``z = (x, u)``."""
        return augment(self.A, self.B)


def _difference(fun: Callable[[np.ndarray], np.ndarray], v: np.ndarray, steps: np.ndarray,
                scheme: str) -> np.ndarray:
    cols = []
    f0 = fun(v) if scheme == "forward" else None
    for j in range(v.size):
        h = steps[j]
        e = np.zeros(v.size)
        e[j] = h
        if scheme == "central":
            cols.append((fun(v + e) - fun(v - e)) / (2 * h))
        elif scheme == "forward":
            cols.append((fun(v + e) - f0) / h)
        else:  # central4: fourth-order central difference
            cols.append((-fun(v + 2 * e) + 8 * fun(v + e) - 8 * fun(v - e) + fun(v - 2 * e))
                        / (12 * h))
    return np.column_stack(cols)


def linearize(walker: AnalyticWalker, x, heights: FootHeights, inputs: Sequence[str] = ("toe",),
              eps: float = 1e-6, scheme: str = "central") -> Linearization:
    """Finite-difference ``A = dP/dx`` and ``B = dP/du`` of the step map at ``(x, heights)``.

    Args:
        walker: the walker (its slope and parameters).
        x: reduced state (4 planar / 6 in 3D) or a full 6-state [rad, rad/s].
        heights: nominal heights; the ``inputs`` must not be retracted.
        inputs: which heights are inputs, among ("toe", "arch").
        eps: relative step (times max(1, |value|) for states; times the input's range for
            heights) [-]; valid [1e-9, 1e-2].
        scheme: "central" (2nd order), "central4" (4th order) or "forward" (1st order).

    Raises :class:`ControlError` if the walker falls inside the stencil, or if a contact
    changes (the toe or arch touches on one side of the stencil and not the other: the map
    is not differentiable there).
    """
    inputs = _check_inputs(inputs, walker)
    if scheme not in SCHEMES:
        raise ControlError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
    if not (math.isfinite(eps) and 1e-9 <= eps <= 1e-2):
        raise ControlError(f"eps = {eps!r} must lie in [1e-9, 1e-2]")
    idx = reduced_index(walker)
    x = np.asarray(x, dtype=float)
    if x.shape == (6,) and idx.size != 6:
        x = x[idx]
    if x.shape != (idx.size,):
        raise ControlError(f"x must have shape ({idx.size},) or (6,), got {x.shape}")
    u = heights_vector(heights, inputs)
    rng = height_ranges(walker, inputs)
    y = np.zeros(6)
    y[idx] = x
    nominal = walker.step(y, heights)
    if nominal.fell:
        raise ControlError(f"the walker falls ({nominal.fall_reason}) from the nominal state")
    contacts0 = nominal.contacts

    def checked_step(xx, hh, what):
        yy = np.zeros(6)
        yy[idx] = xx
        res = walker.step(yy, hh)
        if res.fell:
            raise ControlError("the walker falls within the finite-difference stencil")
        if res.contacts != contacts0:
            raise ControlError(f"the contacts change within the stencil ({contacts0} -> "
                               f"{res.contacts}): the step map is not differentiable {what}")
        return res.state[idx]

    def fx(xx):
        return checked_step(xx, heights, "here")

    def fu(uu):
        return checked_step(x, heights_from_vector(uu, inputs, heights),
                            "in the heights here (choose a nominal height whose contact "
                            "happens during the stance)")

    A = _difference(fx, x, eps * np.maximum(1.0, np.abs(x)), scheme)
    B = _difference(fu, u, eps * (rng[:, 1] - rng[:, 0]), scheme)
    return Linearization(x=x, u=u, inputs=inputs, heights=heights, f0=nominal.state[idx],
                         A=A, B=B, eps=eps, scheme=scheme)


def augment(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The delayed-action system: ``z = (x, u)``, ``z+ = [[A, B], [0, 0]] z + [[0], [I]] a``."""
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = B.shape
    if A.shape != (n, n):
        raise ControlError(f"A must be ({n}, {n}) to match B {B.shape}, got {A.shape}")
    Az = np.zeros((n + m, n + m))
    Az[:n, :n] = A
    Az[:n, n:] = B
    Bz = np.zeros((n + m, m))
    Bz[n:, :] = np.eye(m)
    return Az, Bz


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Discrete LQR: gain ``K`` (u = -K z) and the Riccati solution ``S``."""
    A, B, Q, R = (np.atleast_2d(np.asarray(M, float)) for M in (A, B, Q, R))
    for name, M in (("Q", Q), ("R", R)):
        if M.shape[0] != M.shape[1] or not np.all(np.isfinite(M)):
            raise ControlError(f"{name} must be a finite square matrix, got shape {M.shape}")
        if not np.allclose(M, M.T):
            raise ControlError(f"{name} must be symmetric")
    if Q.shape != A.shape or R.shape != (B.shape[1], B.shape[1]):
        raise ControlError(f"Q {Q.shape} must match A {A.shape} and R {R.shape} the inputs "
                           f"({B.shape[1]})")
    if np.min(np.linalg.eigvalsh(R)) <= 0:
        raise ControlError("R must be positive definite")
    try:
        S = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ControlError(f"the Riccati equation has no stabilising solution ({exc}); the "
                           "unstable modes may be unreachable from the inputs") from None
    K = np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
    return K, S


def default_weights(walker: AnalyticWalker, inputs: Sequence[str], roll_weight: float = 10.0,
                    input_weight: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Q on z = (x, u) and R on the chosen heights.

    Angles weigh 1 per rad^2, rates 1 per (rad per time unit sqrt(l/g))^2, the roll angle
    and rate ``roll_weight`` times that; the heights in z are not penalised; R is
    ``input_weight`` per (height / range)^2.
    """
    idx = reduced_index(walker)
    T = math.sqrt(walker.params.l / walker.params.g)
    w = np.array([1.0, 1.0, roll_weight, T * T, T * T, roll_weight * T * T])[idx]
    m = len(inputs)
    Q = np.diag(np.concatenate([w, np.zeros(m)]))
    span = height_ranges(walker, inputs)
    span = span[:, 1] - span[:, 0]
    R = np.diag(input_weight / span**2)
    return Q, R


def _lqr_heights(K, dx, u, u_star, ranges) -> tuple[np.ndarray, bool]:
    """``u* - K (dx, u - u*)`` clipped to the heights' ranges; and whether it was clipped."""
    a = u_star - K @ np.concatenate([dx, u - u_star])
    clipped = np.clip(a, ranges[:, 0], ranges[:, 1])
    return clipped, bool(np.any(clipped != a))


class StepToStepLQR:
    """Discrete LQR step-to-step controller of the foot heights about a period-one gait.

    Args:
        walker: the walker (slope, parameters).
        gait_state: the gait's post-strike fixed point (6-state or reduced) [rad, rad/s].
        nominal: the gait's heights (the inputs must have a height; other heights stay).
        inputs: controlled heights, among ("toe", "arch").
        Q, R: weights on z = (x, u) and on the chosen heights; default
            :func:`default_weights`.
        eps, scheme: of the finite-difference linearisation (:func:`linearize`).

    Use: ``reset()`` at the start of an episode, then at each heel strike
    ``act(state, stance_heights)`` with the post-strike state and the heights now on the
    stance foot; it returns the heights for the swing foot (acting from the next heel
    strike), clipped to ``AnalyticWalkerParams.toe_height_range()`` / ``arch_height_range()``.
    """

    def __init__(self, walker: AnalyticWalker, gait_state, nominal: FootHeights,
                 inputs: Sequence[str] = ("toe",), Q=None, R=None, eps: float = 1e-6,
                 scheme: str = "central", name: str = "LQR"):
        self.walker = walker
        self.inputs = _check_inputs(inputs, walker)
        self.nominal = nominal
        self.lin = linearize(walker, gait_state, nominal, self.inputs, eps=eps, scheme=scheme)
        resid = float(np.max(np.abs(self.lin.f0 - self.lin.x)))
        if resid > 1e-6:
            raise ControlError(f"gait_state is not a fixed point of the step map for these "
                               f"heights (|P(x) - x| = {resid:.3g})")
        Qd, Rd = default_weights(walker, self.inputs)
        self.Q = Qd if Q is None else np.atleast_2d(np.asarray(Q, float))
        self.R = Rd if R is None else np.atleast_2d(np.asarray(R, float))
        self.Az, self.Bz = self.lin.augmented()
        self.K, self.S = dlqr(self.Az, self.Bz, self.Q, self.R)
        self.range = height_ranges(walker, self.inputs)
        self.name = name
        self.n_clipped = 0
        self._last: np.ndarray | None = None

    @classmethod
    def from_gait(cls, walker: AnalyticWalker, gait: Gait, nominal: FootHeights, **kw) -> StepToStepLQR:
        return cls(walker, gait.state, nominal, **kw)

    @property
    def x_star(self) -> np.ndarray:
        return self.lin.x

    @property
    def u_star(self) -> np.ndarray:
        return self.lin.u

    def closed_loop_matrix(self) -> np.ndarray:
        return self.Az - self.Bz @ self.K

    def closed_loop_multipliers(self) -> np.ndarray:
        """Eigenvalues of the linear closed loop on z, largest modulus first."""
        return multipliers(self.closed_loop_matrix())

    def open_loop_multipliers(self) -> np.ndarray:
        return multipliers(self.lin.A)

    def reset(self) -> None:
        self.n_clipped = 0
        self._last = None

    def act_vector(self, state, stance_u=None) -> np.ndarray:
        """Heights vector [m] for the swing foot from the post-strike ``state`` (6 or
        reduced) and the stance foot's input heights ``stance_u`` [m] (default: the last
        action, or the nominal at the first call)."""
        idx = reduced_index(self.walker)
        s = np.asarray(state, dtype=float)
        if s.shape == (6,) and idx.size != 6:
            s = s[idx]
        if s.shape != (idx.size,) or not np.all(np.isfinite(s)):
            raise ControlError(f"state must be finite with shape ({idx.size},) or (6,), got "
                               f"{np.asarray(state).shape}")
        if stance_u is None:
            u = self.u_star if self._last is None else self._last
        else:
            u = np.asarray(stance_u, dtype=float).reshape(-1)
            if u.shape != (len(self.inputs),) or not np.all(np.isfinite(u)):
                raise ControlError(f"stance heights must be {len(self.inputs)} finite "
                                   f"values {self.inputs}, got {stance_u!r}")
        clipped, hit = _lqr_heights(self.K, s - self.x_star, u, self.u_star, self.range)
        self.n_clipped += hit
        self._last = clipped
        return clipped

    def act(self, state, stance_heights: FootHeights | Sequence[float] | None = None) -> FootHeights:
        """Heights for the swing foot (they act from the next heel strike)."""
        stance_u: np.ndarray | Sequence[float] | None
        if isinstance(stance_heights, FootHeights):
            stance_u = heights_vector(stance_heights, self.inputs)
        else:
            stance_u = stance_heights
        return heights_from_vector(self.act_vector(state, stance_u), self.inputs, self.nominal)

    def as_dict(self) -> dict:
        return _controller_dict(self, "lqr", {"x_star": self.x_star.tolist()})


def _controller_dict(ctrl: StepToStepLQR | MidStanceLQR, kind: str, fixed_point: dict) -> dict:
    """``ctrl.as_dict()``: its ``kind``, name and inputs, its ``fixed_point`` entries, then
    the nominal heights, the gain, the weights and the largest multipliers."""
    return {"kind": kind, "name": ctrl.name, "inputs": list(ctrl.inputs), **fixed_point,
            "u_star": ctrl.u_star.tolist(), "K": ctrl.K.tolist(),
            "Q_diag": np.diag(ctrl.Q).tolist(), "R_diag": np.diag(ctrl.R).tolist(),
            "open_loop_max": float(np.max(np.abs(ctrl.open_loop_multipliers()))),
            "closed_loop_max": float(np.max(np.abs(ctrl.closed_loop_multipliers())))}


# --------------------------------------------------------------------------------------
# Decisions at mid-stance.

def mid_stance_theta(walker: AnalyticWalker, gait_state, heights: FootHeights) -> float:
    """The stance angle theta [rad] of the gait from the post-strike ``gait_state`` (6,)
    with ``heights`` on the stance foot, halfway through its step time: a mid-stance for
    gaits whose theta never falls through 0 (the 3D toe gaits, whose stance starts with
    the hip already ahead of the foot), and one that halves the delay between the heel
    strike and the next landing for any gait. ``ControlError`` if the step falls."""
    res = walker.step(gait_state, heights)
    if res.fell:
        raise ControlError(f"the gait's step falls ({res.fall_reason}): it has no mid-stance")
    try:
        return float(walker.state_at(gait_state, heights, 0.5 * res.duration)[0])
    except ParameterError as exc:
        raise ControlError(f"no state halfway through the gait's step: {exc}") from None


def mid_stance_map(walker: AnalyticWalker, m: np.ndarray, stance: FootHeights,
                   landing: FootHeights, resume: dict | None = None, theta_mid: float = 0.0
                   ) -> tuple[np.ndarray | None, dict, tuple, bool]:
    """Mid-stance to mid-stance: from the mid-stance state ``m`` (full 6-state) with
    ``stance`` heights on the stance foot (``resume``: its pivot and the points that
    touched before mid-stance, :meth:`AnalyticStepResult.resume_at_mid`), finish the stance, land
    the swing foot with ``landing`` heights and run to the next mid-stance (theta falling
    through ``theta_mid`` [rad]). Returns (next mid-stance state or None, its ``resume``,
    the contacts of both halves, fell)."""
    first = walker.step(m, stance, **(resume or {}))
    if first.fell:
        return None, {}, first.contacts, True
    second = walker.step(first.state, landing, theta_mid=theta_mid)
    contacts = first.contacts + ("|",) + second.contacts_before_mid()
    if second.mid_state is None:
        return None, {}, contacts, True
    return second.mid_state, second.resume_at_mid(), contacts, False


class MidStanceLQR:
    """The LQR step-to-step controller with the decision at mid-stance.

    The observation is the state ``m`` at mid-stance (theta falling through
    ``theta_mid`` [rad], the swing foot in the air) and the action sets the heights of the
    foot that lands at the end of this stance: half a step less delay than
    :class:`StepToStepLQR`. The map is ``m+ = G(m, u, a)`` with ``u`` the stance foot's
    heights (a pin that has not touched by mid-stance acts after it; one that has moved
    the pivot) and ``a`` the landing foot's, so on ``z = (m, u)``:
    ``z+ = [[A, B_u], [0, 0]] z + [[B_a], [I]] a``. Same arguments and weights as
    :class:`StepToStepLQR`; ``gait_state`` is the gait's post-strike fixed point.
    ``theta_mid`` = 0 (default) is the hip over the stance foot; a gait whose stance
    starts with theta < 0 needs another one, e.g. :func:`mid_stance_theta`.
    """

    def __init__(self, walker: AnalyticWalker, gait_state, nominal: FootHeights,
                 inputs: Sequence[str] = ("toe",), Q=None, R=None, eps: float = 1e-6,
                 name: str = "LQR (mid-stance)", theta_mid: float = 0.0):
        self.walker = walker
        self.inputs = _check_inputs(inputs, walker)
        self.nominal = nominal
        self.name = name
        idx = reduced_index(walker)
        self._idx = idx
        y = np.zeros(6)
        g = np.asarray(gait_state, float)
        y[idx] = g[idx] if g.shape == (6,) else g
        self.theta_mid = float(theta_mid)
        """Where mid-stance is: theta falling through it [rad]."""
        res = walker.step(y, nominal, theta_mid=self.theta_mid)
        if res.fell or res.mid_state is None:
            raise ControlError(f"the walker does not reach mid-stance (theta falling through "
                               f"theta_mid = {self.theta_mid:.6g} rad) on the nominal gait "
                               f"(its stance starts at theta = {y[0]:.6g} rad)")
        m_star = res.mid_state
        self.resume = res.resume_at_mid()
        m_next, _, contacts0, fell = mid_stance_map(walker, m_star, nominal, nominal,
                                                    self.resume, self.theta_mid)
        if fell or float(np.max(np.abs(m_next - m_star))) > 1e-6:
            raise ControlError("gait_state is not a fixed point of the mid-stance map for "
                               "these heights")
        self.m_star = m_star[idx]
        self.u_star = heights_vector(nominal, self.inputs)
        rng = height_ranges(walker, self.inputs)
        self.range = rng

        def G(mm, uu, aa):
            full = np.zeros(6)
            full[idx] = mm
            out, _, contacts, fell = mid_stance_map(
                walker, full, heights_from_vector(uu, self.inputs, nominal),
                heights_from_vector(aa, self.inputs, nominal), self.resume, self.theta_mid)
            if fell:
                raise ControlError("the walker falls within the finite-difference stencil")
            if contacts != contacts0:
                raise ControlError(f"the contacts change within the stencil ({contacts0} -> "
                                   f"{contacts}): the map is not differentiable here")
            return out[idx]

        u0 = self.u_star
        xs = eps * np.maximum(1.0, np.abs(self.m_star))
        us = eps * (rng[:, 1] - rng[:, 0])
        self.A = _difference(lambda v: G(v, u0, u0), self.m_star, xs, "central")
        self.B_u = _difference(lambda v: G(self.m_star, v, u0), u0, us, "central")
        self.B_a = _difference(lambda v: G(self.m_star, u0, v), u0, us, "central")
        n, mdim = self.A.shape[0], len(self.inputs)
        self.Az = np.zeros((n + mdim, n + mdim))
        self.Az[:n, :n] = self.A
        self.Az[:n, n:] = self.B_u
        self.Bz = np.vstack([self.B_a, np.eye(mdim)])
        Qd, Rd = default_weights(walker, self.inputs)
        self.Q = Qd if Q is None else np.atleast_2d(np.asarray(Q, float))
        self.R = Rd if R is None else np.atleast_2d(np.asarray(R, float))
        self.K, self.S = dlqr(self.Az, self.Bz, self.Q, self.R)
        self.n_clipped = 0

    def closed_loop_multipliers(self) -> np.ndarray:
        """Eigenvalues of the linear closed loop on z, largest modulus first."""
        return multipliers(self.Az - self.Bz @ self.K)

    def open_loop_multipliers(self) -> np.ndarray:
        """Eigenvalues of the mid-stance map's ``A`` (fixed heights), largest first."""
        return multipliers(self.A)

    def reset(self) -> None:
        self.n_clipped = 0

    def as_dict(self) -> dict:
        return _controller_dict(self, "lqr-mid-stance", {"theta_mid": self.theta_mid,
                                                         "m_star": self.m_star.tolist()})

    def act(self, mid_state, stance_heights: FootHeights) -> FootHeights:
        """Heights for the foot landing at the end of this stance."""
        s = np.asarray(mid_state, dtype=float)
        s = s[self._idx] if s.shape == (6,) else s
        if s.shape != self.m_star.shape or not np.all(np.isfinite(s)):
            raise ControlError(f"mid_state must be finite with shape {self.m_star.shape} or (6,)")
        u = heights_vector(stance_heights, self.inputs)
        clipped, hit = _lqr_heights(self.K, s - self.m_star, u, self.u_star, self.range)
        self.n_clipped += hit
        return heights_from_vector(clipped, self.inputs, self.nominal)


def walk_policy_mid_stance(walker: AnalyticWalker, state, first_heights: FootHeights,
                           policy: Callable[[np.ndarray, FootHeights], FootHeights] | None,
                           n_steps: int, theta_mid: float = 0.0) -> tuple[int, str | None]:
    """As :func:`walk_policy`, with ``policy(mid_stance_state, stance_heights)`` choosing
    the landing foot's heights at each mid-stance (theta falling through ``theta_mid``
    [rad]); a stance without one ends the walk ("no_mid_stance"). Returns (steps walked,
    fall reason)."""
    y = np.asarray(state, dtype=float)
    h = first_heights
    res = walker.step(y, h, theta_mid=theta_mid)
    for i in range(n_steps):
        if res.fell or not np.all(np.isfinite(res.state)):
            return i, res.fall_reason or "non_finite"
        if res.mid_state is None:
            return i, "no_mid_stance"
        nxt = h if policy is None else policy(res.mid_state, h)
        y, h = res.state, nxt
        if i + 1 < n_steps:
            res = walker.step(y, h, theta_mid=theta_mid)
    return n_steps, None


# --------------------------------------------------------------------------------------
# Closed-loop walking and tolerated perturbations.

def walk_policy(walker: AnalyticWalker, state, first_heights: FootHeights,
                policy: Callable[[np.ndarray, FootHeights], FootHeights] | None,
                n_steps: int) -> tuple[int, str | None]:
    """Walk up to ``n_steps`` with ``policy(post_strike_state, stance_heights) -> heights``
    choosing the next stance's heights at each heel strike (``None``: keep
    ``first_heights``). Returns (steps walked, fall reason or None)."""
    y = np.asarray(state, dtype=float)
    h = first_heights
    for i in range(n_steps):
        nxt = h if policy is None else policy(y, h)
        res = walker.step(y, h)
        if res.fell or not np.all(np.isfinite(res.state)):
            return i, res.fall_reason or "non_finite"
        y = res.state
        h = nxt
    return n_steps, None


def perturbation(walker: AnalyticWalker, size: float, rng: np.random.Generator) -> np.ndarray:
    """A random full-state perturbation of norm ``size``: angles [rad] and rates in the
    time unit sqrt(l/g) (so rates [rad/s] are divided by it); planar: alpha, alpha_dot 0."""
    idx = reduced_index(walker)
    d = rng.standard_normal(idx.size)
    d *= size / np.linalg.norm(d)
    T = math.sqrt(walker.params.l / walker.params.g)
    out = np.zeros(6)
    out[idx] = d
    out[3:] /= T
    return out


@dataclass
class ToleranceResult:
    """Steps walked from seeded perturbations of growing size."""

    sizes: list[float]
    steps: list[list[int]] = field(default_factory=list)
    n_steps: int = 100

    @property
    def tolerated(self) -> float:
        """Largest size below which every trial (at that and all smaller sizes) walked
        ``n_steps`` [rad, or rad per time unit]; 0 if the smallest already failed."""
        best = 0.0
        for s, st in zip(self.sizes, self.steps, strict=True):
            if min(st) >= self.n_steps:
                best = s
            else:
                break
        return best

    def mean_steps(self) -> list[float]:
        return [float(np.mean(s)) for s in self.steps]

    def as_dict(self) -> dict:
        return {"sizes": self.sizes, "steps": self.steps, "n_steps": self.n_steps,
                "mean_steps": self.mean_steps(), "tolerated": self.tolerated}


def tolerated_perturbation(walker: AnalyticWalker, gait_state, first_heights: FootHeights,
                           policy_factory: Callable[[], Callable | None] | None,
                           sizes: Sequence[float], n_trials: int = 5, n_steps: int = 100,
                           seed: int = 0, stop_after_fail: bool = True,
                           decision: str = "strike", theta_mid: float = 0.0) -> ToleranceResult:
    """Walk from ``gait_state`` + :func:`perturbation` of each size (``n_trials`` seeded
    draws per size, the same directions for every policy with the same ``seed``).

    ``policy_factory()`` returns a fresh policy callable for each trial (or None for fixed
    heights); ``decision`` says where it decides ("strike": it gets the post-strike state;
    "mid_stance": the mid-stance state at ``theta_mid`` [rad], see
    :func:`walk_policy_mid_stance`). Stops at the
    first size where a trial fails if ``stop_after_fail`` (every remaining size is then
    recorded as failing with 0 steps)."""
    if n_trials < 1 or n_steps < 1:
        raise ControlError("n_trials and n_steps must be >= 1")
    walks: dict[str, Callable[..., tuple[int, str | None]]] = {
        "strike": walk_policy,
        "mid_stance": functools.partial(walk_policy_mid_stance, theta_mid=theta_mid)}
    if decision not in walks:
        raise ControlError(f"decision must be 'strike' or 'mid_stance', got {decision!r}")
    walk = walks[decision]
    sizes = [float(s) for s in sizes]
    if any(not (math.isfinite(s) and s >= 0) for s in sizes) or sizes != sorted(sizes):
        raise ControlError(f"sizes must be finite, non-negative and increasing, got {sizes}")
    y0 = np.zeros(6)
    idx = reduced_index(walker)
    g = np.asarray(gait_state, float)
    y0[idx] = g[idx] if g.shape == (6,) else g
    out = ToleranceResult(sizes=sizes, n_steps=n_steps)
    failed = False
    for i, s in enumerate(sizes):
        if failed and stop_after_fail:
            out.steps.append([0] * n_trials)
            continue
        rng = np.random.default_rng([seed, i])
        row = []
        for _ in range(n_trials):
            y = y0 + perturbation(walker, s, rng)
            if abs(y[0]) >= math.pi / 2 or abs(y[2]) >= math.pi / 2:
                row.append(0)
                continue
            pol = policy_factory() if policy_factory is not None else None
            n, _ = walk(walker, y, first_heights, pol, n_steps)
            row.append(n)
        out.steps.append(row)
        failed = failed or min(row) < n_steps
    return out


def walk_with_pushes(walker: AnalyticWalker, gait_state, nominal: FootHeights, controller,
                     decision: str, push: float, rng: np.random.Generator,
                     n_steps: int = 100) -> int:
    """Steps walked from the gait with a push at every heel strike: the post-strike state
    gets a :func:`perturbation` of size ``push``. With ``decision="strike"`` the
    controller (:class:`StepToStepLQR`) chooses from the state before the push (the push
    comes after the decision, as in the env); with ``"mid_stance"`` (a
    :class:`MidStanceLQR`) it sees the pushed stance at mid-stance. ``controller=None``
    keeps the nominal heights. The difference is the cost of the decision delay."""
    if decision not in ("strike", "mid_stance"):
        raise ControlError(f"decision must be 'strike' or 'mid_stance', got {decision!r}")
    y = np.asarray(gait_state, float).copy()
    h = nominal
    theta_mid = 0.0  # (the controller's mid-stance, for decisions there)
    if controller is not None:
        controller.reset()
        if decision == "mid_stance":
            theta_mid = controller.theta_mid
    for i in range(n_steps):
        a = h
        if decision == "strike" and controller is not None:
            a = controller.act(y, h)
        y = y + perturbation(walker, push, rng)
        if abs(y[0]) >= math.pi / 2 or abs(y[2]) >= math.pi / 2:
            return i
        res = walker.step(y, h, theta_mid=theta_mid)
        if res.fell or not np.all(np.isfinite(res.state)):
            return i
        if decision == "mid_stance" and controller is not None:
            if res.mid_state is None:
                return i
            a = controller.act(res.mid_state, h)
        y, h = res.state, a
    return n_steps


def push_tolerance(walker: AnalyticWalker, gait_state, nominal: FootHeights, controllers: dict,
                   pushes: Sequence[float], n_trials: int = 5, n_steps: int = 100,
                   seed: int = 0) -> dict:
    """Mean steps walked per push size for each ``{label: (controller, decision)}``, the
    same seeded pushes for every controller. Returns ``{label: {"mean_steps": [...],
    "tolerated": largest size where every trial walked n_steps}}``."""
    out = {}
    for label, (ctrl, decision) in controllers.items():
        means, tolerated, failed = [], 0.0, False
        for i, p in enumerate(pushes):
            steps = [walk_with_pushes(walker, gait_state, nominal, ctrl, decision, float(p),
                                      np.random.default_rng([seed, i, t]), n_steps)
                     for t in range(n_trials)]
            means.append(float(np.mean(steps)))
            if not failed and min(steps) >= n_steps:
                tolerated = float(p)
            else:
                failed = True
        out[label] = {"pushes": [float(p) for p in pushes], "mean_steps": means,
                      "tolerated": tolerated, "decision": decision}
    return out


def lqr_policy_factory(controller: StepToStepLQR) -> Callable[[], Callable]:
    """A factory of fresh policy callables (controller reset) for
    :func:`tolerated_perturbation`."""
    def factory():
        controller.reset()
        return lambda state, stance: controller.act(state, stance)
    return factory


__all__ = ["INPUT_NAMES", "ControlError", "Linearization", "MidStanceLQR", "StepToStepLQR",
           "ToleranceResult", "mid_stance_map", "mid_stance_theta", "push_tolerance",
           "walk_policy_mid_stance",
           "walk_with_pushes",
           "augment", "default_weights", "dlqr", "heights_from_vector", "heights_vector",
           "linearize", "lqr_policy_factory", "perturbation", "step_map",
           "tolerated_perturbation", "walk_policy", "ParameterError"]
