"""The ToeWalker env's API: checkers, spaces, determinism, errors, rewards, reset, render."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import toe_env
from toe_env.analytic import (
    PAPER_INITIAL_STATE,
    PAPER_TOE_HEIGHT,
    AnalyticWalker,
    AnalyticWalkerParams,
)
from toe_env.analytic import gait as gait_module
from toe_env.analytic.gait import find_gait
from toe_env.envs.toe_walker import ToeWalkerEnv
from toe_env.envs.vocabulary import FALL_CODES, WALKING

INFO_KEYS = {"step_time", "step_length", "speed", "energy_lost", "contacts", "toe_height",
             "arch_height", "n_nonlift", "slope", "fall_reason", "push", "reward_alive",
             "reward_fall"}


def run(env, actions, seed):
    """Observations, rewards, flags and infos over len(actions) steps, resetting on end."""
    out = []
    obs, info = env.reset(seed=seed)
    out.append(("reset", obs, info))
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            obs, info = env.reset()
            out.append(("reset", obs, info))
    return out


def test_ids_registered():
    assert toe_env.ANALYTIC_ENV_IDS == ["ToeWalker-v1", "ToeWalkerToeOnly-v1", "ToeWalkerRobust-v1",
                                        "ToeWalkerPlanar-v1",
                                        "ToeWalkerPlanarCourse-v1"]


def test_checkers_pass_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


def test_spaces(env_id):
    env = gym.make(env_id)
    u = env.unwrapped
    n_act = 2 if env_id == "ToeWalker-v1" else 1
    assert env.action_space == gym.spaces.Box(-1, 1, (n_act,), np.float32)
    n_obs = {"ToeWalker-v1": 9, "ToeWalkerToeOnly-v1": 8, "ToeWalkerRobust-v1": 8,
             "ToeWalkerPlanar-v1": 6,
             "ToeWalkerPlanarCourse-v1": 6}[env_id]
    assert env.observation_space.shape == (n_obs,)
    assert env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low))
    assert np.all(np.isfinite(env.observation_space.high))
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32
    assert u.physical_observation(obs)[-1] == pytest.approx(u.slope, rel=1e-6)
    assert env.spec.max_episode_steps == 1000
    env.close()


def test_observe_slope_false():
    env = ToeWalkerEnv(observe_slope=False)
    assert env.observation_space.shape == (8,)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (8,)


def test_same_seed_same_run_and_different_seeds_differ(env_id):
    rng = np.random.default_rng(123)
    n_act = gym.make(env_id).action_space.shape[0]
    actions = [rng.uniform(-1, 1, n_act).astype(np.float32) for _ in range(100)]
    kwargs = {"push_prob": 0.3, "init_noise": 0.01}
    a = run(gym.make(env_id, **kwargs), actions, seed=7)
    b = run(gym.make(env_id, **kwargs), actions, seed=7)
    c = run(gym.make(env_id, **kwargs), actions, seed=8)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert len(x) == len(y)
        for u, v in zip(x, y, strict=True):
            if isinstance(u, np.ndarray):
                np.testing.assert_array_equal(u, v)
            else:
                assert u == v
    assert not np.array_equal(a[0][1], c[0][1])


@pytest.mark.parametrize("bad", [np.array([np.nan], np.float32), np.array([np.inf], np.float32)])
def test_non_finite_action_raises(bad):
    env = gym.make("ToeWalkerToeOnly-v1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)


@pytest.mark.parametrize("bad", [np.zeros(2, np.float32), np.zeros((1, 1), np.float32), 0.0,
                                 np.zeros(3, np.float32)])
def test_wrong_shape_action_raises(bad):
    env = gym.make("ToeWalkerPlanar-v1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(bad)


def test_out_of_range_action_clipped():
    env = gym.make("ToeWalker-v1", action_mode="absolute", observation="absolute",
                   initial_state="paper", decision="strike")
    env.reset(seed=0)
    obs, _, term, _, info = env.step(np.array([5.0, -7.0], np.float32))
    assert not term  # the first step from the paper's state always completes
    # the heights now on the stance foot are the clipped action's
    _lo, hi = AnalyticWalkerParams().toe_height_range()
    assert info["toe_height"] == pytest.approx(hi)
    assert info["arch_height"] == pytest.approx(AnalyticWalkerParams().arch_height_range()[0])
    assert obs[6] == pytest.approx(hi)


def test_action_maps_to_swing_foot_and_observation():
    env = gym.make("ToeWalkerPlanar-v1")
    obs, info = env.reset(seed=0)
    lo, hi = AnalyticWalkerParams.planar_garcia().toe_height_range()
    assert (lo, hi) == (0.0, pytest.approx(0.06))
    assert info["toe_height"] == pytest.approx(hi)   # planar default: top of the range
    obs, _, term, _, info = env.step(np.array([0.0], np.float32))
    assert not term
    assert info["toe_height"] == pytest.approx(0.5 * (lo + hi))  # mid-range, now on the stance foot
    assert obs[4] == pytest.approx(0.5 * (lo + hi))


def test_step_before_reset_and_after_fall():
    env = ToeWalkerEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))
    env.reset(seed=0)
    term = False
    for _ in range(10):
        _, _, term, _, info = env.step(np.zeros(2, np.float32))
        if term:
            break
    assert term and isinstance(info["fall_reason"], str)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))


@pytest.mark.parametrize("reward", ["steps", "gait_tracking", "speed"])
@pytest.mark.parametrize("env_id", ["ToeWalker-v1", "ToeWalkerPlanar-v1"])
def test_reward_parts_add_up(env_id, reward):
    env = gym.make(env_id, reward=reward, fall_penalty=2.5, push_prob=0.5, push_std=0.05,
                   decision="strike", init_noise=0.0)
    rng = np.random.default_rng(0)
    env.reset(seed=3)
    for _ in range(30):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        _obs, r, term, _trunc, info = env.step(a)
        assert INFO_KEYS <= set(info)
        parts = {k: v for k, v in info.items() if k.startswith("reward_")}
        assert r == pytest.approx(sum(parts.values()), abs=1e-12)
        if term:
            assert info["reward_fall"] == -2.5 and info["reward_alive"] == 0.0
            assert info["fall_reason"] in FALL_CODES
            env.reset()
        else:
            assert info["reward_alive"] == 1.0 and info["fall_reason"] == WALKING
            assert info["step_time"] > 0 and info["step_length"] > 0
            assert info["speed"] == pytest.approx(info["step_length"] / info["step_time"])


def test_gait_tracking_reward_on_the_gait_is_zero():
    env = gym.make("ToeWalkerPlanar-v1", reward="gait_tracking", decision="strike",
                   init_noise=0.0, push_prob=0.0)
    _, info = env.reset(seed=0)
    assert info["target_gait"] and info["initial_state_source"] == "gait"
    _, _r, term, _, info = env.step(np.array([1.0], np.float32))
    assert not term
    assert info["reward_tracking"] == pytest.approx(0.0, abs=1e-8)


def test_planar_gait_walks_until_truncation():  # (without the id's disturbances)
    """Garcia's stable gait, toe out of reach: the TimeLimit truncates, the env never does."""
    env = gym.make("ToeWalkerPlanar-v1", decision="strike", init_noise=0.0, push_prob=0.0)
    obs0, _ = env.reset(seed=0, options={"slope": 0.009})
    n = 0
    while True:
        obs, _r, term, trunc, _info = env.step(np.array([1.0], np.float32))
        n += 1
        assert not term
        if trunc:
            break
    assert n == env.spec.max_episode_steps == 1000
    np.testing.assert_allclose(obs, obs0, atol=1e-5)  # the gait is periodic
    # Without TimeLimit the env keeps going.
    raw = env.unwrapped
    for _ in range(5):
        _, _, term, trunc, _ = raw.step(np.array([1.0], np.float32))
        assert not trunc


