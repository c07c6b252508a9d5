"""The paper's equations as printed (``dynamics="paper"``): the transcription against the
derivation, the transition rules, energy, the agreement with the derived model where the
two must agree, the CLI, and the Fig. 8-9 figures that docs/model.md reports."""

import json
import math
import random

import numpy as np
import pytest
import sympy as sp

from toe_env.analytic import (
    NO_TOE,
    PAPER_INITIAL_STATE,
    PAPER_TOE,
    PAPER_TOE_HEIGHT,
    AnalyticWalker,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
    derive,
)
from toe_env.analytic import paper_equations as pe
from toe_env.cli import main

th = derive.Q[0]
l, k, g, gam, px, py, pz = derive.PARAMS
GARCIA_STATE = (0.2003, 0.4006, 0.0, -0.6255, -0.0495, 0.0)  # near Garcia's gait at 0.009 rad


def _worst_relative(a, b, n=12, seed=2):
    """Largest relative difference of two expressions at random states and parameters."""
    args = derive.Q + derive.QD + (l, k, gam)
    fa, fb = sp.lambdify(args, a), sp.lambdify(args, b)
    rnd = random.Random(seed)
    worst = 0.0
    for _ in range(n):
        s = ([rnd.uniform(-0.6, 0.6), rnd.uniform(-1, 1), rnd.uniform(-0.4, 0.4)]
             + [rnd.uniform(-2, 2) for _ in range(3)]
             + [rnd.uniform(0.5, 1.5), rnd.uniform(0.1, 0.6), rnd.uniform(0, 0.1)])
        va, vb = float(fa(*s)), float(fb(*s))
        worst = max(worst, abs(va - vb) / max(1e-12, abs(va)))
    return worst


@pytest.fixture(scope="module")
def both():
    sub = {px: 0, py: 0, pz: 0, g: sp.Rational(98, 10)}
    return ([e.subs(sub) for e in derive.accelerations_symbolic()],
            [e.subs(sub) for e in pe.appendix()])


def test_printed_theta_is_the_derivation_times_cos_theta(both):
    """The one misprint of theta'': its denominator has cos(theta) for cos^2(theta)."""
    (thdd, _, _), (paper_th, _, _) = both
    assert _worst_relative(thdd, paper_th) > 1e-3           # as printed it differs ...
    assert _worst_relative(thdd, paper_th / sp.cos(th)) < 1e-12   # ... by that factor only


def test_read_phi_and_printed_alpha_are_the_derivation(both):
    (_, phdd, aldd), (_, paper_ph, paper_al) = both
    assert _worst_relative(aldd, paper_al) < 1e-12
    assert _worst_relative(phdd, paper_ph) < 1e-12


def test_toe_geometry_is_the_papers():
    toe = pe.PaperToe.from_height(1.0, 0.2, PAPER_TOE_HEIGHT)
    assert toe.l_sx == pytest.approx(1.011, abs=1e-12)
    assert math.cos(toe.mu) == pytest.approx((1 + 1.011**2 - 0.04) / (2 * 1.011), abs=1e-12)
    assert toe.ratio == pytest.approx((1 + 1.011**2 - 0.04) / (2 * 1.011**2), abs=1e-12)
    # the toe line lies on the slope at theta_touch: the toe tip's height is zero there
    a = math.sqrt(0.2**2 - PAPER_TOE_HEIGHT**2)
    assert a * math.sin(toe.theta_touch) + PAPER_TOE_HEIGHT * math.cos(toe.theta_touch) == \
        pytest.approx(0.0, abs=1e-15)


def test_toe_rule_is_eqs_9_and_10():
    toe = pe.PaperToe.from_height(1.0, 0.2, PAPER_TOE_HEIGHT)
    y = np.array([-0.04, 0.2, 0.1, -1.2, -2.4, 0.3])
    yp = pe.toe_contact(y, toe)
    np.testing.assert_allclose(yp, [y[0] + toe.mu, y[1] + toe.mu, y[2], y[3] * toe.ratio,
                                    y[4], y[5]], rtol=0, atol=1e-15)


