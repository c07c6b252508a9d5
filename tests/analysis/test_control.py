"""Linearisation of the step map, the LQR controller, and the analysis command."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams, FootHeights, ParameterError
from toe_env.analytic.analysis import (
    ControllerSetup,
    analyze_grid,
    k_continuation,
    setup_gait,
    stability_boundary,
)
from toe_env.analytic.control import (
    ControlError,
    StepToStepLQR,
    augment,
    dlqr,
    linearize,
    lqr_policy_factory,
    perturbation,
    tolerated_perturbation,
)
from toe_env.analytic.gait import find_gait

NO = FootHeights(toe=None, arch=None)


@pytest.fixture(scope="module")
def planar_toe():
    """Planar gait with the toe touching every step (slope 0.009 rad, toe 30 mm)."""
    w = AnalyticWalker(AnalyticWalkerParams.planar_garcia(), 0.009)
    g0 = find_gait(w, NO)
    h = FootHeights(toe=0.03, arch=None)
    g = find_gait(w, h, guess=g0.state)
    assert g.contacts == ("toe",)
    return w, g, h


@pytest.fixture(scope="module")
def lateral():
    """The laterally unstable 3D gait of the controller experiment (toe and arch touch)."""
    return setup_gait(ControllerSetup())


def test_linearisation_schemes_agree(lateral):
    w, g, h = lateral
    a = linearize(w, g.state, h, ("toe", "arch"), eps=1e-6, scheme="central")
    b = linearize(w, g.state, h, ("toe", "arch"), eps=1e-4, scheme="central4")
    c = linearize(w, g.state, h, ("toe", "arch"), eps=1e-7, scheme="forward")
    scale_a = np.max(np.abs(a.A))
    assert np.max(np.abs(a.A - b.A)) < 1e-5 * scale_a
    assert np.max(np.abs(a.B - b.B)) < 1e-5 * np.max(np.abs(a.B))
    assert np.max(np.abs(a.A - c.A)) < 1e-3 * scale_a
    assert np.max(np.abs(a.B - c.B)) < 1e-3 * np.max(np.abs(a.B))


def test_one_step_error_is_quadratic(lateral):
    w, g, h = lateral
    lin = linearize(w, g.state, h, ("toe", "arch"))
    rng = np.random.default_rng(3)
    d = rng.standard_normal(6)
    du = rng.standard_normal(2) * 1e-2  # heights move with the state, m per unit size
    d /= np.linalg.norm(d)
    errs = []
    sizes = [1e-4, 1e-5, 1e-6]
    for s in sizes:
        hh = FootHeights(toe=h.toe + s * du[0], arch=h.arch + s * du[1])
        res = w.step(g.state + s * d, hh)
        assert not res.fell
        errs.append(np.linalg.norm(res.state - lin.predict(s * d, s * du)))
    # error ~ C s^2: each factor 10 in s gives ~ factor 100 in the error
    for e0, e1 in itertools.pairwise(errs):
        assert 30 < e0 / e1 < 300, errs


def test_planar_toe_linearisation(planar_toe):
    w, g, h = planar_toe
    a = linearize(w, g.state, h, ("toe",), eps=1e-6)
    b = linearize(w, g.state, h, ("toe",), eps=1e-4, scheme="central4")
    assert a.A.shape == (4, 4) and a.B.shape == (4, 1)
    np.testing.assert_allclose(a.B, b.B, rtol=1e-5, atol=1e-8)
    # the state part of the linearisation is the gait's own Jacobian
    np.testing.assert_allclose(a.A, g.jacobian, rtol=1e-4, atol=1e-6)


def test_augment_and_dlqr_shapes():
    A = np.array([[2.0, 1.0], [0.0, 0.5]])
    B = np.array([[0.0], [1.0]])
    Az, Bz = augment(A, B)
    assert Az.shape == (3, 3) and Bz.shape == (3, 1)
    assert np.all(Az[2] == 0) and Bz[2, 0] == 1.0
    K, S = dlqr(Az, Bz, np.eye(3), np.eye(1))
    assert np.max(np.abs(np.linalg.eigvals(Az - Bz @ K))) < 1
    with pytest.raises(ControlError):
        dlqr(Az, Bz, np.eye(3), -np.eye(1))
    with pytest.raises(ControlError):
        augment(np.eye(3), B)


def test_closed_loop_multipliers_inside_unit_circle(lateral, planar_toe):
    w, g, h = lateral
    assert g.max_multiplier > 1.5  # laterally unstable
    for inputs in (("toe", "arch"), ("arch",)):
        c = StepToStepLQR(w, g.state, h, inputs)
        assert np.max(np.abs(c.closed_loop_multipliers())) < 1.0
    w, g, h = planar_toe
    c = StepToStepLQR(w, g.state, h, ("toe",))
    assert np.max(np.abs(c.closed_loop_multipliers())) < 1.0


def test_controller_policy_interface_and_clipping(lateral):
    w, g, h = lateral
    c = StepToStepLQR(w, g.state, h, ("toe", "arch"))
    c.reset()
    out = c.act(g.state, h)
    assert isinstance(out, FootHeights)
    assert out.toe == pytest.approx(h.toe, abs=1e-9) and out.arch == pytest.approx(h.arch, abs=1e-9)
    far = g.state.copy()
    far[2] += 0.3
    out = c.act(far, h)
    lo, hi = w.params.toe_height_range()
    assert lo <= out.toe <= hi
    lo, hi = w.params.arch_height_range()
    assert lo <= out.arch <= hi
    assert c.n_clipped >= 1
    with pytest.raises(ControlError):
        c.act(np.full(6, np.nan), h)
    with pytest.raises(ControlError):
        c.act(g.state[:3], h)
    with pytest.raises(ControlError):
        StepToStepLQR(w, g.state, FootHeights(toe=0.03, arch=None), ("arch",))
    with pytest.raises(ControlError):
        StepToStepLQR(w, g.state, h, ("heel",))
    with pytest.raises(ControlError):  # not a fixed point
        StepToStepLQR(w, g.state + 0.01, h, ("toe", "arch"))


def test_lqr_walks_where_fixed_heights_fall(lateral):
    w, g, h = lateral
    c = StepToStepLQR(w, g.state, h, ("toe", "arch"))
    lqr = tolerated_perturbation(w, g.state, h, lqr_policy_factory(c), [1e-6], n_trials=3,
                                 n_steps=100, seed=0)
    fixed = tolerated_perturbation(w, g.state, h, None, [1e-6], n_trials=3, n_steps=100,
                                   seed=0)
    assert min(lqr.steps[0]) == 100
    assert max(fixed.steps[0]) < 20


def test_perturbation_is_seeded_and_sized():
    w = AnalyticWalker(AnalyticWalkerParams.planar_garcia(), 0.009)
    a = perturbation(w, 1e-3, np.random.default_rng(1))
    b = perturbation(w, 1e-3, np.random.default_rng(1))
    assert np.array_equal(a, b) and a[2] == 0 and a[5] == 0
    T = np.sqrt(w.params.l / w.params.g)
    scaled = a.copy()
    scaled[3:] *= T
    assert np.linalg.norm(scaled) == pytest.approx(1e-3)


def test_garcia_boundary_on_small_grid():
    rows = analyze_grid("planar", [0.014, 0.0145, 0.015, 0.0155, 0.016], [None],
                        basin_trials=0, progress=False)
    s = stability_boundary(rows, None)
    assert s is not None and 0.0145 < s < 0.0158
    lead = [r.leading_multiplier_re for r in rows if r.slope > s]
    assert all(m < -1 for m in lead)  # through -1: period doubling


def test_k_continuation_gives_lateral_instability():
    g = k_continuation(AnalyticWalkerParams(k=0.02), 0.009, NO)
    assert 30 < g.max_multiplier < 60
    with pytest.raises(ParameterError, match="3D model"):
        k_continuation(AnalyticWalkerParams.planar_garcia(), 0.009, NO)


def test_analyze_command_tiny_grid(tmp_path):
    from toe_env.cli import main

    rc = main(["analyze", "--walker", "planar", "--slopes", "0.006,0.009", "--toe-heights",
               "none,0.03", "--basin-trials", "2", "--basin-steps", "10", "--basin-sizes",
               "1e-4,1e-2", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    data = json.loads((tmp_path / "gaits_planar.json").read_text())
    assert data["summary"]["n_points"] == 4
    row = [r for r in data["rows"] if r["toe"] is None and r["slope"] == 0.009][0]
    assert row["found"] and abs(row["state"][0] - 0.2003) < 1e-3
    assert row["basin"] == 1e-2
    assert (tmp_path / "gaits_planar.csv").read_text().count("\n") == 5
    assert (tmp_path / "analysis_planar_map.png").exists()
    assert (tmp_path / "analysis_planar_vs_slope.png").exists()


def test_analyze_command_bad_input(tmp_path, capsys):
    from toe_env.cli import main

    with pytest.raises(SystemExit):
        main(["analyze", "--slopes", "0.6", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        main(["analyze", "--toe-heights", "-1", "--out", str(tmp_path)])
    assert main(["analyze", "--walker", "none", "--out", str(tmp_path)]) == 2


def test_resuming_a_stance_at_mid_stance_gives_the_same_strike():
    """AnalyticWalker.step(mid_state, pivot=..., visited=...) continues the stance exactly."""
    from toe_env.analytic.analysis import ControllerSetup, setup_gait
    walker, g, heights = setup_gait(ControllerSetup())
    full = walker.step(g.state, heights)
    assert full.contacts_before_mid() == ("arch",)  # the arch touches just after the strike
    rest = walker.step(full.mid_state, heights, **full.resume_at_mid())
    assert rest.contacts == ("toe",)
    assert rest.duration == pytest.approx(full.duration - full.mid_time, abs=1e-8)
    np.testing.assert_allclose(rest.state, full.state, atol=1e-8)


def test_mid_stance_lqr_is_stable_and_sees_pushes_earlier():
    from toe_env.analytic.analysis import ControllerSetup, setup_gait
    from toe_env.analytic.control import MidStanceLQR, StepToStepLQR, push_tolerance
    setup = ControllerSetup()
    walker, g, heights = setup_gait(setup)
    strike = StepToStepLQR(walker, g.state, heights, setup.inputs)
    mid = MidStanceLQR(walker, g.state, heights, setup.inputs)
    assert np.max(np.abs(mid.closed_loop_multipliers())) < 1.0
    res = push_tolerance(walker, g.state, heights,
                         {"strike": (strike, "strike"), "mid": (mid, "mid_stance")},
                         pushes=setup.pushes, n_trials=setup.n_trials, n_steps=100,
                         seed=setup.seed)
    assert setup.pushes[:3] == (1e-7, 1e-6, 3e-6)
    # small pushes: both walk the whole episode; at 3e-6 per strike only the mid-stance
    # decision (which sees the push before choosing) still does, in every trial
    assert res["strike"]["mean_steps"][:2] == [100, 100] and res["mid"]["mean_steps"][:2] == [100, 100]
    assert res["mid"]["tolerated"] > res["strike"]["tolerated"]
    assert res["mid"]["mean_steps"][2] == 100 and res["strike"]["mean_steps"][2] < 100


def test_step_restart_rejects_bad_pivots():
    from toe_env.analytic import PAPER_INITIAL_STATE, AnalyticWalker, FootHeights, ParameterError
    w = AnalyticWalker()
    with pytest.raises(ParameterError, match="pivot"):
        w.step(PAPER_INITIAL_STATE, FootHeights(0.01), pivot="knee")
    with pytest.raises(ParameterError, match="retracted"):
        w.step(PAPER_INITIAL_STATE, FootHeights(0.01, None), pivot="arch")
