"""TreadmillWalker-v1's lifecycle: the same errors as the analytic env before a reset and
after a fall, clear errors after close(), and copies (pickle, deepcopy) that go on with
the original's episode."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from toe_env.envs.treadmill_walker import TreadmillWalkerEnv
from toe_env.envs.vocabulary import FALL_CODES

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
        assert terminated and not truncated and info["fall_reason"] in FALL_CODES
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


def _copy(env, how):
    return pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_made_mid_episode_steps_on_exactly_as_the_original(how):
    """The copy replays the episode in its own client and is then at the original's state:
    the same observations, rewards, infos and ending, step by step, with actions that
    change the pins (and a launch drawn from the seed)."""
    actions = [np.array([-1.0, -0.94]), np.array([-1.0, -1.0]), np.array([-0.6, -1.0]),
               np.array([-0.6, -1.0]), np.array([-1.0, -1.0])] * 3
    env = gym.make("TreadmillWalker-v1", launch_noise=0.05, slope_deg=5.0, reward="speed")
    try:
        env.reset(seed=1_000_003)
        for a in actions[:4]:
            assert not env.step(a.astype(np.float32))[2]
        clone = _copy(env, how)
        try:
            u, c = env.unwrapped, clone.unwrapped
            assert c.plant.walk.sim.client_id != u.plant.walk.sim.client_id  # its own client
            assert (c.slope_deg, c.reward_mode) == (5.0, "speed")
            for a in actions[4:]:
                a = a.astype(np.float32)
                o1, r1, t1, tr1, i1 = env.step(a)
                o2, r2, t2, tr2, i2 = clone.step(a)
                np.testing.assert_array_equal(o1, o2)
                assert (r1, t1, tr1) == (r2, t2, tr2)
                assert i1 == i2
                if t1:
                    break
            assert np.array_equal(u.np_random.random(3), c.np_random.random(3))
        finally:
            clone.close()
    finally:
        env.close()


def test_a_copy_made_after_a_fall_has_fallen_too():
    env = TreadmillWalkerEnv(max_step_time=0.05)  # no strike within 0.05 s: a fall at once
    try:
        env.reset(seed=0)
        assert env.step(ACTION)[2]
        clone = copy.deepcopy(env)
        try:
            with pytest.raises(RuntimeError, match="fallen"):
                clone.step(ACTION)
        finally:
            clone.close()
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
    env = gym.make("TreadmillWalker-v1", slope_deg=6.0, walker_params={"thigh_length": 0.13})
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