def test_strike_rule_is_eqs_13_and_15_with_the_sway_rate_kept():
    toe = pe.PaperToe.from_height(1.0, 0.2, PAPER_TOE_HEIGHT)
    y = np.array([-0.5, -0.9, 0.07, -1.9, -2.8, -0.8])
    yp = pe.heel_strike(y, 1.0, toe.l_sx, toe.mu)
    assert yp[0] == y[0] - y[1] and yp[1] == toe.mu - y[1] and yp[2] == -y[2]
    assert yp[3] == pytest.approx(y[3] / 1.011 * math.cos(y[1] - toe.mu), rel=1e-14)
    assert yp[4] == pytest.approx(yp[3] * (1 - math.cos(yp[1])), rel=1e-14)
    assert yp[5] == -y[5]   # kept in the physical frame; the coordinates mirror


def test_planar_toe_contact_ratio_is_eq_9_in_both_models():
    """Planar limit: the paper's toe rule and the derived momentum rule both give eq. (9)."""
    params = AnalyticWalkerParams.planar_garcia()
    heights = FootHeights(toe=0.01, arch=None)
    toe = pe.PaperToe.from_height(1.0, 0.2, 0.01)
    for walker in (pe.PaperWalker(params, 0.009), AnalyticWalker(params, 0.009)):
        ev = walker.step(GARCIA_STATE, heights).events[0]
        assert ev.kind == "toe_contact"
        assert ev.state_after[3] / ev.state[3] == pytest.approx(toe.ratio, abs=1e-9)
        assert ev.state_after[0] == pytest.approx(ev.state[0], abs=1e-12)  # package convention


@pytest.mark.parametrize("params,state,slope", [
    (AnalyticWalkerParams.planar_garcia(), GARCIA_STATE, 0.009),
    (AnalyticWalkerParams(), PAPER_INITIAL_STATE, math.radians(1.5)),
])
def test_energy_drifts_with_the_printed_theta_only(params, state, slope):
    """Between impacts the printed theta'' does not conserve energy; divided by cos(theta)
    (the derivation's) it does, with everything else the paper's."""
    printed = pe.energy_spread(pe.PaperWalker(params, slope), state)
    derived = pe.energy_spread(pe.PaperWalker(params, slope, stance_equation="derived"), state)
    assert printed > 1e-4     # measured 2.4e-4 (planar), 1.5e-2 (3D) of the energy
    assert derived < 1e-8


def test_heel_phase_agrees_with_the_derived_model():
    """No toe, 3D, the paper's state: with the derivation's theta'' the paper's path runs the
    derived model's heel phase (its phi'' and alpha'' are the derivation's), so the first
    heel strike comes at the same time in the same state."""
    a = AnalyticWalker().step(PAPER_INITIAL_STATE, NO_TOE).events[-1]
    b = pe.PaperWalker(stance_equation="derived").step(PAPER_INITIAL_STATE, NO_TOE).events[-1]
    assert a.kind == b.kind == "heel_strike"
    assert b.time == pytest.approx(a.time, abs=1e-7)
    np.testing.assert_allclose(b.state, a.state, atol=1e-6)


def test_planar_strike_agrees_with_garcia_in_both_models():
    """Planar, no toe: eq. (13) with l_sx = l, mu = 0 is Garcia's cos(2 theta) rule, eq. (15)
    the derived swing rate: the whole step map of both walkers agrees."""
    params = AnalyticWalkerParams.planar_garcia()
    a = AnalyticWalker(params, 0.009).walk(GARCIA_STATE, NO_TOE, 5)
    b = pe.PaperWalker(params, 0.009, stance_equation="derived").walk(GARCIA_STATE, NO_TOE, 5)
    assert a.n_steps == b.n_steps == 5
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sb.duration == pytest.approx(sa.duration, abs=1e-7)
        np.testing.assert_allclose(sb.state, sa.state, atol=1e-6)
        assert sb.energy_lost == pytest.approx(sa.energy_lost, abs=1e-7)
        np.testing.assert_allclose(sb.heel_offset, sa.heel_offset, atol=1e-6)


