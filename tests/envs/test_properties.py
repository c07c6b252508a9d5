"""Property tests: whatever the actions, slopes, parameters and pushes, observations stay
finite and inside the observation space, and every step ends as a step, a fall or a
truncation, never an exception."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import toe_env  # noqa: F401  (registers the ids)
from toe_env.envs.vocabulary import WALKING

SETTINGS = settings(max_examples=30, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

params_3d = st.fixed_dictionaries({
    "l": st.floats(0.3, 3.0),
    "k": st.floats(0.0, 1.0),
    "l_fx": st.floats(0.05, 0.5),
    "w": st.floats(0.02, 0.3),
    "m_h": st.floats(0.1, 50.0),
    "g": st.floats(1.0, 30.0),
})
params_planar = st.fixed_dictionaries({
    "l": st.floats(0.3, 3.0),
    "l_fx": st.floats(0.05, 0.5),
    "g": st.floats(1.0, 30.0),
})


def check_episode(env, seed, actions, slope):
    obs, _ = env.reset(seed=seed, options={"slope": slope})
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    for a in actions:
        obs, r, term, trunc, info = env.step(np.asarray(a, dtype=np.float32))
        assert obs.dtype == np.float32
        assert np.all(np.isfinite(obs)), obs
        assert env.observation_space.contains(obs), obs
        assert np.isfinite(r)
        assert isinstance(term, bool) and isinstance(trunc, bool)
        assert (info["fall_reason"] != WALKING) == term
        for key in ("step_time", "step_length", "speed", "energy_lost"):
            assert np.isfinite(info[key])
        if term or trunc:
            return


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1),
       use_arch=st.booleans(),
       params=params_3d,
       slope=st.floats(-0.1, 0.2),
       push_prob=st.floats(0.0, 1.0),
       push_std=st.floats(0.0, 1.0),
       noise=st.floats(0.0, 0.3),
       actions=st.lists(st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2),
                        min_size=1, max_size=8))
def test_3d_episodes_never_raise(seed, use_arch, params, slope, push_prob, push_std, noise,
                                 actions):
    # (random walkers have no known gait: the absolute observation)
    env = gym.make("ToeWalker-v1" if use_arch else "ToeWalkerToeOnly-v1", params=params,
                   observation="absolute",
                   push_prob=push_prob, push_std=push_std, init_noise=noise,
                   initial_state="paper")
    n = env.action_space.shape[0]
    check_episode(env, seed, [a[:n] for a in actions], slope)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1),
       params=params_planar,
       slope=st.floats(0.0, 0.05),
       push_prob=st.floats(0.0, 1.0),
       push_std=st.floats(0.0, 0.5),
       initial_state=st.sampled_from(["paper", "gait"]),
       reward=st.sampled_from(["steps", "gait_tracking", "speed"]),
       actions=st.lists(st.floats(-1.5, 1.5), min_size=1, max_size=12))
def test_planar_episodes_never_raise(seed, params, slope, push_prob, push_std, initial_state,
                                     reward, actions):
    env = gym.make("ToeWalkerPlanar-v1", params=params, push_prob=push_prob,
                   push_std=push_std, initial_state=initial_state, reward=reward)
    check_episode(env, seed, [[a] for a in actions], slope)
