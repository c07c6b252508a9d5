"""TreadmillWalker-v1: every constructor argument, reset option and action is checked,
with an error that names it, before anything reaches PyBullet or the observation."""

import math

import numpy as np
import pytest

from toe_env.envs.treadmill_walker import TreadmillWalkerEnv

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize("kwargs, name", [
    ({"render_mode": "rgb_array", "width": -1}, "width"),
    ({"render_mode": "rgb_array", "height": -5}, "height"),
    ({"render_mode": "rgb_array", "width": 0}, "width"),
    ({"render_mode": "rgb_array", "height": 0}, "height"),
    ({"width": 10**6}, "width"),
    ({"width": 32.5}, "width"),
    ({"height": True}, "height"),
    ({"reward": "speed", "target_speed": NAN}, "target_speed"),
    ({"reward": "speed", "speed_weight": INF}, "speed_weight"),
    ({"fall_penalty": NAN}, "fall_penalty"),
    ({"max_step_time": 0}, "max_step_time"),
    ({"max_step_time": -1}, "max_step_time"),
    ({"max_step_time": NAN}, "max_step_time"),
    ({"max_step_time": "1.5"}, "max_step_time"),
    ({"slope_deg": NAN}, "slope_deg"),
    ({"slope_deg": 30.0}, "slope_deg"),
    ({"slope_range_deg": 10}, "slope_range_deg"),  # 5.5 +- 10 leaves [-5, 15] deg
    ({"slope_range_deg": -1}, "slope_range_deg"),
    ({"belt_speed_range": 10}, "belt_speed_range"),  # 0.2 +- 10 m/s leaves [-5, 5]
    ({"belt_speed": 4.9, "belt_speed_range": 0.2}, "belt_speed_range"),
    ({"belt_speed": NAN}, "belt_speed"),
    ({"belt_speed": 50.0}, "belt_speed"),
    ({"mass_range": 1.0}, "mass_range"),  # could scale the hip's mass to 0
    ({"mass_range": NAN}, "mass_range"),
    ({"friction_range": 2.0}, "friction_range"),
    ({"launch_noise": -0.1}, "launch_noise"),
    ({"lateral_push_std": -0.01}, "lateral_push_std"),
    ({"lateral_push_std": 2.0}, "lateral_push_std"),
    ({"lateral_push_std": NAN}, "lateral_push_std"),
    ({"launch_pins": (0.01,)}, "launch_pins"),
    ({"launch_pins": (0.01, 0.0, 0.0)}, "launch_pins"),
    ({"launch_pins": (0.5, 0.0)}, r"launch_pins\[0\]"),
    ({"launch_pins": (0.0, -0.01)}, r"launch_pins\[1\]"),
    ({"launch_pins": (NAN, 0.0)}, r"launch_pins\[0\]"),
    ({"launch_pins": "ab"}, "launch_pins"),
    ({"walker_params": {"thigh_length": 5.0}}, "walker_params.*thigh_length"),
    ({"walker_params": {"no_such_field": 1.0}}, "walker_params.*no_such_field"),
    ({"sim_params": {"time_step": NAN}}, "sim_params.*time_step"),
    ({"treadmill_params": {"width": 0.0}}, "treadmill_params.*width"),
    ({"launch": {"roll": 3.0}}, "launch.*roll"),
    ({"launch": {"rolll": 0.0}}, "launch.*rolll"),
    # noise that can push the launch outside LaunchState's ranges (pitch_rate <= 10 rad/s)
    ({"launch": {"pitch_rate": 9.0}, "launch_noise": 0.5}, "launch_noise.*pitch_rate"),
    ({"launch": {"roll": 0.49}, "launch_noise": 0.5}, "launch_noise.*roll"),
])
def test_bad_argument_is_refused_at_construction_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name):
        TreadmillWalkerEnv(**kwargs)