def test_gait_start_at_drawn_slopes_is_the_gait_without_a_search():
    """The registered planar env starts every episode on the gait of its drawn slope,
    from the slope range's gait family: no Newton search per slope."""
    env = gym.make("ToeWalkerPlanar-v1", decision="strike", init_noise=0.0, push_prob=0.0)
    u = env.unwrapped
    searches = gait_module.cached_gait.cache_info
    for seed in range(4):
        before = searches()
        _, info = env.reset(seed=seed)
        assert searches() == before  # (the per-slope search was not asked)
        assert info["initial_state_source"] == "gait"
        gait = find_gait(AnalyticWalker(u.params, info["slope"]), u.plant.heights)
        np.testing.assert_allclose(u.plant.state, gait.state, rtol=0, atol=1e-9)
    before = searches()
    _, info = env.reset(options={"slope": 0.003})  # outside the range: Newton at the slope
    assert info["initial_state_source"] == "gait"
    assert searches().hits + searches().misses == before.hits + before.misses + 1


@pytest.mark.parametrize("env_id", ["ToeWalkerPlanar-v1", "ToeWalker-v1"])
def test_drawn_slope_is_numpys_uniform_draw(env_id):
    """The reset draws its slope as np_random.uniform(*slope_range) would, to the bit,
    and leaves the random state where uniform would (no start noise drawn)."""
    env = gym.make(env_id, init_noise=0.0)
    lo, hi = env.unwrapped.slope_range
    rng = np.random.default_rng(11)
    for _ in range(20):
        _, info = env.reset(seed=None if _ else 11)
        assert info["slope"] == float(rng.uniform(lo, hi))
    assert env.unwrapped.np_random.random() == rng.random()


