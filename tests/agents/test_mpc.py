"""The model-predictive height policy (agents/policies/mpc.py) on the planar walker."""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest

from agents import conditions as C
from agents import evaluate as E
from agents.policies.base import PolicyError, heights_to_action
from agents.policies.fixed import FixedHeights, SlopeScheduledHeights
from agents.policies.mpc import ModelPredictiveHeights, RolloutHeights
from agents.policies.registry import load_policy
from toe_env.analytic import PAPER_TOE_HEIGHT, AnalyticWalker, FootHeights

ENV = "ToeWalkerPlanar-v1"
SLOPE = 0.0048   # the held-out set's shallowest bin centre [rad]
GOOD_TOE = 0.022  # a toe on which the walker keeps walking there (docs/agents.md)


def _episode(env, pol, seed, n):
    obs, info = env.reset(seed=seed, options={"slope": SLOPE})
    pol.reset(env)
    actions, steps = [], 0
    for _ in range(n):
        a = pol.act(obs, info)
        actions.append(float(a[0]))
        obs, _, term, trunc, info = env.step(a)
        if term or trunc:
            break
        steps += 1
    return steps, actions


def test_a_single_candidate_walks_as_those_fixed_heights():
    """With one candidate the policy is that fixed height: the same actions, the same
    walk (its rollouts change nothing in the env)."""
    kwargs = {"decision": "strike"}  # (the heel-strike planner, on the id's strike variant)
    env = gym.make(ENV, **kwargs)
    mpc = _episode(env, ModelPredictiveHeights(candidates=(GOOD_TOE,)), 1_000_003, 60)
    fixed = _episode(env, FixedHeights(GOOD_TOE), 1_000_003, 60)
    assert mpc == fixed


def test_it_refuses_the_height_whose_rollout_falls():
    """Candidates: the paper's toe (the walker falls within two steps on it) and a
    good toe. Every rollout of the paper's toe falls, so the good toe is picked at every
    step, and the walk goes on."""
    env = gym.make(ENV, decision="strike")  # (the heel-strike planner)
    pol = ModelPredictiveHeights(candidates=(PAPER_TOE_HEIGHT, GOOD_TOE), horizon=3)
    obs, info = env.reset(seed=0, options={"slope": SLOPE})
    pol.reset(env)
    good = heights_to_action(env, GOOD_TOE, None)
    for _ in range(30):
        a = pol.act(obs, info)
        (_, paper_done, _), (good_whole, good_done, good_dist) = pol.last_scores
        assert paper_done < 3 == good_done and good_whole == 1 and np.isfinite(good_dist)
        assert np.array_equal(a, good)
        obs, _, term, trunc, info = env.step(a)
        assert not term
    # and the paper's toe as a fixed height does fall there within a few steps
    walker = AnalyticWalker(env.unwrapped.plant.params, SLOPE)
    state, _, _ = env.unwrapped.interface.decode(obs)
    assert walker.walk(state, FootHeights(toe=PAPER_TOE_HEIGHT, arch=None), 5).fell


def test_rollouts_predict_the_env_without_pushes():
    """The policy's model is the env's: the unpushed rollout of the chosen toe reaches
    the state the env then reports (to the observation's float32 rounding)."""
    env = gym.make(ENV, init_noise=0.005, decision="strike")
    pol = ModelPredictiveHeights(candidates=(0.02, GOOD_TOE, 0.03), horizon=2)
    obs, info = env.reset(seed=4, options={"slope": SLOPE})
    pol.reset(env)
    walker = AnalyticWalker(env.unwrapped.plant.params, SLOPE)
    interface = env.unwrapped.interface
    for _ in range(5):
        state, stance, _ = interface.decode(obs)
        predicted = walker.step(state, stance).state
        a = pol.act(obs, info)
        obs, _, term, _, info = env.step(a)
        assert not term
        seen, _, _ = interface.decode(obs)
        assert np.allclose(seen, predicted, atol=1e-5)


