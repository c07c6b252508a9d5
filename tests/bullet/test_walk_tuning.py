"""The tuning's objective: what a candidate's walks count for in its score."""

import math

import numpy as np
import pytest

from toe_env.bullet import walk_tuning
from toe_env.bullet.trials import STEP_LIMIT, WalkOutcome

pytestmark = pytest.mark.bullet


def _walks(*pairs):
    return [WalkOutcome(n, end, 0.4 * n) for n, end in pairs]


def test_a_walk_that_leaves_the_belt_counts_as_a_failure_either_way():
    out = _walks((60, STEP_LIMIT), (37, "off_belt_side"), (12, "body_roll"), (20, "off_belt_front"))
    assert walk_tuning.counted_steps(out, 60) == [60, 0, 12, 0]
    assert walk_tuning.counted_steps(out, 60, longer_is_better=False) == [60, 60, 12, 60]


def test_counted_steps_are_capped():
    assert walk_tuning.counted_steps(_walks((80, STEP_LIMIT)), 60) == [60]


def test_the_score_counts_side_exits_against_the_candidate(monkeypatch):
    """With the pins, a side exit after 37 steps scores as no walk; retracted, as the cap."""
    pins_down = _walks((60, STEP_LIMIT), (37, "off_belt_side"), (60, STEP_LIMIT))
    retracted = _walks((5, "body_roll"), (50, "off_belt_side"), (4, "body_roll"))

    def fake_trials(walk, launches, pins, max_steps, belt_speed):
        assert len(launches) == 3 and max_steps == 60
        return pins_down if pins is not None else retracted

    monkeypatch.setattr(walk_tuning, "walk_trials", fake_trials)
    rec = walk_tuning.evaluate(walk_tuning.current(), 3, 60, seed=0, retracted_weight=1.0)
    # pins: counted [60, 0, 60] -> median 60 + mean 40 / 10; retracted: [5, 60, 4] -> median 5
    assert rec["score"] == pytest.approx(60 + 4.0 - 5)
    assert rec["steps"] == [60, 37, 60] and rec["retracted"] == [5, 50, 4]
    assert rec["retracted_ends"] == ["body_roll", "off_belt_side", "body_roll"]


def test_every_walker_coordinate_is_searched_within_its_parameter_range():
    from dataclasses import fields

    from toe_env.bullet.params import BulletWalkerParams

    ranges = {f.name: f.metadata.get("range") for f in fields(BulletWalkerParams)}
    walker = {k: v for k, v in walk_tuning.SPACE.items() if v[0] == "walker"}
    assert {"toe_x", "arch_y", "sole_radius", "foot_width"} <= set(walker)
    for name, (_, lo, hi) in walker.items():
        assert ranges[name][0] <= lo < hi <= ranges[name][1], name


def _clearance(radius, offset, height, a):
    """Height [m] of a point pin above the belt once the runner has rolled by ``a``."""
    return radius - (radius - height) * math.cos(a) - offset * math.sin(a)


@pytest.mark.parametrize("radius,offset", [(0.42, 0.05), (0.42, 0.02), (0.12, 0.05), (0.3, 0.06)])
@pytest.mark.parametrize("angle", [0.0, 0.01, 0.05, 0.1, 0.15, 0.21, 0.3])
def test_a_pin_first_touches_at_its_angle_or_at_the_largest_one_it_can(radius, offset, angle):
    """The pin clears the belt at every smaller roll and touches at the angle asked, or,
    past asin(offset / radius), at that bound (no pin on this foot touches first later)."""
    h = walk_tuning.pin_height(radius, offset, angle)
    reach = math.asin(offset / radius)
    first = min(angle, reach)
    assert _clearance(radius, offset, h, first) == pytest.approx(0.0, abs=1e-9)
    for a in np.linspace(0.0, first, 50)[1:-1] if first > 0 else []:
        assert _clearance(radius, offset, h, a) > 0.0
    assert walk_tuning.touch_angle(radius, offset, h) == pytest.approx(first, abs=1e-6)


def test_a_pin_inside_the_runner_never_touches():
    assert walk_tuning.touch_angle(0.42, 0.02, 0.001) == math.inf
    assert walk_tuning.touch_angle(0.42, 0.02, 0.0) == pytest.approx(0.0, abs=1e-12)


def test_the_tuned_angles_give_the_tuned_pins():
    """The search's start point (the tuned walk) has the heights the walk uses."""
    from toe_env.bullet.params import BulletWalkerParams
    from toe_env.bullet.tuned import TUNED_ANGLES, TUNED_PINS

    wp = BulletWalkerParams()
    assert walk_tuning.pins_for(wp, *TUNED_ANGLES) == pytest.approx(TUNED_PINS, abs=1e-12)
    x = walk_tuning.current()
    assert (x["toe_angle"], x["arch_angle"]) == TUNED_ANGLES
