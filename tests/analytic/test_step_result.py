"""AnalyticStepResult of the fast path: the lazily decoded parts agree with the eager ones, and
every step owns its output (no step overwrites an earlier result)."""

import math
import pickle

import numpy as np
import pytest

from toe_env.analytic import PAPER_INITIAL_STATE, AnalyticWalker, AnalyticWalkerParams, FootHeights
from toe_env.analytic.reference import ReferenceWalker

# (heights, contacts of the first step from the paper's state, 3D walker): none, one, two
CASES = [
    (FootHeights(toe=None, arch=None), ()),
    (FootHeights(toe=0.0089395, arch=None), ("toe",)),
    (FootHeights(toe=0.02, arch=0.01), ("arch", "toe")),
]


@pytest.mark.parametrize("heights, expected", CASES)
def test_contacts_agree_with_events_and_reference(heights, expected):
    walker = AnalyticWalker(AnalyticWalkerParams())
    res = walker.step(PAPER_INITIAL_STATE, heights)
    ref = ReferenceWalker(AnalyticWalkerParams()).step(PAPER_INITIAL_STATE, heights)
    from_events = tuple(e.kind.split("_")[0] for e in res.events[:-1])
    assert res.contacts == from_events == ref.contacts
    assert res.contacts == expected
    assert res.events[-1].kind in ("heel_strike", "hip_low", "theta_limit", "alpha_limit")
    np.testing.assert_array_equal(res.events[-1].state_after, res.state)
    assert res.step_length == res.heel_offset[0]


def test_each_step_owns_its_result():
    walker = AnalyticWalker(AnalyticWalkerParams())
    toe = FootHeights(toe=0.0089395, arch=None)
    first = walker.step(PAPER_INITIAL_STATE, toe)
    kept = (first.state.copy(), first.duration, first.contacts, first.mid_time,
            first.mid_state.copy())
    second = walker.step(first.state, FootHeights(toe=None, arch=None))
    assert second.duration != kept[1]
    np.testing.assert_array_equal(first.state, kept[0])
    assert (first.duration, first.contacts, first.mid_time) == kept[1:4]
    np.testing.assert_array_equal(first.mid_state, kept[4])
    # and a pickled result keeps everything
    again = pickle.loads(pickle.dumps(first))
    assert again.contacts == first.contacts and again.mid_time == first.mid_time
    assert [e.kind for e in again.events] == [e.kind for e in first.events]


def test_with_slope_is_a_new_walker_on_that_slope():
    """``AnalyticWalker.with_slope`` (no validation again) steps exactly like a new AnalyticWalker, and
    leaves the walker it came from alone."""
    base = AnalyticWalker(AnalyticWalkerParams(), 0.02)
    other = base.with_slope(0.027)
    fresh = AnalyticWalker(AnalyticWalkerParams(), 0.027)
    np.testing.assert_array_equal(other.par, fresh.par)
    assert other.slope == 0.027 and base.slope == 0.02 and other.par is not base.par
    heights = FootHeights(toe=0.0089395, arch=None)
    a, b = other.step(PAPER_INITIAL_STATE, heights), fresh.step(PAPER_INITIAL_STATE, heights)
    np.testing.assert_array_equal(a.state, b.state)
    assert a.duration == b.duration and a.contacts == b.contacts
    np.testing.assert_array_equal(base.par, AnalyticWalker(AnalyticWalkerParams(), 0.02).par)
    with pytest.raises(Exception, match="slope"):
        base.with_slope(0.6)
    par = base.par
    base.set_slope(0.027)  # in place
    assert base.slope == 0.027 and base.par is par
    np.testing.assert_array_equal(base.par, fresh.par)
    np.testing.assert_array_equal(base.step(PAPER_INITIAL_STATE, heights).state, b.state)
    with pytest.raises(Exception, match="slope"):
        base.set_slope(math.nan)
    assert base.slope == 0.027  # a bad slope changes nothing


def test_contact_key_packs_the_contacts_in_order():
    from toe_env.analytic.dynamics import G_ARCH, G_HEEL, G_TOE
    from toe_env.analytic.integrator import EV_ROW, MAX_EVENTS, O_EV, OUT_SIZE, contact_key
    from toe_env.analytic.simulator import contact_names, contacts_in

    out = np.zeros(OUT_SIZE)
    codes = [G_ARCH, G_TOE, G_ARCH, G_TOE, G_TOE, G_ARCH, G_TOE, G_HEEL]  # MAX_EVENTS rows
    assert len(codes) == MAX_EVENTS
    for i, c in enumerate(codes):
        out[O_EV + i * EV_ROW] = c
    names = {G_TOE: "toe", G_ARCH: "arch"}
    for n_ev in range(1, MAX_EVENTS + 1):
        expected = tuple(names[c] for c in codes[:n_ev - 1])
        assert contacts_in(out, n_ev) == expected
        assert contact_names(contact_key(out, n_ev)) == expected
    assert contact_key(out, 1) == 0
    # More events than the buffer keeps: the contacts it kept (the last row counts as the end).
    assert contacts_in(out, MAX_EVENTS + 3) == contacts_in(out, MAX_EVENTS)
