"""Physics of the hybrid walker: published numbers, conservation laws, impacts, and the
fast path against the scipy reference path."""

import itertools
import json
import math

import numpy as np
import pytest

from toe_env.analytic import (
    NO_TOE,
    PAPER_INITIAL_STATE,
    PAPER_TOE,
    AnalyticWalker,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
)
from toe_env.analytic import dynamics as dyn
from toe_env.analytic.gait import find_gait
from toe_env.analytic.integrator import rotate_foot_vector
from toe_env.analytic.reference import ReferenceWalker
from toe_env.cli import main

MIRROR = np.array([1.0, -1.0, 1.0])


def test_garcia_gait_from_the_cli(capsys):
    """Garcia et al. 1998: theta* = 0.2003 rad, theta_dot* sqrt(l/g) = -0.1998 at 0.009 rad."""
    assert main(["gait", "--planar", "--slope-rad", "0.009", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    theta, _, _, theta_dot = out["state_scaled"][:4]
    assert round(theta, 4) == 0.2003
    assert round(theta_dot, 4) == -0.1998
    assert out["stable"]
    # Garcia's published eigenvalues of the stable gait: -0.19 +/- 0.58 i (|.| ~ 0.6).
    assert 0.55 < out["max_multiplier"] < 0.65


def test_planar_gait_energy_balance():
    """On a period-one gait the impacts take exactly the potential energy the slope gives."""
    p = AnalyticWalkerParams.planar_garcia()
    gait = find_gait(AnalyticWalker(p, 0.009))
    released = p.m_h * p.g * math.sin(0.009) * gait.step_length
    assert gait.energy_lost == pytest.approx(released, rel=1e-8)


def test_eq9_toe_contact_ratio():
    """Planar toe contact: theta_dot+/theta_dot- = (l^2 + l_sx^2 - l_fx^2) / (2 l_sx^2)."""
    p = AnalyticWalkerParams.planar_garcia()
    for h in (0.0, 0.00894, 0.02, 0.03):
        walker = AnalyticWalker(p, 0.009)
        res = walker.step([0.2, 0.4, 0, -0.63, -0.05, 0], FootHeights(toe=h))
        ev = [e for e in res.events if e.kind == "toe_contact"]
        assert len(ev) == 1, res.events
        l_sx2 = p.l**2 + p.l_fx**2 - 2 * p.l * h
        expected = (p.l**2 + l_sx2 - p.l_fx**2) / (2 * l_sx2)
        assert ev[0].state_after[3] / ev[0].state[3] == pytest.approx(expected, rel=1e-9, abs=0)
        # the toe touched where it should: foot pitched forward by asin(h / l_fx)
        assert ev[0].state[0] == pytest.approx(-math.asin(h / p.l_fx), abs=1e-9)


def test_garcia_heel_strike_rule():
    """Planar heel strike: theta_dot+ = cos(2 theta) theta_dot- (cos of the inter-leg angle)."""
    p = AnalyticWalkerParams.planar_garcia()
    res = AnalyticWalker(p, 0.009).step([0.2, 0.4, 0, -0.63, -0.05, 0], NO_TOE)
    ev = res.events[-1]
    assert ev.kind == "heel_strike"
    assert ev.state_after[3] == pytest.approx(math.cos(ev.state[1]) * ev.state[3], rel=1e-12)
    assert ev.state[1] == pytest.approx(2 * ev.state[0], abs=1e-9)   # phi = 2 theta at strike
    # Garcia's eq. (15) / the paper's: phi_dot+ = theta_dot+ (1 - cos phi+)
    assert ev.state_after[4] == pytest.approx(ev.state_after[3] * (1 - math.cos(ev.state_after[1])),
                                              rel=1e-10)


CASES = [
    ("3d-no-toe", AnalyticWalkerParams(), NO_TOE),
    ("3d-paper-toe", AnalyticWalkerParams(), PAPER_TOE),
    ("3d-toe-and-arch", AnalyticWalkerParams(), FootHeights(toe=0.02, arch=0.01)),
    ("planar-toe", AnalyticWalkerParams.planar_garcia(), FootHeights(toe=0.01)),
]


def _phases(res):
    """Split a recorded step into runs of samples that share a pivot."""
    tr = res.trajectory
    cuts = [0] + [i for i in range(1, len(tr.t)) if np.any(tr.pivot[i] != tr.pivot[i - 1])] + [len(tr.t)]
    return [(tr.y[a:b], tr.pivot[a], tr.pivot_world[a]) for a, b in itertools.pairwise(cuts)]


@pytest.mark.parametrize("name,params,heights", CASES, ids=[c[0] for c in CASES])
def test_energy_conserved_between_impacts(name, params, heights):
    walker = AnalyticWalker(params, math.radians(1.5))
    y0 = np.array(PAPER_INITIAL_STATE) if not params.planar else np.array([0.2, 0.4, 0, -0.63, -0.05, 0])
    res = walker.step(y0, heights, record=True)
    phases = _phases(res)
    assert len(phases) == 1 + len(res.contacts)
    for ys, p, pw in phases:
        e = np.array([walker.energy(y, p, pw) for y in ys])
        assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-9


@pytest.mark.parametrize("name,params,heights", CASES, ids=[c[0] for c in CASES])
def test_impacts_keep_hip_momentum_about_the_new_contact(name, params, heights):
    walker = AnalyticWalker(params, math.radians(1.5))
    y0 = np.array(PAPER_INITIAL_STATE) if not params.planar else np.array([0.2, 0.4, 0, -0.63, -0.05, 0])
    res = walker.step(y0, heights)
    par = walker.par
    offsets = walker.offsets(heights)
    p_old = np.zeros(3)
    total_lost = 0.0
    for ev in res.events:
        y, yp = ev.state, ev.state_after
        r_old, J_old = dyn.hip_state(y, par, p_old)
        v_old = J_old[:, 0] * y[3] + J_old[:, 1] * y[5]
        if ev.kind in ("toe_contact", "arch_contact"):
            p_new = offsets[1 if ev.kind == "toe_contact" else 2]
            contact = rotate_foot_vector(y, p_new - p_old)   # new contact rel. old pivot
            r_new, J_new = dyn.hip_state(yp, par, p_new)
            np.testing.assert_allclose(r_new, r_old - contact, atol=1e-12)  # hip does not jump
            before = np.cross(r_old - contact, v_old)
            v_new = J_new[:, 0] * yp[3] + J_new[:, 1] * yp[5]
            after = np.cross(r_new, v_new)
            # the massless swing foot keeps its velocity along dr3/dphi
            _, J3o = dyn.swing_state(y, par, p_old)
            _, J3n = dyn.swing_state(yp, par, p_new)
            np.testing.assert_allclose(J3n[:, 1] @ (J3n @ yp[3:]),
                                       J3o[:, 1] @ (J3o @ y[3:]), rtol=1e-9, atol=1e-12)
            p_old = p_new
        elif ev.kind == "heel_strike":
            r3, _ = dyn.swing_state(y, par, p_old)
            r_new, J_new = dyn.hip_state(yp, par, np.zeros(3))
            np.testing.assert_allclose(r_new, MIRROR * (r_old - r3), atol=1e-12)
            before = np.cross(MIRROR * (r_old - r3), MIRROR * v_old)
            v_new = J_new[:, 0] * yp[3] + J_new[:, 1] * yp[5]
            after = np.cross(r_new, v_new)
            # new swing foot: its momentum conjugate to phi is the old heel's (zero at rest)
            _, J3n = dyn.swing_state(yp, par, np.zeros(3))
            _, Jheel = dyn.body_point(y, par, p_old, np.zeros(3))
            v_heel = MIRROR * (Jheel[:, 0] * y[3] + Jheel[:, 1] * y[5])
            np.testing.assert_allclose(J3n[:, 1] @ (J3n @ yp[3:]), J3n[:, 1] @ v_heel, atol=1e-10)
        else:
            continue
        np.testing.assert_allclose(after, before, rtol=1e-10, atol=1e-12)
        lost = 0.5 * (v_old @ v_old - v_new @ v_new)
        assert lost >= -1e-14, "an impact gained energy"
        total_lost += lost
    assert res.energy_lost == pytest.approx(total_lost * params.m_h, rel=1e-10, abs=1e-14)


def _compare(fast_step, ref_step):
    assert [e.kind for e in fast_step.events] == [e.kind for e in ref_step.events]
    for ef, er in zip(fast_step.events, ref_step.events, strict=True):
        assert abs(ef.time - er.time) < 1e-7
        assert np.max(np.abs(ef.state - er.state)) < 1e-6
        assert np.max(np.abs(ef.state_after - er.state_after)) < 1e-6


def _compare_walks(fast, ref, y0, heights, n_steps=10):
    """Step both paths side by side, each from its own previous state; returns the
    number of steps completed (the comparison includes the fall event, if any)."""
    y_f = y_r = np.asarray(y0, float)
    for i in range(n_steps):
        sf, sr = fast.step(y_f, heights), ref.step(y_r, heights)
        _compare(sf, sr)
        if sf.fell:
            assert sf.fall_reason == sr.fall_reason
            return i
        y_f, y_r = sf.state, sr.state
    return n_steps


@pytest.mark.parametrize("heights", [NO_TOE, PAPER_TOE, FootHeights(toe=0.02, arch=0.01)],
                         ids=["no-toe", "paper-toe", "toe-and-arch"])
def test_fast_path_matches_reference_from_paper_state(heights):
    """Up to 10 steps from the paper's initial state. The 3D walker falls in its second
    step in this model whatever the heights, so the fall event is compared too."""
    slope = math.radians(1.5)
    _compare_walks(AnalyticWalker(slope=slope), ReferenceWalker(slope=slope), PAPER_INITIAL_STATE, heights)


def test_fast_path_matches_reference_over_ten_planar_steps():
    p = AnalyticWalkerParams.planar_garcia()
    fast, ref = AnalyticWalker(p, 0.009), ReferenceWalker(p, 0.009)
    assert _compare_walks(fast, ref, [0.21, 0.42, 0, -0.66, -0.05, 0], NO_TOE) == 10
    # a toe that touches in every step
    assert _compare_walks(fast, ref, [0.21, 0.42, 0, -0.66, -0.05, 0], FootHeights(toe=0.03)) == 10
    # a low toe: the planar walker brakes too much and falls after a few steps (the
    # later steps start with the toe already down, so it touches at the strike)
    assert 3 <= _compare_walks(fast, ref, [0.21, 0.42, 0, -0.66, -0.05, 0], FootHeights(toe=0.02))


def test_mirror_symmetry_of_the_3d_model():
    """Mirroring the slope-frame y axis: a state with alpha, alpha_dot flipped on a walker
    whose stance foot would be on the other side behaves as the mirror image -- checked
    through the k -> -k equivalence at the level of the roll equation: with k = 0 the
    3D equations keep alpha = 0 invariant."""
    walker = AnalyticWalker(AnalyticWalkerParams(k=0.0), 0.009)
    res = walker.step([0.2, 0.4, 0, -0.63, -0.05, 0], NO_TOE)
    assert abs(res.state[2]) < 1e-12 and abs(res.state[5]) < 1e-12


@pytest.mark.parametrize("bad", [dict(l=-1.0), dict(k=float("nan")), dict(g=0.0), dict(l_fx=2.0),
                                 dict(m_h=float("inf")), dict(alpha_max=3.0)])
def test_invalid_parameters_raise_before_anything_runs(bad):
    name = next(iter(bad))
    with pytest.raises(ParameterError, match=name):
        AnalyticWalkerParams(**bad)


@pytest.mark.parametrize("state,msg", [([0.1] * 5, "shape"), ([np.nan, 0, 0, 0, 0, 0], "theta"),
                                       ([2.0, 0, 0, 0, 0, 0], "theta"), ([0.1, 0.2, 1.7, 0, 0, 0], "alpha")])
def test_invalid_states_raise(state, msg):
    with pytest.raises(ParameterError, match=msg):
        AnalyticWalker().step(state, NO_TOE)


def test_invalid_heights_and_slope():
    with pytest.raises(ParameterError, match="toe height"):
        AnalyticWalker().step(PAPER_INITIAL_STATE, FootHeights(toe=0.5))
    with pytest.raises(ValueError, match="slope"):
        AnalyticWalker(slope=float("nan"))
    with pytest.raises(ParameterError, match="planar"):
        AnalyticWalker(AnalyticWalkerParams.planar_garcia()).step([0.2, 0.4, 0.1, -0.6, 0, 0], NO_TOE)


def test_falls_never_return_nan():
    """A violent start ends as a fall with a finite state, not an exception or NaN."""
    res = AnalyticWalker().step([0.5, 1.0, 0.3, 5.0, -5.0, 4.0], FootHeights(toe=0.02, arch=0.02))
    assert res.fell and np.all(np.isfinite(res.state))
    assert res.step_length == 0.0  # no new heel contact at a fall


def test_mid_stance_observation_matches_reference():
    """The mid-stance observation (theta through zero) agrees with scipy's event location."""
    from scipy.integrate import solve_ivp
    slope = math.radians(1.5)
    fast, ref = AnalyticWalker(slope=slope), ReferenceWalker(slope=slope)
    res = fast.step(PAPER_INITIAL_STATE, NO_TOE)
    def ev(t, y):
        return y[0]
    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(ref._rhs(np.zeros(3)), (0, 2), PAPER_INITIAL_STATE, method="DOP853",
                    rtol=1e-13, atol=1e-13, events=ev)
    assert res.mid_state[0] == pytest.approx(0.0, abs=1e-12)
    assert res.mid_time == pytest.approx(sol.t_events[0][0], abs=1e-7)
    np.testing.assert_allclose(res.mid_state, sol.y_events[0][0], atol=1e-6)


def test_hand_written_guards_match_the_generated_kinematics():
    walker = AnalyticWalker(AnalyticWalkerParams(), 0.02)
    offsets = walker.offsets(FootHeights(toe=0.02, arch=0.01))
    rng = np.random.default_rng(5)
    out = np.empty(dyn.N_GUARDS)
    active = np.ones(dyn.N_GUARDS, dtype=np.bool_)
    for _ in range(50):
        y = np.concatenate([rng.uniform(-0.6, 0.6, 3), rng.uniform(-2, 2, 3)])
        p = offsets[rng.integers(0, 3)]
        dyn.guards(y, walker.par, p, offsets, active, out)
        r2, _ = dyn.hip_state(y, walker.par, p)
        r3, _ = dyn.swing_state(y, walker.par, p)
        assert out[dyn.G_HEEL] == pytest.approx(r3[2], abs=1e-12)
        assert out[dyn.G_HIP] == pytest.approx(r2[2] - 0.5 * walker.params.l, abs=1e-12)
        for i, gi in ((dyn.TOE, dyn.G_TOE), (dyn.ARCH, dyn.G_ARCH)):
            r, _ = dyn.body_point(y, walker.par, p, offsets[i])
            assert out[gi] == pytest.approx(r[2], abs=1e-12)