def test_reset_options_set_exactly():
    env = gym.make("ToeWalker-v1", init_noise=0.1, observation="absolute", decision="strike")
    state = np.array([0.3, 0.6, 0.01, -1.0, -0.5, 0.2])
    obs, info = env.reset(seed=0, options={"slope": 0.02, "state": state,
                                           "heights": {"toe": 0.05, "arch": 0.01}})
    np.testing.assert_allclose(obs, np.float32([*state, 0.05, 0.01, 0.02]))
    assert info["slope"] == 0.02 and info["initial_state_source"] == "options"
    planar = gym.make("ToeWalkerPlanar-v1", decision="strike")
    obs, _ = planar.reset(seed=0, options={"state": [0.2, 0.4, -0.6, -0.05], "heights": [0.02]})
    np.testing.assert_allclose(obs[:5], np.float32([0.2, 0.4, -0.6, -0.05, 0.02]))


@pytest.mark.parametrize("options, match", [
    ({"slope": float("nan")}, "slope"),
    ({"slope": 0.7}, "slope"),
    ({"state": [0.1, 0.2]}, "shape"),
    ({"state": [np.nan, 0, 0, 0, 0, 0]}, "non-finite"),
    ({"state": [2.0, 0, 0, 0, 0, 0]}, "theta"),
    ({"heights": {"toe": 0.5, "arch": 0.01}}, "toe height"),
    ({"heights": {"toe": 0.01}}, "arch height is required"),
    ({"heights": {"toe": 0.01, "arch": 0.01, "heel": 1}}, "unknown"),
    ({"speed": 1.0}, "unknown"),
])
def test_reset_options_validated(options, match):
    env = gym.make("ToeWalker-v1")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_planar_state_option_rejects_roll():
    env = gym.make("ToeWalkerPlanar-v1")
    with pytest.raises(ValueError, match="planar"):
        env.reset(options={"state": [0.2, 0.4, 0.1, -0.6, -0.05, 0.0]})


