"""The registered 3D task: starts on the 3D toe gait family, relative actions, deviation
observations, and the absolute forms beside them (docs/env.md, "The 3D task")."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401  (registers the ids)
from toe_env.analytic import PAPER_TOE_HEIGHT, AnalyticWalker
from toe_env.analytic import gait as gait_module
from toe_env.analytic.gait import find_gait, step_map
from toe_env.envs.toe_walker import DEFAULT_RELATIVE_RANGE

IDS_3D = ["ToeWalker-v1", "ToeWalkerToeOnly-v1"]


def test_family_is_a_fixed_point_at_the_interpolation_midpoints():
    """Between the family's nodes (where it is not fitted) its state is a fixed point of
    the step map, and Newton started there stays there."""
    u = gym.make("ToeWalkerToeOnly-v1").unwrapped
    fam = u.gait_family()
    assert fam is not None and len(fam.nodes) == 16
    assert (fam.lo, fam.hi) == u.slope_range
    walker = AnalyticWalker(u.params, fam.lo)
    for a, b in zip(fam.nodes[:-1], fam.nodes[1:], strict=True):
        slope = 0.5 * (a + b)
        x = fam.state(slope)
        walker.set_slope(slope)
        fx, fell = step_map(walker, x, u.nominal_heights)
        assert not fell
        assert np.max(np.abs(fx - x)) < 1e-8
    slope = 0.5 * (fam.nodes[7] + fam.nodes[8])
    walker.set_slope(slope)
    g = find_gait(walker, u.nominal_heights, guess=fam.state(slope))
    np.testing.assert_allclose(g.state, fam.state(slope), rtol=0, atol=1e-8)
    assert g.contacts == ("toe",) and g.max_multiplier > 1.0  # an unstable toe gait


@pytest.mark.parametrize("env_id", IDS_3D)
def test_default_start_lasts_more_than_two_steps_under_the_paper_toe(env_id):
    """On the default 3D task the fixed paper toe (relative action 0) walks several steps
    on average, and falls (the gait is unstable) well before the step limit."""
    env = gym.make(env_id)
    lengths = []
    for seed in range(8):
        _, info = env.reset(seed=seed)
        assert info["initial_state_source"] == "gait"
        n = 0
        while True:
            _, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
            if term or trunc:
                break
            n += 1
        lengths.append(n)
    assert np.mean(lengths) > 2.0
    assert max(lengths) < 100


def test_resets_draw_from_the_family_without_newton(monkeypatch):
    """After the family is made, resets at new slopes ask Newton nothing."""
    env = gym.make("ToeWalker-v1")
    env.reset(seed=0)  # makes (or reads) the family

    def no_newton(*args, **kwargs):
        raise AssertionError("Newton was called at a reset")

    monkeypatch.setattr(gait_module, "find_gait", no_newton)
    slopes = set()
    for seed in range(1, 6):
        _, info = env.reset(seed=seed)
        slopes.add(info["slope"])
        assert info["initial_state_source"] == "gait"
    assert len(slopes) == 5


@pytest.mark.parametrize("env_id", IDS_3D)
def test_relative_action_zero_is_the_nominal_heights(env_id):
    env = gym.make(env_id, push_prob=0.0)
    u = env.unwrapped
    assert u.action_mode == "relative"
    assert u.nominal_heights.toe == pytest.approx(PAPER_TOE_HEIGHT)
    lo = u.params.toe_height_range()[0]
    for a, want in ((0.0, PAPER_TOE_HEIGHT), (1.0, PAPER_TOE_HEIGHT + DEFAULT_RELATIVE_RANGE),
                    (-1.0, max(lo, PAPER_TOE_HEIGHT - DEFAULT_RELATIVE_RANGE)),
                    (5.0, PAPER_TOE_HEIGHT + DEFAULT_RELATIVE_RANGE)):
        env.reset(seed=0)
        action = np.full(env.action_space.shape, a, np.float32)
        _, _, term, _, info = env.step(action)
        assert not term
        assert info["toe_height"] == pytest.approx(want)
        if u.use_arch:  # (the nominal arch, mid-range, is 25 mm from either end)
            want_arch = u.nominal_heights.arch + max(-1.0, min(a, 1.0)) * DEFAULT_RELATIVE_RANGE
            assert info["arch_height"] == pytest.approx(want_arch)
        # the inverse map gives the action back
        back = u.action_for_heights(info["toe_height"], info["arch_height"])
        np.testing.assert_allclose(back, np.clip(action, -1, 1), atol=1e-5)


def test_relative_action_is_clipped_to_the_pins_range():
    env = gym.make("ToeWalkerToeOnly-v1", relative_range=0.05, push_prob=0.0)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([-1.0], np.float32))
    assert info["toe_height"] == env.unwrapped.params.toe_height_range()[0]


@pytest.mark.parametrize("decision", ["strike", "mid_stance"])
@pytest.mark.parametrize("env_id", IDS_3D)
def test_deviation_observation_is_zero_at_the_fixed_point(env_id, decision):
    """Started exactly on the gait with the nominal heights, the deviation observation is
    0 (up to float32), and stays near 0 one step later under action 0."""
    env = gym.make(env_id, push_prob=0.0, decision=decision)
    u = env.unwrapped
    slope = 0.5 * sum(u.slope_range) + 0.001
    x = u.periodic_gait(slope)
    obs, _ = env.reset(seed=0, options={"slope": slope, "state": x})
    st = u.observation_structure
    np.testing.assert_allclose(obs[:-1], 0.0, atol=1e-4)  # state and heights
    assert obs[st["slope"]][0] == pytest.approx(0.001 / u.state_scale, rel=1e-5)
    obs, _, term, _, _ = env.step(np.zeros(env.action_space.shape, np.float32))
    assert not term
    np.testing.assert_allclose(obs[:-1], 0.0, atol=1e-3)
    # the scale: an offset of 0.002 rad in theta reads 0.2
    x2 = x.copy()
    x2[0] += 0.002
    obs, _ = env.reset(seed=0, options={"slope": slope, "state": x2})
    if decision == "strike":
        assert obs[st["theta"]][0] == pytest.approx(0.2, abs=1e-4)
        np.testing.assert_allclose(u.physical_observation(obs)[:6], x2, atol=1e-8)


def test_absolute_forms_still_work():
    """action_mode="absolute" maps [-1, 1] over the whole range; observation="absolute"
    is the raw state; both on the default gait start (observed at the heel strike)."""
    env = gym.make("ToeWalker-v1", action_mode="absolute", observation="absolute",
                   push_prob=0.0, init_noise=0.0, decision="strike")
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    x = u.periodic_gait()
    np.testing.assert_allclose(obs[:6], x, atol=1e-6)
    np.testing.assert_array_equal(u.physical_observation(obs), obs.astype(float))
    lo, hi = u.params.toe_height_range()
    paper = u.action_for_heights(PAPER_TOE_HEIGHT, u.nominal_heights.arch)
    assert paper[0] == pytest.approx(2 * (PAPER_TOE_HEIGHT - lo) / (hi - lo) - 1, abs=1e-6)
    assert paper[1] == pytest.approx(0.0, abs=1e-6)  # the arch at mid-range
    obs, _, term, _, info = env.step(paper)
    assert not term and info["toe_height"] == pytest.approx(PAPER_TOE_HEIGHT, abs=1e-9)
    # the same step in the relative form lands in the same state
    rel = gym.make("ToeWalker-v1", push_prob=0.0, init_noise=0.0, decision="strike")
    rel.reset(seed=0)
    obs_rel, _, _, _, _ = rel.step(np.zeros(2, np.float32))
    np.testing.assert_allclose(rel.unwrapped.physical_observation(obs_rel), obs, atol=1e-5)


def test_paper_start_stays_available():
    env = gym.make("ToeWalkerToeOnly-v1", initial_state="paper", init_noise=0.0)
    _, info = env.reset(seed=0)
    assert info["initial_state_source"] == "paper"


@pytest.mark.parametrize("kwargs, match", [
    ({"action_mode": "delta"}, "action_mode"),
    ({"observation": "scaled"}, "observation"),
    ({"relative_range": 0.0}, "relative_range"),
    ({"relative_range": math.nan}, "relative_range"),
    ({"state_scale": -1.0}, "state_scale"),
    ({"height_scale": "1"}, "height_scale"),
    ({"init_heights": {"toe": None}}, "nominal toe"),
])
def test_bad_options_are_refused_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("ToeWalkerToeOnly-v1", **kwargs)


def test_deviation_without_a_gait_is_a_clear_error():
    env = gym.make("ToeWalkerToeOnly-v1", slope_range=(-0.05, -0.05))  # uphill: no passive gait
    with pytest.raises(ValueError, match="observation='deviation'"):
        env.reset(seed=0)


def test_a_retracted_toe_starts_on_the_same_gait():
    """The "no toe" baseline (``retracted=("toe",)``) starts from the same gait start as
    the env with the toe: the family is that of the nominal heights."""
    a = gym.make("ToeWalkerToeOnly-v1", decision="strike")  # (the start state, seen at the heel strike)
    b = gym.make("ToeWalkerToeOnly-v1", retracted=("toe",), decision="strike")
    oa, _ = a.reset(seed=4)
    ob, ib = b.reset(seed=4)
    assert ib["initial_state_source"] == "gait" and ib["toe_height"] == math.inf
    np.testing.assert_array_equal(oa[:6], ob[:6])  # the state's deviation from the gait
