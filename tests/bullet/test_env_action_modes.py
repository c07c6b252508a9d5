"""The treadmill env's two action forms: absolute (the class default) over the whole
travel, relative to the tuned pins (TreadmillWalker-v1's)."""

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401  (registers the ids)
from toe_env.envs.treadmill_config import NOMINAL_PINS
from toe_env.envs.treadmill_walker import TreadmillWalkerEnv

pytestmark = pytest.mark.bullet

TRAVEL = np.array([0.02, 0.02])


@pytest.fixture(scope="module")
def envs():
    made = {"absolute": TreadmillWalkerEnv(), "relative": TreadmillWalkerEnv(action_mode="relative"),
            "narrow": TreadmillWalkerEnv(action_mode="relative", relative_range=0.004)}
    yield made
    for e in made.values():
        e.close()


def test_the_id_acts_relative_to_the_tuned_pins():
    env = gym.make("toe_env:TreadmillWalker-v1")
    assert env.unwrapped.interface.action_mode == "relative"
    np.testing.assert_allclose(env.unwrapped.interface.heights_from_action(np.zeros(2)),
                               NOMINAL_PINS)
    env.close()


def test_maps_of_each_form(envs):
    f = {k: e.interface.heights_from_action for k, e in envs.items()}
    np.testing.assert_allclose(f["absolute"](np.zeros(2)), TRAVEL / 2)  # mid-travel
    np.testing.assert_allclose(f["relative"](np.zeros(2)), NOMINAL_PINS)
    for k in ("absolute", "relative"):  # -1 flush and +1 retracted in both
        np.testing.assert_allclose(f[k](-np.ones(2)), 0.0)
        np.testing.assert_allclose(f[k](np.ones(2)), TRAVEL)
        np.testing.assert_allclose(f[k](np.full(2, 5.0)), TRAVEL)  # clipped to [-1, 1]
    np.testing.assert_allclose(f["relative"](np.array([0.5, 0.5])),
                               np.array(NOMINAL_PINS) + 0.01)
    np.testing.assert_allclose(f["narrow"](np.ones(2)), np.array(NOMINAL_PINS) + 0.004)


@pytest.mark.parametrize("mode", ["absolute", "relative", "narrow"])
def test_action_for_heights_inverts_the_map(envs, mode):
    it = envs[mode].interface
    for toe, arch in [(0.0, 0.0), (0.0008, 0.0), (0.0016, 0.0006), (0.004, 0.0)]:
        np.testing.assert_allclose(it.heights_from_action(it.action_for_heights(toe, arch)),
                                   [toe, arch], atol=1e-8)
    if mode != "narrow":  # retracted (None) is reachable in both full-travel forms
        np.testing.assert_allclose(it.heights_from_action(it.action_for_heights(None, None)),
                                   TRAVEL, atol=1e-8)
    else:  # beyond a narrow relative range: its nearest end
        np.testing.assert_array_equal(it.action_for_heights(0.02, 0.02), [1.0, 1.0])


@pytest.mark.parametrize("kwargs, name", [
    ({"action_mode": "relatve"}, "action_mode"),
    ({"action_mode": None}, "action_mode"),
    ({"relative_range": 0.0}, "relative_range"),
    ({"relative_range": -0.01}, "relative_range"),
    ({"relative_range": float("nan")}, "relative_range"),
])
def test_bad_action_form_is_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        TreadmillWalkerEnv(**kwargs)
