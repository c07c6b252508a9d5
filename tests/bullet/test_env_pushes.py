"""The treadmill env's sideways hip pushes (``lateral_push_std``, TreadmillWalker-v1's
disturbance): they act on the hip before the observation, come from the seed, and an
env without them is the walk it was."""

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401  (registers the ids)
from toe_env.envs.treadmill_interface import OBS_NAMES

pytestmark = pytest.mark.bullet


def _flush(env):
    return env.unwrapped.interface.action_for_heights(0.0, 0.0)


def _hip_vy(env, obs) -> float:
    return float(obs[env.unwrapped.observation_structure["vy"]][0])


def test_the_registered_task_has_the_pushes_and_the_class_default_none():
    env = gym.make("toe_env:TreadmillWalker-v1")
    assert env.unwrapped.lateral_push_std == pytest.approx(0.03)
    env.close()
    from toe_env.envs.treadmill_walker import TreadmillWalkerEnv
    plain = TreadmillWalkerEnv()
    assert plain.lateral_push_std == 0.0
    _, info = plain.reset(seed=3)
    assert info["lateral_push"] == 0.0
    plain.close()


def test_push_after_the_launch_moves_the_hip_sideways_by_the_push():
    """Same seed with and without pushes: every other draw comes first, so the launches
    agree and the hip's sideways velocity differs by exactly the push the info names."""
    pushed = gym.make("toe_env:TreadmillWalker-v1")
    calm = gym.make("toe_env:TreadmillWalker-v1", lateral_push_std=0.0)
    for seed in (1_000_000, 1_000_001, 7):
        o1, i1 = pushed.reset(seed=seed)
        o0, i0 = calm.reset(seed=seed)
        assert i1["lateral_push"] != 0.0 and i0["lateral_push"] == 0.0
        assert _hip_vy(pushed, o1) - _hip_vy(calm, o0) == pytest.approx(i1["lateral_push"],
                                                                          abs=1e-6)
        # the rest of the state is the same launch: a push changes no angle or rate
        st = pushed.unwrapped.observation_structure
        for name in OBS_NAMES:
            if name != "vy":
                np.testing.assert_allclose(o1[st[name]], o0[st[name]], atol=1e-7,
                                           err_msg=name)
    pushed.close()
    calm.close()


def test_pushes_come_from_the_seed_and_change_the_walk():
    env = gym.make("toe_env:TreadmillWalker-v1")

    def walk(seed, n=6):
        obs, info = env.reset(seed=seed)
        pushes, observations = [info["lateral_push"]], [obs]
        for _ in range(n):
            obs, _, term, trunc, info = env.step(_flush(env))
            pushes.append(info["lateral_push"])
            observations.append(obs)
            if term or trunc:
                break
        return np.array(pushes), np.array(observations)

    p1, o1 = walk(1_000_000)
    p2, o2 = walk(1_000_000)
    p3, _ = walk(1_000_001)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(o1, o2)
    assert not np.array_equal(p1[:3], p3[:3])
    # N(0, 0.03^2) m/s: every push of a few steps is a few hundredths of a m/s, none zero
    assert np.all(p1 != 0.0) and np.all(np.abs(p1) < 0.2)
    env.close()
    calm = gym.make("toe_env:TreadmillWalker-v1", lateral_push_std=0.0)
    obs, _ = calm.reset(seed=1_000_000)
    obs, *_ = calm.step(_flush(calm))
    assert not np.allclose(obs, o1[1])  # the pushes changed the first step
    calm.close()
