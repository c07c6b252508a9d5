"""TreadmillWalker-v0 speaks the analytic env's vocabulary: reward parts, fall codes, a
public ``slope`` and an ``observation_structure`` that agents read instead of indices."""

import math

import gymnasium as gym
import numpy as np
import pytest

from agents.policies import SlopeScheduledHeights, heights_to_action
from toe_env.bullet.walk import FALL_REASONS
from toe_env.envs.treadmill_walker import (
    OBS_NAMES,
    OBS_UNITS,
    SLOPE_RANGE_DEG,
    TreadmillWalkerEnv,
)
from toe_env.envs.vocabulary import FALL_CODES, REWARDS

ACTION = np.array([-0.5, -1.0], dtype=np.float32)


def _episode(env, options=None, n=3):
    env.reset(seed=0, options=options)
    out = []
    for _ in range(n):
        _, reward, terminated, _, info = env.step(ACTION)
        out.append((reward, terminated, info))
        if terminated:
            break
    return out


@pytest.mark.parametrize("mode", ["steps", "speed"])
def test_reward_parts_are_the_shared_ones_and_add_up(mode):
    env = TreadmillWalkerEnv(reward=mode, fall_penalty=2.0, target_speed=0.1, speed_weight=3.0)
    try:
        steps = _episode(env, n=2) + _episode(env, {"launch": {"pitch_rate": 10.0, "stance_angle": -0.5}})
    finally:
        env.close()
    names = set(REWARDS[mode].part_names)
    assert {"reward_alive", "reward_fall"} <= names
    walked = [s for s in steps if not s[1]]
    fell = [s for s in steps if s[1]]
    assert walked and fell
    for reward, _, info in steps:
        parts = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert set(parts) == names
        assert reward == pytest.approx(sum(parts.values()))
    for _reward, _, info in walked:
        assert info["reward_alive"] == 1.0 and info["reward_fall"] == 0.0
        if mode == "speed":
            assert info["reward_speed"] == pytest.approx(-3.0 * abs(info["speed"] - 0.1))
    for reward, _, info in fell:
        assert info["reward_alive"] == 0.0 and reward == -2.0


def test_reward_mode_without_a_meaning_here_is_refused():
    with pytest.raises(ValueError, match="reward"):
        TreadmillWalkerEnv(reward="gait_tracking")


def test_fall_codes_are_the_shared_snake_case_ones():
    assert set(FALL_REASONS) <= set(FALL_CODES)
    cases = [({"max_step_time": 0.05}, None, "no_heel_strike"),  # strikes count from 0.08 s
             ({}, {"launch": {"pitch_rate": 10.0, "stance_angle": -0.5}}, "body_pitch"),
             ({"belt_speed": 3.0}, None, "off_belt_back")]
    for kwargs, options, code in cases:
        env = TreadmillWalkerEnv(**kwargs)
        try:
            _, terminated, info = _episode(env, options)[-1]
        finally:
            env.close()
        assert terminated and info["fall_reason"] == code


def test_slope_property_is_the_belts_slope_in_rad():
    env = TreadmillWalkerEnv(slope_deg=6.0, slope_range_deg=2.0)
    try:
        assert env.slope == pytest.approx(math.radians(6.0))  # before the first reset
        seen = set()
        for seed in range(3):
            obs, info = env.reset(seed=seed)
            assert math.radians(4.0) <= env.slope <= math.radians(8.0)
            assert obs[env.observation_structure["slope"]][0] == pytest.approx(env.slope)
            assert info["slope"] == env.slope
            seen.add(env.slope)
        assert len(seen) == 3  # drawn per episode
        env.reset(options={"slope": math.radians(3.0)})
        assert env.slope == pytest.approx(math.radians(3.0))
        assert env.step(ACTION)[4]["slope"] == pytest.approx(math.radians(3.0))
    finally:
        env.close()


def test_observation_structure_names_every_entry_with_its_unit():
    env = TreadmillWalkerEnv()
    try:
        structure = env.observation_structure
        assert tuple(structure) == OBS_NAMES and set(OBS_UNITS) == set(OBS_NAMES)
        covered = np.concatenate([np.arange(23)[sl] for sl in structure.values()])
        np.testing.assert_array_equal(covered, np.arange(env.observation_space.shape[0]))
        obs, _ = env.reset(seed=0, options={"pins": (0.004, 0.012)})
        assert obs[structure["stance_toe"]][0] == pytest.approx(0.004, abs=1e-6)
        assert obs[structure["stance_arch"]][0] == pytest.approx(0.012, abs=1e-6)
        assert obs[structure["stance_side"]][0] == 1.0  # launched on the left foot
        assert OBS_UNITS["stance_toe"] == "m" and OBS_UNITS["slope"] == "rad"
    finally:
        env.close()


def test_slope_bounds_agree_between_space_docstring_and_simulation():
    env = TreadmillWalkerEnv()
    try:
        i = env.observation_structure["slope"]
        lo, hi = env.observation_space.low[i][0], env.observation_space.high[i][0]
    finally:
        env.close()
    assert (lo, hi) == (np.float32(math.radians(SLOPE_RANGE_DEG[0])),
                        np.float32(math.radians(SLOPE_RANGE_DEG[1])))
    assert SLOPE_RANGE_DEG == (-5.0, 15.0)
    doc = TreadmillWalkerEnv.__doc__
    assert f"{math.radians(-5.0):.4f}" in doc and f"{math.radians(15.0):.4f}" in doc
    with pytest.raises(ValueError, match="slope_deg"):
        TreadmillWalkerEnv(slope_deg=15.5)
    TreadmillWalkerEnv(slope_deg=15.0).close()


def test_per_slope_heights_see_the_treadmills_real_slope():
    # Two bins split at 4 deg with different toe heights: the policy must pick the bin of
    # the slope the env really has (without a public slope it read 0 rad: the low bin).
    split = math.radians(4.0)
    policy = SlopeScheduledHeights([(math.radians(-5.0), split, 0.002, 0.0),
                                    (split, math.radians(15.0), 0.008, 0.0)])
    env = gym.make("TreadmillWalker-v0")
    try:
        for slope_deg, toe in ((2.0, 0.002), (5.5, 0.008), (8.0, 0.008)):
            obs, info = env.reset(seed=0, options={"slope": math.radians(slope_deg)})
            policy.reset(env)
            np.testing.assert_array_equal(policy.act(obs, info),
                                          heights_to_action(env, toe, 0.0))
    finally:
        env.close()


def test_non_finite_physics_ends_the_episode_and_never_reaches_the_observation(monkeypatch):
    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        walk = env.walk
        good = walk.joint_states
        monkeypatch.setattr(walk, "joint_states",
                            lambda: tuple(np.full_like(x, np.nan) for x in good()))
        obs, reward, terminated, _, info = env.step(ACTION)
        assert terminated and info["fall_reason"] == "non_finite_state"
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert reward == 0.0 and info["reward_alive"] == 0.0
    finally:
        env.close()
