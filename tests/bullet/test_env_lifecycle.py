"""TreadmillWalker-v0's lifecycle: the same errors as the analytic env before a reset and
after a fall, clear errors after close(), and copies (pickle, deepcopy) that never drop
an episode silently."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from toe_env.envs.treadmill_walker import TreadmillWalkerEnv

ACTION = np.array([-0.5, -1.0], dtype=np.float32)


def test_step_before_reset_asks_for_reset():
    env = TreadmillWalkerEnv()
    try:
        with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
            env.step(ACTION)
        env.reset(seed=0)
        env.step(ACTION)  # fine once reset
    finally:
        env.close()


def test_step_after_a_fall_asks_for_reset_then_reset_walks_again():
    # No heel strike can come within 0.05 s (strikes count from 0.08 s): a fall at once.
    env = TreadmillWalkerEnv(max_step_time=0.05)
    try:
        env.reset(seed=0)
        _, _, terminated, truncated, info = env.step(ACTION)
        assert terminated and not truncated and info["fall_reason"] is not None
        with pytest.raises(RuntimeError,
                           match=r"the walker has fallen \(terminated=True\): call reset\(\)"):
            env.step(ACTION)
        env.reset(seed=0)
        assert env.step(ACTION)[2]  # a new episode, which falls again
    finally:
        env.close()


def test_after_close_every_call_says_the_env_is_closed():
    env = TreadmillWalkerEnv(render_mode="rgb_array", width=32, height=24)
    env.reset(seed=0)
    assert env.render().shape == (24, 32, 3)
    env.close()
    for call in (lambda: env.render(), lambda: env.step(ACTION), lambda: env.reset(seed=0)):
        with pytest.raises(RuntimeError, match="the env is closed"):
            call()
    env.close()  # twice is fine


def test_render_before_reset_shows_the_launch_world():
    env = TreadmillWalkerEnv(render_mode="rgb_array", width=32, height=24)
    try:
        frame = env.render()
        assert frame.shape == (24, 32, 3) and frame.dtype == np.uint8
    finally:
        env.close()


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_made_mid_episode_refuses_to_step_until_reset(how):
    env = TreadmillWalkerEnv(slope_deg=5.0, reward="speed", target_speed=0.3)
    try:
        env.reset(seed=0)
        env.step(ACTION)
        clone = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
        try:
            assert clone.walk.sim.client_id != env.walk.sim.client_id  # its own client
            with pytest.raises(RuntimeError, match=r"copy .* mid-episode.*call reset\(\)"):
                clone.step(ACTION)
            # the copy has the original's arguments and walks like a fresh env
            assert (clone.slope_deg, clone.reward_mode, clone.target_speed) == (5.0, "speed", 0.3)
            obs, _ = clone.reset(seed=0)
            fresh = TreadmillWalkerEnv(slope_deg=5.0, reward="speed", target_speed=0.3)
            try:
                np.testing.assert_array_equal(obs, fresh.reset(seed=0)[0])
                np.testing.assert_array_equal(clone.step(ACTION)[0], fresh.step(ACTION)[0])
            finally:
                fresh.close()
        finally:
            clone.close()
        env.step(ACTION)  # the original's episode goes on
    finally:
        env.close()


def test_a_copy_made_before_reset_or_after_close_is_a_fresh_env():
    env = TreadmillWalkerEnv(slope_deg=4.0)
    clone = copy.deepcopy(env)
    env.close()
    clone_of_closed = pickle.loads(pickle.dumps(env))
    for c in (clone, clone_of_closed):
        try:
            with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
                c.step(ACTION)
            c.reset(seed=0)
            c.step(ACTION)
            assert c.slope_deg == 4.0
        finally:
            c.close()


def test_the_wrapped_env_pickles_through_its_constructor_arguments():
    env = gym.make("TreadmillWalker-v0", slope_deg=6.0, walker_params={"thigh_length": 0.13})
    try:
        state = env.unwrapped.__getstate__()
        assert state["_ezpickle_kwargs"]["slope_deg"] == 6.0
        assert state["_ezpickle_kwargs"]["walker_params"] == {"thigh_length": 0.13}
        clone = pickle.loads(pickle.dumps(env))
        try:
            assert clone.unwrapped.slope_deg == 6.0
        finally:
            clone.close()
    finally:
        env.close()
