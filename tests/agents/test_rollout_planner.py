"""The Monte-Carlo rollout planner at mid-stance (agents/policies/mpc.py, RolloutHeights)."""

from __future__ import annotations

import json
from typing import cast

import gymnasium as gym
import numpy as np
import pytest

from agents import conditions as C
from agents.policies.base import PolicyError, heights_to_action
from agents.policies.fixed import FixedHeights
from agents.policies.mpc import RolloutHeights
from agents.policies.registry import load_policy
from toe_env.analytic import FootHeights
from toe_env.envs.toe_walker import ToeWalkerEnv

ENV = "ToeWalkerPlanar-v1"
SLOPE = 0.0048   # the held-out set's shallowest bin centre [rad]
TOE = 0.022      # a toe with a period-one gait there (docs/agents.md, the margins)


def _on_the_gait(push_prob: float):
    """An env at the mid-stance of the 22 mm toe's period-one gait at SLOPE."""
    env = gym.make(ENV, decision="mid_stance", push_prob=push_prob, push_std=0.02)
    gait = cast(ToeWalkerEnv, env.unwrapped).plant.periodic_gait(SLOPE, FootHeights(toe=TOE, arch=None))
    obs, info = env.reset(seed=0, options={"slope": SLOPE, "state": gait,
                                           "heights": {"toe": TOE, "arch": None}})
    return env, obs, info


@pytest.mark.parametrize("push", [0.0, 0.035])
def test_it_picks_the_toe_that_survives_a_known_push(push):
    """Later stances on 22 mm. A forward push of 0.035 m/s at the next strike: on 22 mm
    the walker falls in the pushed stance, on 20 mm it walks on. Without the push both
    survive and the tie goes to the reference's 22 mm; with it the planner must pick 20
    mm (ignoring the push it would keep 22 mm and fall)."""
    env, obs, info = _on_the_gait(push_prob=1.0)
    pol = RolloutHeights(candidates=(TOE, 0.020), n_pushes=1, horizon=3,
                         reference=FixedHeights(TOE))
    pol.reset(env)
    pol.pushes = lambda obs: np.array([push])
    a = pol.act(obs, info)
    survives = 0.020 if push else TOE
    assert np.array_equal(a, heights_to_action(env, survives, None))
    assert pol.last_expected == ([1.0, 3.0] if push else [3.0, 3.0])


def test_the_score_weighs_the_push_by_push_prob():
    """Expected stances = (1 - p) * S_no_push + p * mean over the pushed scenarios."""
    env, obs, info = _on_the_gait(push_prob=0.25)
    pol = RolloutHeights(candidates=(TOE,), n_pushes=2, horizon=3,
                         reference=FixedHeights(TOE))
    pol.reset(env)
    pol.pushes = lambda obs: np.array([0.035, 0.0])
    pol.act(obs, info)
    assert pol.last_expected == [pytest.approx(0.75 * 3 + 0.25 * (1 + 3) / 2)]


def test_it_is_deterministic_under_a_seed():
    """The same episode twice: the same actions; the pushes it foresees depend on the
    seed and on the observation only."""
    cond = C.evaluation_set(ENV, n_per_bin=1).conditions[1]
    env = gym.make(ENV)

    def walk(seed):
        pol = RolloutHeights(n_pushes=4, horizon=2, reference=FixedHeights(TOE), seed=seed)
        obs, info = env.reset(seed=cond.seed, options=cond.reset_options())
        pol.reset(env)
        acts, pushes = [], []
        for _ in range(12):
            a = pol.act(obs, info)
            acts.append(a.tolist())
            pushes.append(pol.last_pushes.tolist())
            obs, _, term, _, info = env.step(a)
            if term:
                break
        return acts, pushes, pol

    a0, p0, pol = walk(0)
    assert walk(0)[:2] == (a0, p0)
    assert walk(1)[1][0] != p0[0]
    obs, _ = env.reset(seed=cond.seed, options=cond.reset_options())
    assert np.array_equal(pol.pushes(obs), pol.pushes(obs.copy()))


@pytest.mark.parametrize("kwargs, match", [
    ({"n_pushes": 0}, "n_pushes must be an integer >= 1"),
    ({"n_pushes": 2.0}, "n_pushes must be an integer >= 1"),
    ({"n_pushes": True}, "n_pushes must be an integer >= 1"),
    ({"horizon": 0}, "horizon must be an integer >= 1"),
    ({"seed": -1}, "seed must be an integer >= 0"),
    ({"candidates": ()}, "at least one candidate"),
    ({"candidates": (0.02, float("inf"))}, "finite non-negative"),
    ({"reference": "hand-tuned"}, "reference must be fixed or per-slope heights"),
])
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(PolicyError, match=match):
        RolloutHeights(**kwargs)


def test_it_refuses_envs_it_cannot_model():
    pol = RolloutHeights()
    env = gym.make(ENV, decision="strike")
    env.reset(seed=0)
    with pytest.raises(PolicyError, match="decides at mid-stance"):
        pol.reset(env)
    # the sensed observation is decoded by the env's interface: the planner serves it,
    # with the same decision as on the absolute observation of the same episode (without
    # the id's pushes, which the planner samples from a seed of the observation it sees)
    decided = []
    for observation in ("absolute", "sensed"):
        env = gym.make(ENV, decision="mid_stance", observation=observation, push_prob=0.0)
        obs, info = env.reset(seed=0)
        pol.reset(env)
        decided.append(pol.act(obs, info))
    np.testing.assert_allclose(decided[0], decided[1], atol=1e-6)
    env = gym.make(ENV, decision="mid_stance")
    env.reset(seed=0)
    with pytest.raises(PolicyError, match="outside the env's range"):
        RolloutHeights(candidates=(0.02, 0.07)).reset(env)


def test_named_rollout_reads_the_global_hand_tuned_heights(tmp_path):
    d = tmp_path / "tune" / ENV
    d.mkdir(parents=True)
    (d / "heights.json").write_text(json.dumps({
        "kind": "hand_tuned_heights", "global": {"toe": 0.0225, "arch": None},
        "per_slope": [{"slope_lo": 0.004, "slope_hi": 0.012, "toe": 0.05, "arch": None}]}))
    pol = load_policy("rollout", ENV, tmp_path)
    assert isinstance(pol, RolloutHeights)
    assert isinstance(pol.reference, FixedHeights) and pol.reference.toe == 0.0225
    assert pol.as_dict()["kind"] == "rollout"
    with pytest.raises(PolicyError, match="no hand-tuned heights"):
        load_policy("rollout", ENV, tmp_path / "elsewhere")
