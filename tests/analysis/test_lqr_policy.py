"""The LQR controller as a policy on the Gymnasium env (agents/policies/lqr.py)."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

# E402: these need gymnasium, so they come after the skip above
import toe_env  # noqa: F401, E402  (registers the envs)
from agents.policies.base import PolicyError  # noqa: E402
from agents.policies.lqr import LQRPolicy  # noqa: E402
from toe_env.analytic.analysis import ControllerSetup, setup_gait  # noqa: E402
from toe_env.analytic.control import perturbation  # noqa: E402


def _episode(env, policy, state, heights, n=100):
    obs, info = env.reset(seed=0, options={"state": state.tolist(), "heights": heights})
    policy.reset(env)
    for i in range(n):
        obs, r, term, trunc, info = env.step(policy.act(obs, info))
        if term:
            return i
        if trunc:
            return i + 1
    return n


def test_lqr_policy_walks_the_env():
    walker, g, h = setup_gait(ControllerSetup())
    # the absolute action and observation, no pushes or noise: the setting this controller
    # experiment was made for (the registered 3D ids now default to the gait-family task)
    env = gym.make("ToeWalker-v1", params={"k": 0.1}, slope_range=(0.009, 0.009),
                   observation="absolute", action_mode="absolute", push_prob=0.0,
                   init_noise=0.0, decision="strike")
    y0 = g.state + perturbation(walker, 1e-6, np.random.default_rng(0))
    heights = {"toe": h.toe, "arch": h.arch}
    pol = LQRPolicy()
    steps = _episode(env, pol, y0, heights)
    assert steps == 100
    assert pol.as_dict()["controller"]["closed_loop_max"] < 1


def test_lqr_policy_clear_error_without_gait():
    # k = 0.5 m without a toe: no gait family and no gait by continuation (the paper
    # walker's 3D gaits need the toe; docs/analysis.md)
    env = gym.make("ToeWalker-v1", init_heights={"toe": None, "arch": None},
                   observation="absolute", action_mode="absolute", initial_state="paper")
    env.reset(seed=0)
    with pytest.raises(PolicyError, match="no controller"):
        LQRPolicy().reset(env)
    with pytest.raises(PolicyError):
        LQRPolicy(toe=float("nan"))
