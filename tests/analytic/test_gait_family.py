"""GaitFamily: the periodic gait over a slope interval without a per-slope search."""

import math

import numpy as np
import pytest

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams, FootHeights
from toe_env.analytic.gait import PLANAR_IDX, GaitFamily, GaitNotFound, find_gait, step_map

PLANAR = AnalyticWalkerParams.planar_garcia()
NO_CONTACT = FootHeights(toe=0.06, arch=None)  # the planar env's default: out of reach


@pytest.fixture(scope="module")
def family():
    return GaitFamily(PLANAR, NO_CONTACT, (0.004, 0.012))


def test_family_states_are_the_gaits_newton_finds(family):
    assert family.residual <= 1e-9
    assert family.nodes[0] == pytest.approx(0.004) and family.nodes[-1] == pytest.approx(0.012)
    for slope in np.random.default_rng(0).uniform(0.004, 0.012, 5).tolist() + [0.004, 0.012]:
        walker = AnalyticWalker(PLANAR, slope)
        x = family.state(slope)
        assert x.shape == (6,) and x[2] == x[5] == 0.0
        fx, fell = step_map(walker, x[PLANAR_IDX], NO_CONTACT)
        assert not fell
        assert np.max(np.abs(fx - x[PLANAR_IDX])) < 1e-9  # a fixed point of the step map
        np.testing.assert_allclose(x, find_gait(walker, NO_CONTACT).state, rtol=0, atol=1e-9)


def test_family_state_is_new_each_call(family):
    a = family.state(0.008)
    a[0] = math.nan
    assert np.isfinite(family.state(0.008)).all()


def test_the_check_rejects_a_poor_interpolant():
    # Three nodes cannot follow theta ~ slope^(1/3) to 1e-12 between them.
    with pytest.raises(GaitNotFound, match="no fixed point"):
        GaitFamily(PLANAR, NO_CONTACT, (0.004, 0.012), n_nodes=3, check_tol=1e-12)


@pytest.mark.parametrize("kwargs, msg", [
    ({"slopes": (0.012, 0.004)}, "lowest < highest"),
    ({"slopes": (0.004, math.nan)}, "finite"),
    ({"n_nodes": 1}, "n_nodes"),
    ({"n_nodes": 2.5}, "n_nodes"),
    ({"check_tol": 0.0}, "check_tol"),
])
def test_bad_family_arguments_raise(kwargs, msg):
    args = {"slopes": (0.004, 0.012), **kwargs}
    with pytest.raises(ValueError, match=msg):
        GaitFamily(PLANAR, NO_CONTACT, **args)


def test_slope_outside_the_interval_raises(family):
    with pytest.raises(ValueError, match="outside"):
        family.state(0.013)