@pytest.mark.parametrize("kwargs, match", [
    ({"model": "2d"}, "model"),
    ({"reward": "fun"}, "reward"),
    ({"initial_state": "random"}, "initial_state"),
    ({"slope_range": (0.1, 0.0)}, "slope_range"),
    ({"slope_range": (0.0, 0.6)}, "slope_range"),
    ({"push_prob": 1.5}, "push_prob"),
    ({"init_noise": [0.1, 0.2]}, "init_noise"),
    ({"render_mode": "ansi"}, "render_mode"),
    ({"params": {"l": -1.0}}, "l"),
    ({"init_heights": {"toe": 0.3, "arch": 0.0}}, "toe height"),
])
def test_constructor_validated(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        ToeWalkerEnv(**kwargs)


def test_paper_start_is_the_papers():
    env = gym.make("ToeWalkerToeOnly-v1", initial_state="paper", init_noise=0.0,
                   observation="absolute", decision="strike")
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs[:6], np.float32(PAPER_INITIAL_STATE))
    assert info["toe_height"] == pytest.approx(PAPER_TOE_HEIGHT)
    assert info["arch_height"] == math.inf
    lo, hi = env.unwrapped.slope_range
    assert lo <= info["slope"] <= hi
    assert lo < math.radians(1.5) < hi


def test_push_changes_rates_through_hip_jacobian():
    a = ToeWalkerEnv(model="planar", use_arch=False, push_prob=1.0, push_std=0.1)
    b = ToeWalkerEnv(model="planar", use_arch=False)
    a.reset(seed=0, options={"slope": 0.009})
    b.reset(seed=0, options={"slope": 0.009})
    _, _, _, _, ia = a.step(np.array([1.0], np.float32))
    _, _, _, _, ib = b.step(np.array([1.0], np.float32))
    assert ia["push"][0] != 0.0 and ia["push"][1] == 0.0
    assert ib["push"] == (0.0, 0.0)
    assert ia["step_time"] != ib["step_time"]
    # A 3D push changes theta_dot and alpha_dot only, and the hip velocity by the push's
    # part that the hip can take (least squares: none along the stance leg).
    from toe_env.analytic import dynamics as dyn
    env = ToeWalkerEnv(push_prob=1.0, push_std=0.2)
    env.reset(seed=1)
    before = env.plant.state.copy()
    dv = env.plant.push(env.np_random)
    after = env.plant.state
    assert after[0:3].tolist() == before[0:3].tolist() and after[4] == before[4]
    _, J = dyn.hip_state(before, env.plant.walker.par, np.zeros(3))
    change = J @ (after[[3, 5]] - before[[3, 5]])
    push = np.array([dv[0], dv[1], 0.0])
    np.testing.assert_allclose(J.T @ (push - change), 0.0, atol=1e-12)
    assert np.linalg.norm(change) > 0.5 * np.linalg.norm(push)


@pytest.mark.parametrize("env_id", ["ToeWalker-v1", "ToeWalkerPlanar-v1"])
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array", width=320, height=200)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (200, 320, 3) and frame.dtype == np.uint8
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (200, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
    env.close()


def test_render_human_headless():
    env = gym.make("ToeWalkerPlanar-v1", render_mode="human")
    env.reset(seed=0)
    env.step(np.array([1.0], np.float32))
    assert env.render() is None
    env.close()
    env.close()


def test_pickle_round_trip(env_id):
    """An env pickles as its constructor arguments (EzPickle): the copy is a new env with
    the same arguments, which goes on with the original's episode and runs like the
    original from the same seed."""
    env = gym.make(env_id, render_mode="rgb_array", reward="speed", target_speed=0.7,
                   push_prob=0.5)
    env.reset(seed=0)
    fell = env.step(np.zeros(env.action_space.shape, np.float32))[2]
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    u, c = env.unwrapped, clone.unwrapped
    assert isinstance(c, gym.utils.EzPickle) and c is not u
    assert c.reward_mode == u.reward_mode and c.push_prob == u.push_prob
    assert c.render_mode == "rgb_array"
    a = np.zeros(env.action_space.shape, np.float32)
    if not fell:  # the episode goes on in the copy
        np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])
    o1, _ = env.reset(seed=1)
    o2, _ = clone.reset(seed=1)
    np.testing.assert_array_equal(o1, o2)
    r1, r2 = env.step(a), clone.step(a)
    np.testing.assert_array_equal(r1[0], r2[0])
    assert r1[1:] == r2[1:]
    assert clone.render().shape == env.render().shape
    clone.close()


