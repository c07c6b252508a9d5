"""Mid-stance on the 3D gait: the decision point of ``decision="mid_stance"`` (theta
falling through the env's ``mid_stance_theta``, the gait's theta halfway through its step
time), the mid-to-mid map's fixed point there, and the LQR deciding at it."""

import math

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401  (registers the ids)
from agents.policies.registry import load_policy
from toe_env.analytic import AnalyticWalker
from toe_env.analytic.control import ControlError, MidStanceLQR, mid_stance_map, mid_stance_theta

ENV = "ToeWalker-v1"
SLOPE = math.radians(1.5)


@pytest.fixture(scope="module")
def gait():
    """(walker, post-strike gait state, nominal heights) of ToeWalker-v1 at 1.5 degrees."""
    env = gym.make(ENV, decision="mid_stance").unwrapped
    state = env.periodic_gait(SLOPE)
    assert state is not None
    return AnalyticWalker(env.params, SLOPE), state, env.nominal_heights


def test_the_3d_gait_has_no_mid_stance_at_theta_zero_but_one_halfway(gait):
    """The registered gait's stance starts with the hip ahead of the foot (theta < 0), so
    theta never falls through 0; halfway through the step it is at mid_stance_theta."""
    walker, x, h = gait
    assert x[0] < 0.0
    assert walker.step(x, h).mid_state is None  # theta_mid = 0: no mid-stance
    full = walker.step(x, h)
    theta_mid = mid_stance_theta(walker, x, h)
    assert theta_mid < x[0]  # theta keeps falling through the stance
    res = walker.step(x, h, theta_mid=theta_mid)
    assert res.mid_state is not None and res.mid_state[0] == pytest.approx(theta_mid, abs=1e-12)
    # located where theta crosses it: halfway through the step (the crossing is unique)
    assert res.mid_time == pytest.approx(0.5 * full.duration, abs=1e-8)
    np.testing.assert_allclose(walker.state_at(x, h, res.mid_time), res.mid_state, atol=1e-8)


def test_mid_stance_reference_is_not_the_post_strike_state_and_is_a_fixed_point(gait):
    """The env's mid-stance reference is the gait's state at mid-stance (not the
    post-strike state the old event silently fell back to) and a fixed point of the
    mid-to-mid map to 1e-9."""
    walker, x, h = gait
    env = gym.make(ENV, decision="mid_stance", push_prob=0.0)
    obs, info = env.reset(seed=0, options={"slope": SLOPE, "state": x})
    u = env.unwrapped
    theta_mid = u.mid_stance_theta
    assert theta_mid == pytest.approx(mid_stance_theta(walker, x, h), abs=1e-6)
    ref = u.reference_state
    assert info["at_mid_stance"]
    assert ref[0] == pytest.approx(theta_mid, abs=1e-12)
    assert np.max(np.abs(ref - x)) > 0.01  # not the post-strike state
    np.testing.assert_allclose(obs[:-1], 0.0, atol=1e-4)  # started on the gait: no deviation
    res = walker.step(x, h, theta_mid=theta_mid)
    nxt, _, _, fell = mid_stance_map(walker, ref, h, h, res.resume_at_mid(), theta_mid)
    assert not fell
    assert np.max(np.abs(nxt - ref)) < 1e-9


def test_mid_stance_lqr_refuses_a_gait_without_mid_stance(gait):
    """No silent fallback: the LQR at theta_mid = 0 on a gait that never gets there is a
    clear error naming theta_mid; at the gait's own mid-stance it is built and stable."""
    walker, x, h = gait
    with pytest.raises(ControlError, match="theta_mid"):
        MidStanceLQR(walker, x, h, ("toe",), theta_mid=0.0)
    ctrl = MidStanceLQR(walker, x, h, ("toe",), theta_mid=mid_stance_theta(walker, x, h))
    assert np.max(np.abs(ctrl.closed_loop_multipliers())) < 1.0
    assert np.max(np.abs(ctrl.open_loop_multipliers())) > 1.0  # the gait itself is unstable


def _mean_steps(spec: str, seeds, limit: int, **env_kwargs) -> float:
    pol = load_policy(spec, ENV)
    env = gym.make(ENV, push_prob=0.0, max_episode_steps=limit, **env_kwargs)
    steps = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)  # 1e-3 rad, rad/s off the gait (init_noise)
        pol.reset(env)
        n, done = 0, False
        while not done:
            obs, r, term, trunc, info = env.step(pol.act(obs, info))
            n += int(float(r) > 0)
            done = term or trunc
        steps.append(n)
    return float(np.mean(steps))


def test_mid_stance_lqr_walks_far_longer_than_the_paper_toe():
    """From 1e-3 off the gait (no pushes), the LQR deciding at mid-stance walks more than
    ten times as far as the paper's fixed toe (measured: about 10 steps for the paper toe,
    the 200-step limit for the LQR on these seeds)."""
    seeds = range(6)
    paper = _mean_steps("paper", seeds, 200, decision="mid_stance")
    mid = _mean_steps("lqr", seeds, 200, decision="mid_stance")
    assert paper < 20
    assert mid > 10 * paper


def test_the_lqr_policy_picks_its_controller_from_the_decision_point():
    """One ``lqr`` policy: the mid-stance LQR on an env deciding at mid-stance (about
    the plant's ``mid_stance_theta``), the step-to-step LQR on one deciding at the
    strike; the policy says nothing of how the env is built."""
    from toe_env.analytic.control import StepToStepLQR

    pol = load_policy("lqr", ENV)
    assert not hasattr(pol, "env_kwargs")
    mid = gym.make(ENV, decision="mid_stance")
    mid.reset(seed=0)
    pol.reset(mid)
    assert isinstance(pol.controller, MidStanceLQR)
    assert pol.controller.theta_mid == mid.unwrapped.plant.mid_stance_theta
    strike = gym.make(ENV, decision="strike")
    strike.reset(seed=0)
    pol.reset(strike)
    assert isinstance(pol.controller, StepToStepLQR)
