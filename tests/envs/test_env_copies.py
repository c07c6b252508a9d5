"""Copies that go on (toe_env/envs/base.py, "Copies go on"): ``copy.deepcopy`` and
``pickle`` of the analytic env mid-episode give an env at the original's state that steps
on exactly as the original does, on each registered analytic id (pushes and slope courses
drawn from the env's generator included); the treadmill env's twin is in
tests/bullet/test_env_lifecycle.py."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from toe_env import ANALYTIC_ENV_IDS


def _copy(env, how):
    return pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
@pytest.mark.parametrize("env_id", ANALYTIC_ENV_IDS)
def test_a_copy_made_mid_episode_steps_on_exactly_as_the_original(env_id, how):
    env = gym.make(env_id, push_prob=0.5, push_std=0.002)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(12,) + env.action_space.shape).astype(np.float32)
    try:
        env.reset(seed=7)
        for a in actions[:4]:
            if env.step(a)[2]:
                pytest.skip("the walker fell before the copy")
        clone = _copy(env, how)
        try:
            assert clone.unwrapped is not env.unwrapped
            for a in actions[4:]:
                o1, r1, t1, tr1, i1 = env.step(a)
                o2, r2, t2, tr2, i2 = clone.step(a)
                np.testing.assert_array_equal(o1, o2)
                assert (r1, t1, tr1) == (r2, t2, tr2)
                assert set(i1) == set(i2)
                if t1:
                    break
            np.testing.assert_array_equal(env.unwrapped.plant.state, clone.unwrapped.plant.state)
            assert env.unwrapped.np_random.random() == clone.unwrapped.np_random.random()
        finally:
            clone.close()
    finally:
        env.close()


def test_a_copy_keeps_the_settings_a_curriculum_changed():
    env = gym.make(ANALYTIC_ENV_IDS[0])
    try:
        env.unwrapped.push_std = 0.004
        env.reset(seed=3)
        env.step(np.zeros(env.action_space.shape, np.float32))
        clone = copy.deepcopy(env)
        try:
            assert clone.unwrapped.push_std == 0.004
        finally:
            clone.close()
    finally:
        env.close()


def test_a_copy_before_reset_is_a_fresh_env():
    env = gym.make(ANALYTIC_ENV_IDS[0]).unwrapped
    clone = copy.deepcopy(env)
    try:
        with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
            clone.step(np.zeros(env.action_space.shape, np.float32))
    finally:
        clone.close()
        env.close()