def test_retracted_pins_never_touch():
    """retracted=("toe", "arch") is the no-toe baseline: no contact whatever the action."""
    env = gym.make("ToeWalkerPlanar-v1", retracted=("toe",))
    obs, info = env.reset(seed=1, options={"heights": {"toe": None}})
    assert info["toe_height"] == math.inf
    hi = AnalyticWalkerParams.planar_garcia().toe_height_range()[1]
    for _ in range(5):
        obs, _, term, trunc, info = env.step(np.array([-1.0], np.float32))  # lowest toe asked
        assert info["contacts"] == () and info["toe_height"] == math.inf
        assert obs[4] == pytest.approx(hi)  # a retracted pin shows as the top of its range
        if term or trunc:
            break
    with pytest.raises(ValueError, match="retracted"):
        gym.make("ToeWalker-v1", retracted=("heel",))


def test_none_heights_retract_for_one_stance():
    env = gym.make("ToeWalker-v1")
    _, info = env.reset(seed=0, options={"heights": {"toe": None, "arch": None}})
    assert info["toe_height"] == math.inf and info["arch_height"] == math.inf
    _, _, _, _, info = env.step(np.array([0.0, 0.0], np.float32))
    assert info["contacts"] == ()  # the first stance had both pins retracted


def test_mid_stance_decision_observes_mid_stance_and_counts_strikes():
    from toe_env.analytic import AnalyticWalker
    env = gym.make("ToeWalkerPlanar-v1", decision="mid_stance", init_noise=0.0, push_prob=0.0)
    obs, info = env.reset(seed=3)
    theta_mid = env.unwrapped.mid_stance_theta  # the gait's theta halfway through its step
    assert obs[0] == pytest.approx(theta_mid, abs=1e-6)
    # the same rollout by hand: the action taken at mid-stance sets the landing foot
    u = env.unwrapped
    walker = AnalyticWalker(u.params, info["slope"])
    state = u.plant.state.copy()  # the start of the stance now simulated
    from toe_env.analytic import FootHeights
    heights = FootHeights(toe=info["toe_height"])
    lo, hi = u.params.toe_height_range()
    total = 0
    for a in (-0.3, -0.2, 0.1, 1.0, -0.25, 0.0):
        res = walker.step(state, heights, theta_mid=theta_mid)
        assert obs[0] == pytest.approx(theta_mid, abs=1e-6)
        np.testing.assert_allclose(obs[:4], res.mid_state[[0, 1, 3, 4]], rtol=1e-6, atol=1e-6)
        obs, r, term, _trunc, info = env.step(np.array([a], np.float32))
        total += r
        assert info["step_time"] == pytest.approx(res.duration)
        if term:
            break
        state = res.state
        heights = FootHeights(toe=lo + 0.5 * (a + 1) * (hi - lo))
    assert total >= 1


def test_mid_stance_decision_is_deterministic_and_checks():
    from gymnasium.utils.env_checker import check_env
    for env_id in ("ToeWalkerPlanar-v1", "ToeWalker-v1"):
        check_env(gym.make(env_id, decision="mid_stance").unwrapped, skip_render_check=True)
    runs = []
    for _ in range(2):
        env = gym.make("ToeWalkerPlanar-v1", decision="mid_stance", init_noise=0.01, push_prob=0.3)
        obs, _ = env.reset(seed=7)
        seq = [obs]
        for i in range(30):
            obs, _r, term, trunc, _ = env.step(np.array([np.sin(i)], np.float32))
            seq.append(obs)
            if term or trunc:
                obs, _ = env.reset()
        runs.append(np.array(seq))
    np.testing.assert_array_equal(runs[0], runs[1])
    with pytest.raises(ValueError, match="decision"):
        gym.make("ToeWalker-v1", decision="later")