def test_the_settled_gait_of_the_hand_tuned_toe_is_period_two():
    """Where the toe helps at shallow slopes its gait alternates (period two): the
    distance the policy ranks by is to that cycle, found by walking."""
    env = gym.make(ENV, decision="strike")  # (the heel-strike planner)
    env.reset(seed=0, options={"slope": SLOPE})
    pol = ModelPredictiveHeights(candidates=(0.0206,))
    pol.reset(env)
    start = env.unwrapped.plant.periodic_gait(SLOPE, FootHeights(toe=0.06, arch=None))
    cycle = pol.settled_cycle(SLOPE, 0.0206, start)
    assert cycle is not None and cycle.shape == (2, 6)
    walker = AnalyticWalker(env.unwrapped.plant.params, SLOPE)
    h = FootHeights(toe=0.0206, arch=None)
    once = walker.step(cycle[0], h).state
    assert np.allclose(walker.step(once, h).state, cycle[0], atol=1e-8)
    assert not np.allclose(once, cycle[0], atol=1e-3)


def test_ties_go_to_the_reference_height():
    """Toes out of reach of the gait (never touching) give the same rollout: the scores
    tie, and the policy picks the candidate nearest the reference's toe."""
    env = gym.make(ENV, decision="strike")  # (the heel-strike planner)
    cands = (0.05, 0.055, 0.06)
    obs, info = env.reset(seed=0, options={"slope": SLOPE})
    pol = ModelPredictiveHeights(candidates=cands, reference=FixedHeights(0.055))
    pol.reset(env)
    a = pol.act(obs, info)
    assert len(set(pol.last_scores)) == 1
    assert np.array_equal(a, heights_to_action(env, 0.055, None))


def test_named_mpc_reads_the_hand_tuned_file(tmp_path):
    d = tmp_path / "tune" / ENV
    d.mkdir(parents=True)
    (d / "heights.json").write_text(json.dumps({
        "kind": "hand_tuned_heights", "global": {"toe": 0.021, "arch": None},
        "per_slope": [{"slope_lo": 0.004, "slope_hi": 0.008, "toe": 0.021, "arch": None},
                      {"slope_lo": 0.008, "slope_hi": 0.012, "toe": 0.05, "arch": None}]}))
    pol = load_policy("mpc", ENV, tmp_path)
    assert isinstance(pol, ModelPredictiveHeights)
    assert isinstance(pol.reference, SlopeScheduledHeights)
    assert pol.as_dict()["kind"] == "mpc"
    with pytest.raises(PolicyError, match="no hand-tuned heights"):
        load_policy("mpc", ENV, tmp_path / "elsewhere")


def test_evaluates_on_a_small_held_out_set(tmp_path):
    # the heel-strike planner on the id made to decide at the heel strike (an experiment's
    # kwargs: the id itself decides at mid-stance, where MPC refuses to act)
    cset = dataclasses.replace(C.evaluation_set(ENV, n_per_bin=1),
                               env_kwargs={"decision": "strike"})
    pol = ModelPredictiveHeights(horizon=3)
    eps = E.run_policy(ENV, pol, cset)
    assert len(eps) == 5 and all(e.steps >= 1 for e in eps)
    assert all(np.isfinite(e.mean_toe) for e in eps)
    # deterministic: the same episodes again
    assert [e.steps for e in eps] == [e.steps for e in E.run_policy(ENV, pol, cset)]


@pytest.mark.parametrize("kwargs, match", [
    ({"candidates": ()}, "at least one candidate"),
    ({"candidates": (0.02, float("nan"))}, "finite non-negative"),
    ({"horizon": 1}, "horizon must be an integer >= 2"),
    ({"reference": 0.02}, "reference must be fixed or per-slope heights"),
])
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(PolicyError, match=match):
        ModelPredictiveHeights(**kwargs)


def test_it_refuses_envs_it_cannot_model():
    pol = ModelPredictiveHeights()
    for env, match in ((gym.make("ToeWalkerToeOnly-v1"), "planar analytic walker"),
                       (gym.make(ENV), "decides at heel strikes")):
        env.reset(seed=0)
        with pytest.raises(PolicyError, match=match):
            pol.reset(env)
    # (a sensed observation is decoded by the env's interface: served)
    env = gym.make(ENV, observation="sensed", decision="strike")
    env.reset(seed=0)
    pol.reset(env)
    env = gym.make(ENV, decision="strike")  # (the heel-strike planner)
    env.reset(seed=0)
    with pytest.raises(PolicyError, match="outside the env's range"):
        ModelPredictiveHeights(candidates=(0.02, 0.07)).reset(env)


