"""The TreadmillWalker env: API checks, determinism, errors, vector envs, leaks."""

import os
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pybullet
import pytest

import toe_env
from toe_env.envs.treadmill_walker import OBS_NAMES, TreadmillWalkerEnv
from toe_env.envs.vocabulary import WALKING

pytestmark = pytest.mark.bullet

ENV_ID = "TreadmillWalker-v1"


def test_registered():
    assert ENV_ID in toe_env.BULLET_ENV_IDS


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(ENV_ID)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            # The render check would open the GUI ("human"): no display here. rgb_array is
            # checked below with Gymnasium's own render checker.
            check_env(env.unwrapped, skip_render_check=True)
            sb3_check_env(env.unwrapped, warn=True)
    finally:
        env.close()


def test_rgb_array_render():
    from gymnasium.utils.passive_env_checker import env_render_passive_checker

    env = gym.make(ENV_ID, render_mode="rgb_array", width=160, height=120)
    try:
        env.reset(seed=0)
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        assert frame.std() > 5  # not blank
        env_render_passive_checker(env.unwrapped)
    finally:
        env.close()
    assert "rgb_array" in TreadmillWalkerEnv.metadata["render_modes"]
    assert "human" in TreadmillWalkerEnv.metadata["render_modes"]
    assert TreadmillWalkerEnv.metadata["render_fps"] > 0


def test_human_mode_without_a_display_runs_headless_and_passes_check_env(monkeypatch):
    """No display: the human mode makes a headless client (PyBullet's GUI would end the
    process), its render() warns once and returns None, and Gymnasium's check_env, which
    makes the env in every render mode, passes on every id's env."""
    from gymnasium.utils.env_checker import check_env

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = TreadmillWalkerEnv(render_mode="human")
    try:
        assert not env.config.gui
        with pytest.warns(UserWarning, match="without a display"):
            env.reset(seed=0)  # (the human mode renders at each reset and step)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert env.render() is None  # (once)
    finally:
        env.close()
    for env_id in toe_env.ENV_IDS:
        env = gym.make(env_id)
        try:
            check_env(env.unwrapped)
        finally:
            env.close()


def rollout(seed, n=6, **kw):
    env = gym.make(ENV_ID, **kw)
    try:
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        infos = []
        for _ in range(n):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out.append(obs)
            infos.append(info)
            assert np.all(np.isfinite(obs))
            assert env.observation_space.contains(obs)
            parts = sum(v for k, v in info.items() if k.startswith("reward_"))
            assert parts == pytest.approx(r)
            for key in ("step_time", "step_length", "speed", "toe_height", "arch_height",
                        "contacts", "fall_reason"):
                assert key in info
            assert isinstance(info["contacts"], tuple)
            assert all(isinstance(c, str) for c in info["contacts"])
            if term or trunc:
                assert (info["fall_reason"] != WALKING) == term
                break
            assert info["fall_reason"] == WALKING
        return np.array(out), infos
    finally:
        env.close()


def test_same_seed_same_rollout_and_reward_parts():
    kw = {"slope_range_deg": 1.0, "belt_speed_range": 0.05, "mass_range": 0.1,
          "friction_range": 0.1, "launch_noise": 0.05, "reward": "speed"}
    a, ia = rollout(3, **kw)
    b, _ = rollout(3, **kw)
    np.testing.assert_array_equal(a, b)
    c, _ = rollout(4, **kw)
    assert a[0][22] != c[0][22]  # a different seed draws a different slope
    assert "reward_speed" in ia[0] and "reward_alive" in ia[0]


def test_observation_layout():
    assert len(OBS_NAMES) == 23
    env = TreadmillWalkerEnv()
    try:
        obs, _ = env.reset(seed=0, options={"slope": np.radians(3.0)})
        assert obs[OBS_NAMES.index("slope")] == pytest.approx(np.radians(3.0), rel=1e-6)
        assert obs[OBS_NAMES.index("stance_side")] == 1.0
        assert np.all(np.isfinite(env.observation_space.low))
        assert np.all(np.isfinite(env.observation_space.high))
    finally:
        env.close()


def test_bad_actions_and_arguments():
    env = TreadmillWalkerEnv()
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(3))
        with pytest.raises(ValueError, match="finite"):
            env.step(np.array([np.nan, 0.0]))
        with pytest.raises(ValueError, match="unknown reset options"):
            env.reset(options={"slope_deg": 1.0})
    finally:
        env.close()
    with pytest.raises(ValueError, match="reward"):
        TreadmillWalkerEnv(reward="distance")
    with pytest.raises(ValueError, match="mass_range"):
        TreadmillWalkerEnv(mass_range=float("nan"))
    with pytest.raises(ValueError, match="thigh_length"):
        TreadmillWalkerEnv(walker_params={"thigh_length": 5.0})


def test_close_twice_and_pickle():
    env = TreadmillWalkerEnv(slope_deg=5.0)
    env.reset(seed=1)
    clone = pickle.loads(pickle.dumps(env))
    try:
        assert clone.slope_deg == 5.0
        obs, _ = clone.reset(seed=1)
        assert np.all(np.isfinite(obs))
    finally:
        clone.close()
    env.close()
    env.close()


@pytest.mark.slow
def test_subproc_vec_env_two_workers():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("toe_env:" + ENV_ID, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={"start_method": "spawn"})
    try:
        obs = venv.reset()
        assert obs.shape == (2, 23)
        for _ in range(3):
            obs, _, _, _ = venv.step(np.zeros((2, 2), dtype=np.float32))
            assert np.all(np.isfinite(obs))
    finally:
        venv.close()


def _open_fds():
    return len(os.listdir("/proc/self/fd"))


def test_two_hundred_envs_leak_no_clients():
    env = TreadmillWalkerEnv()
    env.close()
    fds = _open_fds()
    ids = []
    for _ in range(200):
        env = TreadmillWalkerEnv()
        cid = env.walk.sim.client_id
        ids.append(cid)
        env.close()
        assert pybullet.getConnectionInfo(physicsClientId=cid)["isConnected"] == 0
    assert _open_fds() <= fds
    # disconnected ids are reused: no growing pile of clients
    assert max(ids) < 16
