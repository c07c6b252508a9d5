"""The ``lqr-predictor`` policy: the LQR on the decision state predicted over the sensors'
delay from the delayed observation, the controller's linearised map and the heights it
commanded since; the plain LQR where there is no delay."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401
from agents.policies.base import PolicyError
from agents.policies.lqr import LQRPolicy
from agents.policies.registry import load_policy

ROBUST = "ToeWalkerRobust-v1"
#: ToeWalkerRobust-v1 with its errors other than the delay switched off
NO_ERRORS = {"params_error": None, "slope_error": 0.0, "servo_rate": None, "servo_error": 0.0,
             "sensor_noise": 0.0}


def _policies(*names):
    pols = [load_policy(n, ROBUST) for n in names]
    assert all(isinstance(p, LQRPolicy) for p in pols)
    return pols


def test_without_a_delay_the_predictor_is_the_plain_lqr():
    # the id's errors (noise, servo, walker) on, the delay off
    env = gym.make(ROBUST, sensor_delay=0)
    try:
        plain, pred = _policies("lqr", "lqr-predictor")
        obs, info = env.reset(seed=3)
        plain.reset(env)
        pred.reset(env)
        assert pred.delay == 0
        for _ in range(15):
            a = plain.act(obs, info)
            np.testing.assert_array_equal(pred.act(obs, info), a)
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
    finally:
        env.close()


@pytest.mark.parametrize("delay", [1, 2])
def test_the_predictor_acts_on_the_state_predicted_by_hand(delay):
    env = gym.make(ROBUST, sensor_delay=delay, **NO_ERRORS)
    try:
        pred, plain = _policies("lqr-predictor", "lqr")
        obs, info = env.reset(seed=0)
        pred.reset(env)
        plain.reset(env)
        assert pred.delay == delay
        ctrl = pred.controller
        interface = env.unwrapped.interface
        lo, hi = interface.height_ranges()[0]
        commands = []  # the toe [m] each action commanded, as the env reads it
        n_differ = 0
        for k in range(6):
            state, stance, _ = interface.decode(obs)
            m, u = state.copy(), stance.toe
            for a in commands[len(commands) - min(k, delay):]:  # by hand, A, B_u, B_a
                m = (ctrl.m_star + ctrl.A @ (m - ctrl.m_star) + ctrl.B_u @ [u - ctrl.u_star[0]]
                     + ctrl.B_a @ [a - ctrl.u_star[0]])
                u = a
            toe = ctrl.u_star[0] - ctrl.K @ np.concatenate([m - ctrl.m_star,
                                                             [u - ctrl.u_star[0]]])
            toe = float(np.clip(np.clip(toe[0], *ctrl.range[0]), lo, hi))
            expected = interface.action_for_heights(toe)
            action = pred.act(obs, info)
            np.testing.assert_allclose(action, expected, rtol=0, atol=1e-6)
            n_differ += k > 0 and not np.allclose(plain.act(obs, info), action, rtol=0, atol=1e-4)
            commands.append(float(interface.heights_from_action(action).toe))
            obs, _, term, trunc, info = env.step(action)
            assert not (term or trunc)
        # from the second decision on it acts on a prediction, not on the observation
        assert n_differ == 5
    finally:
        env.close()


def test_the_predictor_is_refused_a_predict_that_is_not_a_bool():
    with pytest.raises(PolicyError, match="predict must be True or False, got 'yes'"):
        LQRPolicy(predict="yes")