@pytest.mark.parametrize("kwargs, name", [
    ({"walker_params": "abc"}, "walker_params"),
    ({"treadmill_params": 3}, "treadmill_params"),
    ({"sim_params": ["x"]}, "sim_params"),
    ({"launch": "tuned"}, "launch"),
])
def test_argument_of_the_wrong_type_is_a_type_error_naming_it(kwargs, name):
    with pytest.raises(TypeError, match=name):
        TreadmillWalkerEnv(**kwargs)


def test_limits_themselves_are_accepted():
    env = TreadmillWalkerEnv(slope_deg=5.0, slope_range_deg=10.0, belt_speed=4.0,
                             belt_speed_range=1.0, mass_range=0.9, friction_range=1.0,
                             launch_noise=1.0, launch_pins=None, max_step_time=60.0,
                             width=1, height=4096, walker_params={"thigh_length": 0.13})
    try:
        assert env.slope_deg == 5.0 and env.max_step_time == 60.0 and env.launch_pins is None
    finally:
        env.close()


@pytest.mark.parametrize("options, name", [
    ({"pins": (0.01,)}, "pins"),
    ({"pins": (0.01, 0.0, 0.0)}, "pins"),
    ({"pins": (0.5, 0.0)}, r"options\['pins'\]\[0\]"),
    ({"pins": (0.0, -1.0)}, r"options\['pins'\]\[1\]"),
    ({"pins": (0.0, NAN)}, r"options\['pins'\]\[1\]"),
    ({"slope": 0.35}, "slope"),  # 20 deg: outside [-5, 15] deg
    ({"slope": NAN}, "slope"),
    ({"slope_deg": 3.0}, "slope_deg"),  # the reset option is 'slope' [rad]
    ({"belt_speed": INF}, "belt_speed"),
    ({"belt_speed": 9.0}, "belt_speed"),
    ({"launch": {"roll": 3.0}}, "launch.*roll"),
    ({"launch": {"rolll": 0.0}}, "launch.*rolll"),
])
def test_bad_reset_option_is_refused_naming_it(options, name):
    env = TreadmillWalkerEnv()
    try:
        with pytest.raises(ValueError, match=name):
            env.reset(seed=0, options=options)
    finally:
        env.close()


def test_reset_options_within_limits_are_used():
    env = TreadmillWalkerEnv()
    try:
        with pytest.raises(TypeError, match=r"reset\(options=\.\.\.\) must be a dict"):
            env.reset(seed=0, options="slope_deg")
        with pytest.raises(TypeError, match="launch"):
            env.reset(seed=0, options={"launch": 1.0})
        _, info = env.reset(seed=0, options={"pins": None, "slope": math.radians(3.0),
                                             "belt_speed": 0.1})
        assert env.slope == pytest.approx(math.radians(3.0))
        assert info["belt_speed"] == pytest.approx(0.1)
        assert info["toe_height"] == pytest.approx(env.height_ranges()[0][1], abs=1e-6)
    finally:
        env.close()


@pytest.fixture(scope="module")
def env():
    e = TreadmillWalkerEnv()
    yield e
    e.close()


@pytest.mark.parametrize("action", [
    np.array([0.5, -1.0], dtype=np.complex128),
    np.array([0.5, -1.0], dtype=object),
    np.array(["0.5", "-1"]),
    np.array([True, False]),
], ids=["complex", "object", "str", "bool"])
def test_action_of_a_non_real_dtype_is_a_value_error(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite real numbers"):
        env.step(action)


def test_longdouble_and_int_actions_step_like_float64(env):
    a = np.array([-0.5, -1.0])
    env.reset(seed=0)
    want = env.step(a)[0]
    for action in (a.astype(np.longdouble), a.astype(np.float32), [-0.5, -1], (-0.5, -1.0)):
        env.reset(seed=0)
        got = env.step(action)[0]
        np.testing.assert_array_equal(got, want)
    env.reset(seed=0)
    env.step(np.array([0, -1], dtype=np.int64))  # integers are real numbers too
