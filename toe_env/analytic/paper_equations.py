"""The seed paper's equations as printed: the ``dynamics="paper"`` physics option.

A what-if reference path, not a hot path: it answers "do the paper's own equations give
its Fig. 8-9?". The project's derived model (:class:`~toe_env.analytic.AnalyticWalker`)
stays the default; ``docs/model.md`` compares the two. What runs here:

- **Continuous dynamics**: the Appendix's theta'' and alpha'' exactly as printed, and its
  phi'' in the reading that makes it a formula (:func:`appendix` says which repairs that
  takes). The printed constants are 9.8-based (49 = 5 g, 98 = 10 g); they are transcribed
  with g as a symbol so that ``AnalyticWalkerParams.g`` is honoured.
- **Toe contact**, eqs. (9)-(10): ``theta_dot+ = theta_dot- (l^2 + l_sx^2 - l_fx^2) /
  (2 l_sx^2)``, ``theta+ = theta- + mu``, ``phi+ = phi- + mu``, phi_dot and alpha_dot kept.
  The paper prints "arccos mu" where mu is already the angle of eq. (7)
  (``cos mu = (l^2 + l_sx^2 - l_fx^2) / (2 l l_sx)``): mu is used.
- **Heel strike**, eqs. (13) and (15) with the paper's l_sx: ``theta_dot+ = theta_dot-
  (l / l_sx) cos(phi- - mu)``, ``phi_dot+ = theta_dot+ (1 - cos phi+)``, and the sway rate
  kept. Angles (the paper prints none): the new stance leg is the old swing leg,
  ``theta+ = theta- - phi-``; the new swing leg is the old stance leg's physical leg
  (heel side, as Fig. 7 says), ``phi+ = mu - phi-``. A strike before any toe contact
  (or without a toe) is eq. (13) with l_sx -> l, mu -> 0, i.e. Garcia's rule.

Conventions. Inside, the state is the paper's: on the toe, theta is the angle of the
virtual stance leg from the toe to the hip, of length l_sx, and the Appendix runs with
that leg (its single l set to l_sx; the swing leg then has that length too, a 1.1 %
difference for the paper's toe that the paper's single-l equations cannot avoid). Every
state handed out (events, trajectories, post-strike states) is in the package's
convention, like :class:`~toe_env.analytic.AnalyticWalker`'s -- theta the physical leg's
angle, which does not jump at the toe -- so that ``toe-walker simulate`` prints and plots
both models alike (the plots convert back to the paper's convention). On the heel the two
conventions are the same. Coordinates mirror (y -> -y) at every strike, as in the derived
model; "the sway rate kept" is then ``alpha_dot+ = -alpha_dot-`` (and ``alpha+ =
-alpha-``): the hip keeps its physical roll rate.

Events and falls are the derived model's (``docs/model.md``): heel strike when the swing
foot's height falls through zero at least ``STRIKE_AHEAD_FRAC * l`` ahead of the pivot,
toe contact when the toe line lies on the slope (the leg pitched forward by
``asin(h_t / l_fx)``), falls by hip height, |theta|, |alpha| and time. Integration: scipy's
``solve_ivp`` (DOP853) with terminal events. No lateral arch: the paper has no rule for it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from . import derive
from . import dynamics as dyn
from .integrator import EV_FAILURE, rotate_foot_vector
from .params import (
    PAPER_SLOPE,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    validate_state,
)
from .simulator import (
    EVENT_KINDS,
    FALL_REASONS,
    AnalyticStepResult,
    Event,
    Trajectory,
    Walk,
    contact_offsets,
)

PAPER_RTOL = 1e-11
PAPER_ATOL = 1e-11
RECORD_DT = 0.002            # [s] between recorded samples
_RESTART_DT = 1e-7           # [s] stepped past a swing-foot touchdown that is not a strike


def appendix():
    """The paper's Appendix: ``(theta'', phi'', alpha'')`` as sympy expressions in
    :mod:`~toe_env.analytic.derive`'s symbols (y of the paper is the slope ``gam``; its
    9.8-based numbers are written with ``g``: 0.1 * 98 = g, 0.2 * 49 = 2 g, ...).

    theta'' and alpha'' are as printed. The printed phi'' is not a formula as it stands:
    its last bracket ``(2 k^2 sin(phi - theta) sin(theta) + (k^2 + l^2 cos^2 theta)
    (cos phi - 1))`` multiplies nothing, a parenthesis is misplaced around the first
    product and the denominator has no l. The reading here: the last bracket multiplies
    theta'''s second factor B2, the stray ``sin(theta)`` after theta'''s first factor B1
    is dropped (the first product is ``-2k ((cos phi - 1) sin theta + 2 sin(phi - theta))
    B1``), the alpha_dot^2 and theta_dot^2 and gravity terms share the ``(k^2 + l^2)
    cos^2 theta`` bracket, and the denominator is ``l (k^2 + l^2) cos^2 theta``. This is
    the only reading found that has the derived swing equation's planar limit (Garcia);
    in 3D it equals the derivation's phi'' exactly (``tests/analytic/test_paper_equations.py``).
    """
    th, ph, al = derive.Q
    thd, _, ald = derive.QD
    l, k, g, y = derive.PARAMS[:4]
    S, C = sp.sin, sp.cos
    tenth = sp.Rational(1, 10)
    # theta''s two factors; phi'' reuses them.
    B1 = (5 * k * l * C(th) * thd**2 - 5 * g * k * C(y) * C(al)
          + 5 * l**2 * S(2 * th) * ald * thd + 5 * g * l * S(al) * C(y) * C(th))
    B2 = 5 * l * S(2 * th) * ald**2 + 10 * g * S(y) * C(th) - 10 * g * S(th) * C(y) * C(al)
    thdd = ((2 * tenth * k * B1 * S(th) - tenth * (k**2 + l**2 * C(th)**2) * B2)
            / (l * (k**2 + l**2) * C(th)))
    aldd = ((k * l * C(th)**2 * ald**2 - k * l * ald**2 + k * l * thd**2
             - g * k * S(y) * S(th) - g * k * C(y) * C(al) * C(th)
             + 2 * l**2 * S(th) * ald * thd + g * l * S(al) * C(y))
            / ((k**2 + l**2) * C(th)))
    swing = (5 * l * S(ph - 2 * th) * ald**2 - 5 * l * S(2 * ph - 2 * th) * ald**2
             + 5 * l * S(ph) * ald**2 + 10 * l * S(ph) * thd**2
             - 10 * g * S(y) * C(ph - th) - 10 * g * S(ph - th) * C(y) * C(al))
    phdd = tenth * (-2 * k * ((C(ph) - 1) * S(th) + 2 * S(ph - th)) * B1
                    + (k**2 + l**2) * swing * C(th)**2
                    + (2 * k**2 * S(ph - th) * S(th) + (k**2 + l**2 * C(th)**2) * (C(ph) - 1)) * B2
                    ) / (l * (k**2 + l**2) * C(th)**2)
    return thdd, phdd, aldd


APPENDIX_ARGS = derive.Q + derive.QD + derive.PARAMS[:4]
"""Arguments of :func:`accelerations`."""


@functools.lru_cache(maxsize=1)
def _lambdified():
    return sp.lambdify(APPENDIX_ARGS, appendix(), modules="math", cse=True)


def accelerations(y, l: float, k: float, g: float, slope: float) -> tuple:
    """The Appendix's ``(theta'', phi'', alpha'')`` [rad/s^2] at state ``y`` (paper's
    convention) with stance-leg length ``l`` [m], half hip width ``k`` [m], gravity ``g``
    [m/s^2] and slope [rad]."""
    return _lambdified()(*y, l, k, g, slope)


@dataclass(frozen=True)
class PaperToe:
    """The paper's toe geometry for a toe height ``h_t`` [m] (``docs/model.md``).

    Attributes:
        l_sx: hip to toe tip [m], ``sqrt(l^2 + l_fx^2 - 2 l h_t)``.
        mu: angle at the hip between the leg and the hip-toe line [rad], eq. (7).
        theta_touch: the leg angle at which the toe line lies on the slope [rad],
            ``-asin(h_t / l_fx)``.
        ratio: eq. (9)'s ``theta_dot+ / theta_dot-`` [-].
    """

    l_sx: float
    mu: float
    theta_touch: float
    ratio: float

    @classmethod
    def from_height(cls, l: float, l_fx: float, h_t: float) -> PaperToe:
        l_sx = math.sqrt(l * l + l_fx * l_fx - 2.0 * l * h_t)
        cos_mu = (l * l + l_sx * l_sx - l_fx * l_fx) / (2.0 * l * l_sx)
        return cls(l_sx=l_sx, mu=math.acos(cos_mu), theta_touch=-math.asin(h_t / l_fx),
                   ratio=(l * l + l_sx * l_sx - l_fx * l_fx) / (2.0 * l_sx * l_sx))


def toe_contact(y: np.ndarray, toe: PaperToe) -> np.ndarray:
    """Eqs. (9)-(10) on a paper-convention state: the new pivot is the toe tip."""
    yp = np.array(y, dtype=float)
    yp[0] += toe.mu
    yp[1] += toe.mu
    yp[3] *= toe.ratio
    return yp


def heel_strike(y: np.ndarray, l: float, radius: float, mu: float) -> np.ndarray:
    """Eqs. (13) and (15) and the kept sway rate on a paper-convention state, with the
    legs swapped and y mirrored. ``radius`` and ``mu`` belong to the old pivot: (l_sx, mu)
    on the toe (eq. (13) as printed), (l, 0) on the heel (Garcia's rule)."""
    th_, ph_, al_, thd_, _, ald_ = y
    yp = np.empty(6)
    yp[0] = th_ - ph_
    yp[1] = mu - ph_
    yp[2] = -al_
    yp[3] = thd_ * (l / radius) * math.cos(ph_ - mu)
    yp[4] = yp[3] * (1.0 - math.cos(yp[1]))
    yp[5] = -ald_
    return yp


def hip(y, radius: float, k: float) -> tuple[np.ndarray, np.ndarray]:
    """Hip position relative to the pivot [m] and its velocity [m/s] (eq. (1)'s r2 with
    the stance leg of length ``radius``), paper's convention."""
    st, ct, sa, ca = math.sin(y[0]), math.cos(y[0]), math.sin(y[2]), math.cos(y[2])
    r2 = np.array([-radius * st, -k * ca + radius * sa * ct, k * sa + radius * ca * ct])
    d_th = np.array([-radius * ct, -radius * sa * st, -radius * ca * st])
    d_al = np.array([0.0, k * sa + radius * ca * ct, k * ca - radius * sa * ct])
    return r2, d_th * y[3] + d_al * y[5]


def swing_foot(y, radius: float, k: float) -> np.ndarray:
    """Swing-foot position relative to the pivot [m]: eq. (1)'s r3 with its typos fixed as
    in ``docs/model.md``, with the Appendix's single leg length ``radius``."""
    sa, ca = math.sin(y[2]), math.cos(y[2])
    dz = radius * (math.cos(y[0]) - math.cos(y[1] - y[0]))
    return np.array([-radius * (math.sin(y[0]) + math.sin(y[1] - y[0])),
                     -2.0 * k * ca + dz * sa, 2.0 * k * sa + dz * ca])


class PaperWalker:
    """The paper's hybrid walker with its printed equations (module docstring), on scipy.

    Same interface and results as :class:`~toe_env.analytic.AnalyticWalker` (``step``,
    ``walk``, ``energy``; :class:`~toe_env.analytic.AnalyticStepResult` with events and
    trajectory in the package's convention), so that the CLI and the plots take either.
    ``n_nonlift`` is always 0: the paper's rules do not ask whether the heel lifts.

    Args:
        params: physical parameters (validated); ``w`` is unused (no arch).
        slope: slope angle gamma [rad]; valid (-0.5, 0.5).
        rtol, atol: solve_ivp tolerances.
        stance_equation: ``"printed"`` (default) runs the Appendix's theta'' as printed;
            ``"derived"`` divides it by cos(theta), which makes it the derivation's theta''
            exactly (the printed denominator has cos(theta) where the derivation has
            cos^2(theta); a test shows the identity). Everything else stays the paper's:
            this isolates what the printed theta'' alone changes.
    """

    STANCE_EQUATIONS = ("printed", "derived")

    def __init__(self, params: AnalyticWalkerParams | None = None, slope: float = PAPER_SLOPE,
                 rtol: float = PAPER_RTOL, atol: float = PAPER_ATOL,
                 stance_equation: str = "printed"):
        self.params = params if params is not None else AnalyticWalkerParams()
        if not isinstance(self.params, AnalyticWalkerParams):
            raise TypeError(f"params must be an AnalyticWalkerParams, got {type(self.params).__name__}")
        if stance_equation not in self.STANCE_EQUATIONS:
            raise ParameterError(f"stance_equation must be one of {self.STANCE_EQUATIONS}, "
                                 f"got {stance_equation!r}")
        self.stance_equation = stance_equation
        self.par = dyn.model_array(self.params, slope)  # validates the slope
        self.slope = float(slope)
        self.rtol, self.atol = rtol, atol
        self.k = 0.0 if self.params.planar else self.params.k

    def toe(self, heights: FootHeights) -> PaperToe | None:
        """The paper's toe for ``heights`` (None when retracted); the arch must be retracted."""
        heights.validate(self.params)
        if heights.arch is not None:
            raise ParameterError("arch height: the paper's equations have no lateral arch; "
                                 "use the derived dynamics or retract the arch ('none')")
        if heights.toe is None:
            return None
        return PaperToe.from_height(self.params.l, self.params.l_fx, heights.toe)

    def energy(self, y, radius: float, pivot_world=(0.0, 0.0, 0.0)) -> float:
        """Mechanical energy of the hip [J] for a paper-convention state on a pivot at
        ``pivot_world`` [m] with stance radius ``radius`` [m]."""
        r2, v = hip(y, radius, self.k)
        pos = np.asarray(pivot_world, float) + r2
        m, grav = self.params.m_h, self.params.g
        return float(0.5 * m * v @ v + m * grav * (pos[2] * math.cos(self.slope)
                                                 - pos[0] * math.sin(self.slope)))

    def _kinetic(self, y, radius: float) -> float:
        _, v = hip(y, radius, self.k)
        return 0.5 * self.params.m_h * float(v @ v)

    def _rhs(self, radius: float):
        p = self.params
        planar = p.planar
        derived = self.stance_equation == "derived"

        def f(t, y):
            thdd, phdd, aldd = accelerations(y, radius, self.k, p.g, self.slope)
            if derived:
                thdd /= math.cos(y[0])
            return [y[3], y[4], y[5], thdd, phdd, 0.0 if planar else aldd]
        return f

    def _events(self, radius: float, mu: float, toe: PaperToe | None):
        """Guards (falling through zero, terminal), keyed by dynamics.py's event codes,
        and the mid-stance witness (the physical leg upright, not terminal) last."""
        p = self.params

        def heel(t, y):
            return swing_foot(y, radius, self.k)[2]

        def toe_line(t, y):
            return y[0] - toe.theta_touch

        def hip_low(t, y):
            return hip(y, radius, self.k)[0][2] - p.hip_height_min_frac * p.l

        def theta(t, y):
            return 0.5 * math.pi - p.theta_margin - abs(y[0])

        def alpha(t, y):
            return p.alpha_max - abs(y[2])

        def mid_stance(t, y):
            return y[0] - mu

        # solve_ivp reads ``terminal`` and ``direction`` set on the event functions (Any:
        # plain functions have no such attributes for the type checker)
        guards: dict[int, Any] = {dyn.G_HEEL: heel, dyn.G_HIP: hip_low, dyn.G_THETA: theta,
                                  dyn.G_ALPHA: alpha}
        if toe is not None:
            guards[dyn.G_TOE] = toe_line
        for fn in guards.values():
            fn.terminal, fn.direction = True, -1
        witness: Any = mid_stance
        witness.terminal, witness.direction = False, -1
        return list(guards), [*guards.values(), witness]

    def step(self, state, heights: FootHeights, record: bool = False) -> AnalyticStepResult:
        """One step from a post-strike ``state`` (package's convention, which on the heel
        is the paper's) with ``heights`` on the stance foot."""
        y = validate_state(state, self.params)
        toe = self.toe(heights)
        p = self.params
        offsets = contact_offsets(p, heights)
        pivot, pivot_world = np.zeros(3), np.zeros(3)
        radius, mu = p.l, 0.0          # the stance pivot: heel
        t, lost, n_rhs = 0.0, 0.0, 0
        mid_time = mid_state = None
        events: list[Event] = []
        rec: list[tuple] = []
        if toe is not None and y[0] <= toe.theta_touch:   # landed pitched past the toe
            yp = toe_contact(y, toe)
            events.append(Event("toe_contact", 0.0, y.copy(), self._package(yp, toe.mu)))
            lost += self._kinetic(y, radius) - self._kinetic(yp, toe.l_sx)
            pivot, radius, mu, y = offsets[dyn.TOE].copy(), toe.l_sx, toe.mu, yp
            pivot_world = rotate_foot_vector(self._package(y, mu), pivot)
            toe = None
        while True:
            codes, guards = self._events(radius, mu, toe)
            sol = solve_ivp(self._rhs(radius), (t, p.max_step_time), y, method="DOP853",
                            rtol=self.rtol, atol=self.atol, events=guards,
                            dense_output=record)
            n_rhs += sol.nfev
            if mid_time is None and len(sol.t_events[-1]):
                mid_time = float(sol.t_events[-1][0])
                mid_state = self._package(sol.y_events[-1][0], mu)
            # codes name the terminal guards only: zip stops before the mid-stance witness (last)
            hits = [(te[0], c, ye[0])
                    for c, te, ye in zip(codes, sol.t_events, sol.y_events, strict=False) if len(te)]
            if hits:
                t_ev, code, y_ev = min(hits, key=lambda h: h[0])
                y_ev = np.asarray(y_ev, float)
            else:  # the time limit, or scipy gave up (status -1) before it
                t_ev, y_ev = float(sol.t[-1]), sol.y[:, -1].copy()
                code = EV_FAILURE if sol.status < 0 else dyn.EV_TIMEOUT
            if record:
                ts = np.append(np.arange(t, t_ev, RECORD_DT), t_ev)
                for ti, yi in zip(ts, sol.sol(ts).T, strict=True):
                    rec.append((ti, self._package(yi, mu), pivot, pivot_world))
            if code == dyn.G_HEEL and swing_foot(y_ev, radius, self.k)[0] <= dyn.STRIKE_AHEAD_FRAC * p.l:
                # the swing foot grazes the slope beside the stance foot: not a strike
                t = t_ev + _RESTART_DT
                y = solve_ivp(self._rhs(radius), (t_ev, t), y_ev, method="DOP853",
                              rtol=self.rtol, atol=self.atol).y[:, -1]
                continue
            if code == dyn.G_TOE:
                assert toe is not None  # its guard is only watched while the toe is ahead
                yp = toe_contact(y_ev, toe)
                events.append(Event("toe_contact", t_ev, self._package(y_ev, 0.0),
                                    self._package(yp, toe.mu)))
                lost += self._kinetic(y_ev, radius) - self._kinetic(yp, toe.l_sx)
                pivot = offsets[dyn.TOE].copy()
                radius, mu, y, t = toe.l_sx, toe.mu, yp, t_ev
                pivot_world = rotate_foot_vector(self._package(y, mu), pivot)
                toe = None   # not revisited in this stance
                continue
            break
        traj = None
        if record:
            traj = Trajectory(np.array([r[0] for r in rec]), np.array([r[1] for r in rec]),
                              np.array([r[2] for r in rec]), np.array([r[3] for r in rec]))
        if code == dyn.G_HEEL:
            yp = heel_strike(y_ev, p.l, radius, mu)
            events.append(Event("heel_strike", t_ev, self._package(y_ev, mu), yp))
            lost += self._kinetic(y_ev, radius) - self._kinetic(yp, p.l)
            heel = pivot_world + swing_foot(y_ev, radius, self.k)
            return AnalyticStepResult(False, None, t_ev, yp, events, lost, heel, 0, n_rhs, traj,
                                      mid_time, mid_state)
        y_pkg = self._package(y_ev, mu)
        events.append(Event(EVENT_KINDS[code], t_ev, y_pkg, y_pkg.copy()))
        return AnalyticStepResult(True, FALL_REASONS[code], t_ev, y_pkg, events, lost,
                                  np.zeros(3), 0, n_rhs, traj, mid_time, mid_state)

    def walk(self, state, heights: FootHeights, n_steps: int, record: bool = False) -> Walk:
        """Up to ``n_steps`` steps with the same ``heights`` on every stance foot,
        stopping at a fall."""
        if not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
            raise ParameterError(f"n_steps must be a non-negative integer, got {n_steps!r}")
        walk = Walk(initial_state=validate_state(state, self.params))
        y = walk.initial_state
        for _ in range(n_steps):
            res = self.step(y, heights, record=record)
            walk.steps.append(res)
            if res.fell:
                break
            y = res.state
        return walk

    @staticmethod
    def _package(y, mu: float) -> np.ndarray:
        """A paper-convention state in the package's convention (physical leg angle)."""
        out = np.array(y, dtype=float)
        out[0] -= mu
        out[1] -= mu
        return out


def fig8_9_summary(walk: Walk) -> dict:
    """What the paper's Fig. 8-9 show, for one walk: the first toe contact [s], the heel
    strikes [s], mid-stance of every step [s] (physical leg upright; None if it never
    came), the fall [s] and why. Times are from the start of the walk."""
    t0, toe, strikes, mids = 0.0, None, [], []
    for step in walk.steps:
        for ev in step.events:
            if ev.kind == "toe_contact" and toe is None:
                toe = t0 + ev.time
        mids.append(None if step.mid_time is None else t0 + step.mid_time)
        t0 += step.duration
        if not step.fell:
            strikes.append(t0)
    return {"toe_contact": toe, "heel_strikes": strikes, "mid_stance": mids,
            "fall": t0 if walk.fell else None, "fall_reason": walk.fall_reason}


def energy_spread(walker: PaperWalker, state) -> float:
    """Relative spread ``(max E - min E) / max |E|`` of the hip's energy over one step
    from ``state`` without a toe (one phase, no impact inside) [-]: zero up to the
    integration tolerance for a conservative right-hand side."""
    tr = walker.step(state, FootHeights(toe=None, arch=None), record=True).trajectory
    assert tr is not None  # asked for with record=True
    e = np.array([walker.energy(y, walker.params.l) for y in tr.y])
    return float((e.max() - e.min()) / np.abs(e).max())


def main() -> int:
    """Print the paper's Fig. 8-9 experiment (its state, 1.5 deg, with and without its
    toe, up to 4 steps) under the derived model, the paper's equations, and the paper's
    equations with the derivation's theta'' (``docs/model.md`` has the table)."""
    from .params import NO_TOE, PAPER_INITIAL_STATE, PAPER_TOE
    from .simulator import AnalyticWalker

    def ms(t):
        return "-" if t is None else f"{1000 * t:.0f}"

    runs = (("derived model", AnalyticWalker()), ("paper's equations", PaperWalker()),
            ("paper's, theta'' derived", PaperWalker(stance_equation="derived")))
    print(f"{'physics':<26}{'toe':<8}{'toe [ms]':>9}{'strikes [ms]':>16}"
          f"{'mid-stances [ms]':>20}{'fall [ms]':>10}  reason")
    for name, walker in runs:
        for label, heights in (("toe", PAPER_TOE), ("no toe", NO_TOE)):
            s = fig8_9_summary(walker.walk(PAPER_INITIAL_STATE, heights, 4))
            print(f"{name:<26}{label:<8}{ms(s['toe_contact']):>9}"
                  f"{' '.join(ms(t) for t in s['heel_strikes']):>16}"
                  f"{' '.join(ms(t) for t in s['mid_stance']):>20}{ms(s['fall']):>10}"
                  f"  {s['fall_reason']}")
    print("\nenergy spread over the first step without toe, (max - min) / max |E|:")
    for name, params, state, slope in (
            ("3D, paper's state, 1.5 deg", AnalyticWalkerParams(), PAPER_INITIAL_STATE,
             PAPER_SLOPE),
            ("planar, Garcia's gait, 0.009 rad", AnalyticWalkerParams.planar_garcia(),
             (0.2003, 0.4006, 0.0, -0.6255, -0.0495, 0.0), 0.009)):
        spreads = [energy_spread(PaperWalker(params, slope, stance_equation=eq), state)
                   for eq in PaperWalker.STANCE_EQUATIONS]
        print(f"  {name:<34} printed theta'' {spreads[0]:.2e}, derived theta'' {spreads[1]:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
