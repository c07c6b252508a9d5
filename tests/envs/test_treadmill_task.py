"""TreadmillWalker-v1's task: its step limit, and how a walk that leaves the belt while
upright ends (its own code, never a fall's)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401  (registers the ids)
from toe_env.envs.treadmill_walker import TreadmillWalkerEnv
from toe_env.envs.vocabulary import FALL_CODES, WALKING

ENV_ID = "TreadmillWalker-v1"
#: The ending codes that say the hip left the belt (before any fall threshold was crossed).
OFF_BELT = ("off_belt_front", "off_belt_back", "off_belt_side")


def test_the_step_limit_is_300_steps_as_documented():
    """300 steps: "continues for many steps"; at 50 every policy reached the limit."""
    limit = gym.spec(ENV_ID).max_episode_steps
    assert limit == 300
    assert f"({limit} for ``{ENV_ID}``)" in (TreadmillWalkerEnv.__doc__ or "")


def _shift_sideways(env: TreadmillWalkerEnv, dy: float) -> None:
    """Move the whole walker ``dy`` [m] sideways over the belt, keeping its posture and
    velocities (as if it had drifted there while walking upright)."""
    c = env.walk.sim.client
    uid = env.walk.walker.uid
    pos, orn = c.getBasePositionAndOrientation(uid)
    c.resetBasePositionAndOrientation(uid, [pos[0], pos[1] + dy, pos[2]], orn)


@pytest.mark.bullet
def test_an_upright_walker_beyond_the_belts_side_ends_off_belt_side_not_as_a_fall():
    env = TreadmillWalkerEnv()
    try:
        half = env.walk.treadmill.params.width / 2
        # still on the belt, 0.1 m inside its edge: the step ends with a heel strike
        env.reset(seed=0)
        _shift_sideways(env, half - 0.1)
        _, _, terminated, _, info = env.step(np.ones(2))
        assert not terminated and info["fall_reason"] == WALKING
        # past the edge, upright: the walk ends at once with the off-belt code
        env.reset(seed=0)
        _shift_sideways(env, half + 0.1)
        obs, reward, terminated, truncated, info = env.step(np.ones(2))
        s = env.observation_structure
        assert terminated and not truncated
        assert info["fall_reason"] == "off_belt_side" and info["fall_reason"] in FALL_CODES
        assert info["time"] < 0.05  # (the first fall check, 10 ms in)
        assert abs(obs[s["roll"]][0]) < env.walk.max_roll
        assert abs(obs[s["pitch"]][0]) < env.walk.max_pitch
        assert env.walk.hip_state()[0][2] > env.walk.hip_min * env.walk.params.leg_length
        assert reward == info["reward_alive"] + info["reward_fall"]
    finally:
        env.close()


@pytest.mark.bullet
def test_a_fall_on_the_belt_gets_a_fall_code_not_an_off_belt_one():
    env = TreadmillWalkerEnv()
    try:
        # pitched over at once (the tuned walk, with its light legs, survives a pitch rate of
        # 10 rad/s alone)
        env.reset(seed=0, options={"launch": {"pitch_rate": 10.0, "stance_angle": -0.5}})
        _, _, terminated, _, info = env.step(np.ones(2))
        assert terminated and info["fall_reason"] == "body_pitch"
        assert info["fall_reason"] not in OFF_BELT
        assert abs(env.walk.hip_state()[0][1]) < env.walk.treadmill.params.width / 2
    finally:
        env.close()


@pytest.mark.bullet
def test_the_hip_velocity_over_the_belt_counts_the_belts_sideways_motion():
    """The belt moves sideways too (``TreadmillParams.lateral_follow``): the observed hip
    velocity relative to the belt surface subtracts the surface's velocity on both axes."""
    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        _shift_sideways(env, 0.3)  # off the centre line: the belt's lateral law pushes back
        for _ in range(3):
            obs, _, terminated, _, _ = env.step(np.ones(2))
            assert not terminated
        tm = env.walk.treadmill
        assert abs(tm.lateral_speed) > 0.01
        _, _, lin, _ = env.walk.hip_state()
        s = env.observation_structure
        seen = [obs[s[f"v{axis}"]][0] for axis in "xyz"]
        assert seen == pytest.approx(list(lin - np.array(tm.surface_velocity())), abs=1e-5)
    finally:
        env.close()
