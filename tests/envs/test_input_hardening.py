"""Bad constructor arguments and odd action dtypes get a clear error naming the argument
(or are converted), never an error from deep inside matplotlib or the compiled code."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from toe_env.envs.toe_walker import ToeWalkerEnv


@pytest.mark.parametrize("kwargs, match", [
    ({"width": 0}, "width"),
    ({"width": -320}, "width"),
    ({"height": 0}, "height"),
    ({"height": 200.5}, "height"),
    ({"width": "640"}, "width"),
    ({"use_arch": "no"}, "use_arch"),
    ({"observe_slope": None}, "observe_slope"),
    ({"slope_range": (0.01,)}, "slope_range"),
    ({"slope_range": 0.01}, "slope_range"),
    ({"slope_range": ("low", 0.02)}, "slope_range"),
    ({"init_noise": "some"}, "init_noise"),
    ({"params": {"leg": 1.0}}, "params"),
    ({"params": {"l": -1.0}}, "params"),
    ({"push_prob": "often"}, "push_prob"),
    ({"push_std": None}, "push_std"),
    ({"rate_bound": "fast"}, "rate_bound"),
    ({"fall_penalty": "1"}, "fall_penalty"),
    ({"target_speed": [0.4]}, "target_speed"),
    ({"retracted": 5}, "retracted"),
    ({"init_heights": {"toe": "high", "arch": 0.01}}, "init_heights"),
    ({"init_heights": ["a", "b"]}, "init_heights"),
])
def test_bad_constructor_argument_is_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        ToeWalkerEnv(**kwargs)


def test_render_sizes_are_used():
    env = ToeWalkerEnv(model="planar", render_mode="rgb_array", width=64.0, height=48)
    env.reset(seed=0)
    assert env.render().shape == (48, 64, 3)


def test_a_lone_retracted_name_is_one_pin():
    assert ToeWalkerEnv(retracted="toe").retracted == frozenset({"toe"})


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
@pytest.mark.parametrize("dtype", [np.longdouble, np.float16, np.int8])
def test_real_action_dtypes_are_converted(render_mode, dtype):
    ref = gym.make("ToeWalker-v0", render_mode=render_mode)
    env = gym.make("ToeWalker-v0", render_mode=render_mode)
    ref.reset(seed=0)
    env.reset(seed=0)
    expected = ref.step(np.array([1.0, 0.0], np.float64))
    got = env.step(np.array([1, 0], dtype=dtype))
    np.testing.assert_array_equal(got[0], expected[0])
    assert got[1:] == expected[1:]


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
@pytest.mark.parametrize("action", [
    np.array([0.5, 0.1], dtype=object),
    np.array([0.5 + 1j, 0.1]),
    np.array([True, False]),
    np.array(["0.5", "0.1"]),
    ["0.5", "0.1"],
    [0.5, None],
])
def test_other_action_dtypes_get_the_usual_error(render_mode, action):
    env = gym.make("ToeWalker-v0", render_mode=render_mode)
    env.reset(seed=0)
    state = env.unwrapped.plant.state.copy()
    with pytest.raises(ValueError, match="action must be"):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.plant.state, state)  # nothing moved
    env.step(np.zeros(2, np.float32))  # and the env goes on


@pytest.mark.parametrize("options, match", [
    ({"slope": "steep"}, r"options\['slope'\]"),
    ({"slope": None}, r"options\['slope'\]"),
    ({"state": ["a"] * 6}, r"options\['state'\]"),
    ({"heights": {"toe": "low", "arch": 0.01}}, r"options\['heights'\]"),
])
def test_bad_reset_option_is_named(options, match):
    env = gym.make("ToeWalker-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)
