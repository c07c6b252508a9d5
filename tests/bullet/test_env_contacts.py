"""The treadmill env speaks the analytic env's vocabulary: ``info["contacts"]`` names pin
kinds ("toe", "arch"), and the reset option ``"slope"`` is in rad, so agents/evaluate.py
counts contacts and agents/conditions.py sets slopes the same way on both envs."""

import math

import numpy as np
import pytest

from agents.conditions import Condition
from agents.evaluate import rollout
from agents.policies.fixed import paper_policy
from toe_env.bullet.tuned import TUNED_PINS
from toe_env.envs.treadmill_walker import SLOPE_RANGE, TreadmillWalkerEnv, contact_kinds


def test_contact_kinds_maps_pin_links_to_the_analytic_vocabulary():
    assert contact_kinds(()) == ()
    assert contact_kinds(("right_toe_pin", "left_toe_pin")) == ("toe",)
    assert contact_kinds(("left_arch_pin", "right_toe_pin")) == ("toe", "arch")


def test_info_contacts_name_toe_and_arch_and_keep_the_side():
    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        action = 2.0 * np.asarray(TUNED_PINS) / np.asarray(env.plant.travel) - 1.0
        kinds, pins = set(), set()
        for _ in range(30):
            _, _, term, _, info = env.step(action)
            assert set(info["contacts"]) <= {"toe", "arch"}
            assert contact_kinds(info["contact_pins"]) == info["contacts"]
            kinds |= set(info["contacts"])
            pins |= set(info["contact_pins"])
            if term:
                break
        assert "toe" in kinds  # the tuned pins touch the belt
        assert any(p.startswith(("left_", "right_")) for p in pins)
    finally:
        env.close()


def test_evaluate_counts_the_treadmills_toe_contacts():
    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        ep = rollout(env, paper_policy(), Condition(slope=math.radians(5.5), seed=0, bin=0),
                     max_steps=15)
        assert ep.toe_contacts > 0
    finally:
        env.close()


def test_reset_option_slope_is_in_rad_like_the_analytic_env():
    env = TreadmillWalkerEnv()
    try:
        _, info = env.reset(seed=0, options={"slope": 0.05})
        assert env.unwrapped.slope == pytest.approx(0.05)
        assert info["slope"] == pytest.approx(0.05)
        with pytest.raises(ValueError, match=r"options\['slope'\]"):
            env.reset(options={"slope": SLOPE_RANGE[1] + 0.01})
        with pytest.raises(ValueError, match="'slope' in rad"):
            env.reset(options={"slope_deg": 3.0})
    finally:
        env.close()


def test_each_touched_pin_has_the_body_angles_of_its_first_touch():
    """``info["touch_angles"]`` names every pin kind of ``info["contacts"]`` with the
    body's (roll, pitch) at its first touch, within the fall thresholds; the evaluator
    averages them per episode and the report shows them."""
    import numpy as np

    from agents.compare.report import _pins_section
    from agents.evaluate import summarise_group

    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        for _ in range(6):
            _, _, term, _, info = env.step(np.array([-1.0, -1.0], np.float32))  # flush
            assert set(info["touch_angles"]) == set(info["contacts"])
            for roll, pitch in info["touch_angles"].values():
                assert abs(roll) <= 0.7 and abs(pitch) <= 1.2  # (body_roll, body_pitch)
            if term:
                break
        ep = rollout(env, paper_policy(), Condition(slope=math.radians(5.5), seed=0, bin=0),
                     max_steps=10)
    finally:
        env.close()
    assert ep.toe_contacts > 0 and 0.0 <= ep.toe_touch_roll < 40.0
    assert math.isfinite(ep.toe_touch_pitch)
    row = {"policy": "paper toe", "condition": "all", **summarise_group([ep])}
    assert row["toe_touch_roll"] == pytest.approx(ep.toe_touch_roll)
    text = "\n".join(_pins_section([row]))
    assert "## How the pins act" in text and f"| {ep.toe_touch_roll:.1f}, " in text
    # an env that gives no angles (the analytic ones): no section
    assert _pins_section([{**row, "toe_touch_roll": None, "arch_touch_roll": None}]) == []
