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
    ref = gym.make("ToeWalker-v1", render_mode=render_mode)
    env = gym.make("ToeWalker-v1", render_mode=render_mode)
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
    env = gym.make("ToeWalker-v1", render_mode=render_mode)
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
    env = gym.make("ToeWalker-v1")
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


# Issue 27, "Env options": each failed (a TypeError from a dict lookup, a frame of any size,
# a ParameterError from step(), a state accepted, an argument ignored) before its fix.

@pytest.mark.parametrize("env_id", ["ToeWalkerPlanar-v1", "ToeWalker-v1"])
@pytest.mark.parametrize("options", [[1, 2], [], ("slope", 0.01), "slope", 0.01])
def test_reset_options_that_are_not_a_dict_are_named(env_id, options):
    env = gym.make(env_id)
    with pytest.raises(TypeError, match=r"reset\(options=\.\.\.\) must be a dict"):
        env.reset(options=options)
    env.reset(seed=0, options={})  # an empty dict is no options


def test_reset_options_of_the_treadmill_that_are_not_a_dict_are_named():
    pytest.importorskip("pybullet")
    env = gym.make("TreadmillWalker-v1")
    try:
        with pytest.raises(TypeError, match=r"reset\(options=\.\.\.\) must be a dict"):
            env.reset(options=[1, 2])
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, match", [
    ({"height": 10**6}, "height"),
    ({"height": 1e6}, "height"),
    ({"width": 4097}, "width"),
])
def test_frame_size_is_bounded_like_the_treadmill_envs(kwargs, match):
    from toe_env.envs.vocabulary import MAX_FRAME_SIZE

    with pytest.raises(ValueError, match=rf"{match} = .* in \[1, {MAX_FRAME_SIZE}\]"):
        ToeWalkerEnv(model="planar", render_mode="rgb_array", **kwargs)
    env = ToeWalkerEnv(model="planar", render_mode="rgb_array", width=MAX_FRAME_SIZE, height=8)
    assert env.width == MAX_FRAME_SIZE  # the bound itself is a frame size


def test_large_init_noise_ends_episodes_in_falls_not_errors():
    """init_noise=1.0 (the issue: 23 of 300 planar episodes raised ParameterError from
    step(), a heel strike leaving theta outside (-pi/2, pi/2)): every episode ends with a
    named fall."""
    from toe_env.envs.vocabulary import FALL_CODES

    env = gym.make("ToeWalkerPlanar-v1", init_noise=1.0)
    reasons = set()
    for episode in range(60):  # (seeds 3 and 13 are among those that raised)
        env.reset(seed=episode)
        for _ in range(1000):
            _obs, _r, terminated, truncated, info = env.step(env.action_space.sample())
            if terminated or truncated:
                break
        assert terminated, episode
        reasons.add(info["fall_reason"])
    assert reasons <= set(FALL_CODES) and "theta_limit" in reasons


def test_a_heel_strike_past_the_angle_limits_is_a_fall():
    from toe_env.envs.analytic_plant import limit_passed

    assert limit_passed(np.array([0.2, 0.4, 0.0, -1.0, 0.1, 0.0])) is None
    assert limit_passed(np.array([-4.88, 0.2, 0.0, -1.1, 0.0, 0.0])) == "theta_limit"
    assert limit_passed(np.array([0.2, 0.4, 1.6, -1.0, 0.1, 0.0])) == "alpha_limit"


@pytest.mark.parametrize("env_id, state, match", [
    ("ToeWalkerPlanar-v1", [0.1, 50.0, -0.1, 0.0], r"options\['state'\]: phi \(the hip angle\)"),
    ("ToeWalker-v1", [0.1, 50.0, 0.0, -0.1, 0.0, 0.0], r"options\['state'\]: phi"),
    ("ToeWalkerPlanar-v1", [0.1, -3.2, -0.1, 0.0], r"options\['state'\]: phi"),
    ("ToeWalkerPlanar-v1", [0.1, 0.2, -1e4, 0.0], r"options\['state'\]: theta_dot .*rate_bound"),
    ("ToeWalkerPlanar-v1", [0.1, 0.2, 0.0], r"options\['state'\] must have shape \(4,\)"),
    ("ToeWalker-v1", [0.1, 0.2, 2.0, 0.0, 0.0, 0.0], r"options\['state'\]: alpha"),
])
def test_reset_state_outside_the_observed_bounds_is_refused(env_id, state, match):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=match):
        env.reset(options={"state": state})
    obs, info = env.reset(options={"state": [0.1, np.pi, -0.1, 0.0] if len(state) == 4
                                   else [0.1, np.pi, 0.0, -0.1, 0.0, 0.0]})  # the bound
    assert info["initial_state_source"] == "options"


def test_use_arch_on_the_planar_model_is_refused_not_ignored():
    with pytest.raises(ValueError, match="use_arch=True needs model='3d'"):
        ToeWalkerEnv(model="planar", use_arch=True)
    with pytest.raises(ValueError, match="use_arch"):
        gym.make("ToeWalkerPlanar-v1", use_arch=True)
    # Unset: the model's own (an arch in 3D, none planar); the registered ids pass False.
    assert ToeWalkerEnv(model="planar").action_space.shape == (1,)
    assert ToeWalkerEnv(model="3d").action_space.shape == (2,)
    assert ToeWalkerEnv(model="planar", use_arch=False).use_arch is False
