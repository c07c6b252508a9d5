"""The shared env vocabulary: reward modes, their parts, fall codes; the analytic env's
slope and observation structure."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from toe_env.analytic.simulator import FALL_REASONS
from toe_env.envs.toe_walker import OBS_UNITS
from toe_env.envs.vocabulary import (
    FALL_CODES,
    REWARDS,
    GaitTrackingReward,
    SpeedReward,
    StepRecord,
    StepsReward,
    make_reward,
)


def test_fall_codes_cover_the_analytic_reasons_and_are_snake_case():
    assert set(FALL_REASONS.values()) | {"non_finite_state"} <= set(FALL_CODES)
    for code in FALL_CODES:
        assert code == code.lower() and " " not in code and code.isascii()


def test_parts_per_mode():
    walk = StepRecord(fell=False, speed=0.5, tracking_error=0.25)
    fall = StepRecord(fell=True)
    assert StepsReward(fall_penalty=2.0).parts(walk) == {"reward_alive": 1.0, "reward_fall": 0.0}
    assert StepsReward(fall_penalty=2.0).parts(fall) == {"reward_alive": 0.0, "reward_fall": -2.0}
    sp = SpeedReward(target_speed=0.4, speed_weight=2.0)
    assert sp.parts(walk)["reward_speed"] == pytest.approx(-0.2)
    assert sp.parts(fall)["reward_speed"] == 0.0
    gt = GaitTrackingReward(tracking_weight=3.0)
    assert gt.parts(walk)["reward_tracking"] == pytest.approx(-0.75)
    assert gt.parts(StepRecord(fell=False))["reward_tracking"] == 0.0
    for cls in REWARDS.values():
        mode = cls()
        assert tuple(mode.parts(walk)) == mode.part_names == tuple(mode.parts(fall))
    # a completed step that also ends the episode (mid-stance decisions)
    both = StepsReward(fall_penalty=1.0).parts(StepRecord(fell=True, completed=True))
    assert both == {"reward_alive": 1.0, "reward_fall": -1.0}
    # no negative zero in a fall-free sum
    assert math.copysign(1.0, StepsReward().parts(fall)["reward_fall"]) == 1.0


def test_make_reward_picks_its_settings_and_names_bad_input():
    mode = make_reward("speed", fall_penalty=1.0, target_speed=0.7, tracking_weight=5.0)
    assert isinstance(mode, SpeedReward) and mode.target_speed == 0.7
    with pytest.raises(ValueError, match="reward must be one of"):
        make_reward("sped")
    with pytest.raises(ValueError, match="speed_weight"):
        make_reward("speed", speed_weight=math.nan)
    with pytest.raises(ValueError, match="fall_penalty"):
        make_reward("steps", fall_penalty="1")


@pytest.mark.parametrize("env_id, names", [
    ("toe_env:ToeWalker-v1", ["theta", "phi", "alpha", "theta_dot", "phi_dot", "alpha_dot",
                              "toe_height", "arch_height", "slope"]),
    ("toe_env:ToeWalkerToeOnly-v1", ["theta", "phi", "alpha", "theta_dot", "phi_dot",
                                     "alpha_dot", "toe_height", "slope"]),
    ("toe_env:ToeWalkerPlanar-v1", ["theta", "phi", "theta_dot", "phi_dot", "toe_height",
                                    "slope"]),
])
def test_observation_structure_names_the_entries(env_id, names):
    env = gym.make(env_id)
    u = env.unwrapped
    obs, info = env.reset(seed=3)
    st = u.observation_structure
    assert list(st) == names and set(st) <= set(OBS_UNITS)
    covered = np.concatenate([np.arange(obs.size)[s] for s in st.values()])
    assert covered.tolist() == list(range(obs.size))
    phys = u.physical_observation(obs)  # (the 3D ids observe the deviation from the gait)
    assert phys[st["slope"]][0] == pytest.approx(u.slope, rel=1e-6)
    assert phys[st["toe_height"]][0] == pytest.approx(info["toe_height"], rel=1e-6)
    assert u.slope == info["slope"]
    lo, hi = u.slope_range
    assert lo <= u.slope <= hi
    with pytest.raises(AttributeError):
        u.slope = 0.0
    env.close()


def test_observation_structure_without_slope():
    env = gym.make("toe_env:ToeWalker-v1", observe_slope=False)
    assert "slope" not in env.unwrapped.observation_structure
    assert env.unwrapped.slope == pytest.approx(math.radians(1.5))
