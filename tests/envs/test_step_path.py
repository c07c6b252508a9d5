"""The env's one step path (``AnalyticWalker.step`` and plain Python around it): bad
actions and non-finite physics, with and without recording for ``render()``."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from toe_env.analytic import AnalyticWalkerParams, FootHeights
from toe_env.analytic.simulator import contact_offsets


def test_non_finite_end_state_never_reaches_the_observation():
    """A step whose end state is NaN (here: a NaN model parameter) is a fall; the
    observation shows the state the step began in, with and without recording."""
    for render_mode in (None, "rgb_array"):
        env = gym.make("ToeWalkerPlanar-v1", render_mode=render_mode, decision="strike",
                       init_noise=0.0, push_prob=0.0)
        obs0, _ = env.reset(seed=0)
        u = env.unwrapped
        start = u.plant.state.copy()
        u.plant.walker.par[1] = math.nan
        obs, reward, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        assert terminated and not truncated and reward == 0.0
        assert info["fall_reason"] == "integration_failure"
        assert np.array_equal(obs, obs0)  # start state, heights of the stance
        assert np.array_equal(u.plant.state, start)
        # no NaN of the physics in info; the planar walker's arch is retracted: inf
        assert info["arch_height"] == info["arch_command"] == math.inf
        assert all(math.isfinite(v) for k, v in info.items()
                   if isinstance(v, float) and k not in ("arch_height", "arch_command"))


def test_contact_offsets_geometry():
    p = AnalyticWalkerParams()
    off = contact_offsets(p, FootHeights(toe=0.02, arch=0.01))
    np.testing.assert_array_equal(off[0], [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(off[1], [math.sqrt(p.l_fx ** 2 - 0.02 ** 2), 0.0, 0.02])
    np.testing.assert_array_equal(off[2], [0.0, p.w, 0.01])
    off = contact_offsets(p, FootHeights(toe=None, arch=None))
    assert np.isnan(off[1:]).all() and not np.isnan(off[0]).any()
    planar = contact_offsets(AnalyticWalkerParams.planar_garcia(), FootHeights(toe=0.02, arch=0.01))
    assert np.isnan(planar[2]).all() and not np.isnan(planar[1]).any()


@pytest.mark.parametrize("kwargs", [{}, {"push_prob": 0.5, "push_std": 0.3},
                                    {"render_mode": "rgb_array"}], ids=["plain", "push", "recording"])
@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf]], ids=["toe", "arch"])
def test_bad_action_changes_nothing(kwargs, bad):
    """A non-finite action value raises before anything moves (state, heights, the push's
    random numbers): the env then goes on exactly like one that never saw it."""
    env, ref = gym.make("ToeWalker-v1", **kwargs), gym.make("ToeWalker-v1", **kwargs)
    env.reset(seed=3)
    ref.reset(seed=3)
    a = np.zeros(2, np.float32)
    env.step(a)
    ref.step(a)
    state, heights = env.unwrapped.plant.state.copy(), env.unwrapped.plant.heights
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array(bad, np.float32))
    np.testing.assert_array_equal(env.unwrapped.plant.state, state)
    assert env.unwrapped.plant.heights == heights
    for _ in range(5):
        x, y = env.step(a), ref.step(a)
        assert np.array_equal(x[0], y[0]) and x[1:] == y[1:]
        if x[2]:
            break


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_action_types_give_the_same_step(render_mode):
    """Lists, tuples, integers, float64 and strided arrays act like the float32 action."""
    actions = [[1, 0], (1.0, 0.0), np.array([1, 0]), np.array([1, 0], np.uint8),
               np.array([1.0, 0.0]), np.array([[1.0, 9.0], [0.0, 9.0]])[:, 0]]
    ref = gym.make("ToeWalker-v1", render_mode=render_mode)
    ref.reset(seed=0)
    expected = ref.step(np.array([1.0, 0.0], np.float32))
    for action in actions:
        env = gym.make("ToeWalker-v1", render_mode=render_mode)
        env.reset(seed=0)
        got = env.step(action)
        assert np.array_equal(got[0], expected[0]) and got[1:] == expected[1:], repr(action)


def test_apply_hip_push_is_least_squares_on_the_stance_rates():
    """dynamics.apply_hip_push (the env's push): only theta_dot and alpha_dot change, the
    hip velocity change is the push's part the hip can take (the residual is orthogonal
    to the Jacobian's columns), the input is left alone; planar: forward part only."""
    from toe_env.analytic import PAPER_INITIAL_STATE, AnalyticWalker
    from toe_env.analytic import dynamics as dyn

    walker = AnalyticWalker()
    y = np.asarray(PAPER_INITIAL_STATE, dtype=float)
    keep = y.copy()
    new = dyn.apply_hip_push(y, walker.par, 0.2, -0.1)
    np.testing.assert_array_equal(y, keep)
    assert new[[0, 1, 2, 4]].tolist() == y[[0, 1, 2, 4]].tolist()
    _, J = dyn.hip_state(y, walker.par, np.zeros(3))
    change = J @ (new[[3, 5]] - y[[3, 5]])
    np.testing.assert_allclose(J.T @ (np.array([0.2, -0.1, 0.0]) - change), 0.0, atol=1e-12)
    assert abs(new[5] - y[5]) > 0.0

    planar = AnalyticWalker(AnalyticWalkerParams.planar_garcia(), 0.009)
    yp = np.array([0.2, 0.4, 0.0, -0.2, -0.05, 0.0])
    a = dyn.apply_hip_push(yp, planar.par, 0.1, 0.0)
    b = dyn.apply_hip_push(yp, planar.par, 0.1, 5.0)  # the lateral part has no effect
    np.testing.assert_array_equal(a, b)
    assert a[5] == 0.0 and a[3] != yp[3]
    _, Jp = dyn.hip_state(yp, planar.par, np.zeros(3))
    col = Jp[:, 0]
    np.testing.assert_allclose(col @ (np.array([0.1, 0.0, 0.0]) - col * (a[3] - yp[3])), 0.0,
                               atol=1e-12)