def test_rejects_what_the_paper_has_no_rule_for():
    with pytest.raises(ParameterError, match="arch height"):
        pe.PaperWalker().step(PAPER_INITIAL_STATE, FootHeights(toe=None, arch=0.01))
    with pytest.raises(ParameterError, match="stance_equation"):
        pe.PaperWalker(stance_equation="typo")
    with pytest.raises(ParameterError, match="slope"):
        pe.PaperWalker(slope=float("nan"))
    with pytest.raises(ParameterError, match="non-finite"):
        pe.PaperWalker().step([np.nan, 0, 0, 0, 0, 0], NO_TOE)


# docs/model.md's table ("The paper's equations as printed"): `python -m
# toe_env.analytic.paper_equations`, times in seconds from the start of the walk.
DOCS_FIG8_9 = {
    "paper toe": {"toe_contact": 0.406, "heel_strikes": [0.902], "fall": 1.628},
    "paper no toe": {"toe_contact": None, "heel_strikes": [0.764], "fall": 1.179},
}


@pytest.mark.parametrize("name,heights", [("paper toe", PAPER_TOE), ("paper no toe", NO_TOE)])
def test_fig8_9_run_gives_the_documented_figures(name, heights):
    walk = pe.PaperWalker().walk(PAPER_INITIAL_STATE, heights, 4)
    got = pe.fig8_9_summary(walk)
    want = DOCS_FIG8_9[name]
    assert (got["toe_contact"] is None) == (want["toe_contact"] is None)
    if want["toe_contact"] is not None:
        assert got["toe_contact"] == pytest.approx(want["toe_contact"], abs=5e-4)
    assert got["heel_strikes"] == pytest.approx(want["heel_strikes"], abs=5e-4)
    assert got["fall"] == pytest.approx(want["fall"], abs=5e-4)
    assert got["fall_reason"] == "hip_low"


def test_cli_paper_json_is_one_document_with_the_events(capsys):
    assert main(["simulate", "--dynamics", "paper", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dynamics"] == "paper"
    walk = pe.PaperWalker().walk(PAPER_INITIAL_STATE, PAPER_TOE, 2)
    kinds = [e.kind for s in walk.steps for e in s.events]
    assert [e["kind"] for e in out["events"]] == kinds == [
        "toe_contact", "heel_strike", "fall_hip_low"]
    assert out["events"][0]["time"] == pytest.approx(walk.steps[0].events[0].time)
    assert out["events"][2]["time"] == pytest.approx(sum(s.duration for s in walk.steps))
    for e in out["events"]:
        assert set(e) == {"step", "kind", "time", "state", "state_after"}
        assert len(e["state"]) == len(e["state_after"]) == 6
        assert all(math.isfinite(v) for v in e["state"] + e["state_after"])
    assert out["steps_completed"] == walk.n_steps == 1 and out["fell"]


def test_cli_default_dynamics_is_the_derived_model(capsys):
    assert main(["simulate", "--json", "--steps", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dynamics"] == "derived"
    ev = AnalyticWalker().step(PAPER_INITIAL_STATE, PAPER_TOE).events[0]
    assert out["events"][0]["time"] == pytest.approx(ev.time)


def test_cli_paper_plot_and_bad_flags(tmp_path, capsys):
    png = tmp_path / "paper.png"
    assert main(["simulate", "--dynamics", "paper", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert main(["simulate", "--dynamics", "paper", "--arch-height", "0.01"]) == 2
    assert "arch height" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["simulate", "--dynamics", "papr"])
    assert "--dynamics" in capsys.readouterr().err