# --------------------------------------------------------------------------------------
# agents/headroom.py: falls by steps since the last push.

def test_lag_labels():
    from agents.headroom import lag_label

    assert [lag_label(x) for x in (None, 0, 1, 2, 3, 40)] == \
        ["no push", "0", "1", "2", ">=3", ">=3"]
    with pytest.raises(ValueError, match=">= 0"):
        lag_label(-1)


def test_fall_lags_count_every_episode_as_evaluate_walks_it():
    from agents.headroom import LAG_LABELS, fall_lags

    cset = C.evaluation_set(ENV, n_per_bin=2)
    pol = FixedHeights(0.0206)
    lags, walked = fall_lags(ENV, pol, cset)
    assert sum(lags[x] for x in LAG_LABELS) == len(cset) == len(walked)
    assert walked == [e.steps for e in E.run_policy(ENV, pol, cset)]
    # the held-out pushes (10 % of the steps) come before most of these falls
    assert lags["no push"] < len(cset)


def test_headroom_cli_names_a_bad_policy(capsys):
    from agents.headroom import main

    assert main(["--policy", "nope", "--n-per-bin", "1"]) == 2
    assert "--policy nope" in capsys.readouterr().err


def test_push_margins_bracket_what_the_walker_stands():
    from agents.headroom import push_margin
    from toe_env.analytic import AnalyticWalkerParams
    from toe_env.analytic.dynamics import apply_hip_push
    from toe_env.analytic.gait import gait_state

    back = push_margin(SLOPE, GOOD_TOE, -1, tol=1e-3)
    fwd = push_margin(SLOPE, GOOD_TOE, 1, tol=1e-3)
    assert back is not None and fwd is not None and 0.0 < fwd < back < 0.3
    p = AnalyticWalkerParams.planar_garcia()
    h = FootHeights(toe=GOOD_TOE, arch=None)
    gait = gait_state(p, h, SLOPE)
    w = AnalyticWalker(p, SLOPE)
    assert not w.walk(apply_hip_push(gait, w.par, fwd, 0.0), h, 30).fell
    assert w.walk(apply_hip_push(gait, w.par, fwd + 2e-3, 0.0), h, 30).fell
    with pytest.raises(ValueError, match="direction"):
        push_margin(SLOPE, GOOD_TOE, 0)


# --------------------------------------------------------------------------------------
# Residual agents on fixed heights decide anywhere (agents/residual.py).

def test_residual_on_fixed_heights_works_at_mid_stance():
    """Fixed heights do not read the state: a residual agent on them may decide at
    mid-stance, and a zero correction walks exactly as the fixed heights there."""
    from agents.residual import ResidualEnv

    base = FixedHeights(GOOD_TOE)
    plain = gym.make(ENV)
    res = ResidualEnv(gym.make(ENV), base=base)
    obs, info = plain.reset(seed=1_000_007, options={"slope": SLOPE})
    base.reset(plain)
    r_obs, _ = res.reset(seed=1_000_007, options={"slope": SLOPE})
    assert np.array_equal(obs, r_obs)
    for _ in range(40):
        obs, _, term, trunc, info = plain.step(base.act(obs, info))
        r_obs, _, r_term, _, _ = res.step(np.zeros(1, dtype=np.float32))
        assert np.array_equal(obs, r_obs) and term == r_term
        if term:
            break
    # a base that acts at one decision point only refuses the other, at reset
    with pytest.raises(PolicyError, match="decides at heel strikes"):
        ResidualEnv(gym.make(ENV, decision="mid_stance"),
                    base=ModelPredictiveHeights()).reset(seed=0)
    with pytest.raises(PolicyError, match="decides at mid-stance"):
        ResidualEnv(gym.make(ENV, decision="strike"), base=RolloutHeights()).reset(seed=0)
