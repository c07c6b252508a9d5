"""The ``lqr-oracle`` policy: the LQR designed on the episode's true (drawn) walker and
slope; ``lqr`` stays designed on the nominal walker. Equal where nothing is drawn."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401
from agents.policies.lqr import LQRPolicy
from agents.policies.registry import load_policy

ROBUST = "ToeWalkerRobust-v1"


def _designs(env_id: str, seed: int):
    env = gym.make(env_id)
    try:
        env.reset(seed=seed)
        nominal, oracle = load_policy("lqr", env_id), load_policy("lqr-oracle", env_id)
        assert isinstance(nominal, LQRPolicy) and isinstance(oracle, LQRPolicy)
        nominal.reset(env)
        oracle.reset(env)
        return env.get_wrapper_attr("plant"), nominal.controller, oracle.controller
    finally:
        env.close()


def test_the_oracle_is_the_nominal_lqr_on_the_nominal_walker():
    plant, nominal, oracle = _designs("ToeWalkerToeOnly-v1", 0)
    assert plant.true_params == plant.params and plant.true_slope == plant.slope
    np.testing.assert_array_equal(oracle.K, nominal.K)
    np.testing.assert_array_equal(oracle.m_star, nominal.m_star)


def test_the_oracle_is_designed_on_the_drawn_walker():
    plant, nominal, oracle = _designs(ROBUST, 0)
    assert plant.true_params != plant.params
    assert oracle.walker.params == plant.true_params
    assert oracle.walker.slope == plant.true_slope
    assert nominal.walker.params == plant.params and nominal.walker.slope == plant.slope
    assert not np.allclose(oracle.K, nominal.K, rtol=1e-3, atol=0)
    assert not np.allclose(oracle.m_star, nominal.m_star, rtol=0, atol=1e-4)


def test_the_oracle_rebuilds_at_each_reset_from_the_draw():
    env = gym.make(ROBUST)
    try:
        oracle = load_policy("lqr-oracle", ROBUST)
        assert isinstance(oracle, LQRPolicy)
        designs = []
        for seed in (0, 1):
            env.reset(seed=seed)
            oracle.reset(env)
            designs.append(oracle.controller)
            assert oracle.controller.walker.params == env.unwrapped.plant.true_params
        assert not np.allclose(designs[0].K, designs[1].K, rtol=1e-3, atol=0)
        assert oracle.n_nominal_fallback == 0
    finally:
        env.close()
