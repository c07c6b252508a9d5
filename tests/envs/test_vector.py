"""The env under vector envs, SB3 and a fresh interpreter."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import toe_env


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode):
    envs = gym.make_vec("ToeWalkerToeOnly-v1", num_envs=2, vectorization_mode=mode)
    try:
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, 8) and obs.dtype == np.float32
        for _ in range(6):  # the 3D walker falls within two steps: autoreset is exercised
            obs, r, _term, _trunc, _info = envs.step(envs.action_space.sample())
            assert obs.shape == (2, 8) and np.all(np.isfinite(obs))
            assert r.shape == (2,)
    finally:
        envs.close()


@pytest.mark.parametrize("vec_cls", [DummyVecEnv, SubprocVecEnv])
def test_sb3_vec_envs(vec_cls):
    # "toe_env:" imports the package in each worker (forkserver/spawn start fresh).
    venv = make_vec_env("toe_env:ToeWalker-v1", n_envs=2, seed=0, vec_env_cls=vec_cls)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 9)
        for _ in range(6):
            obs, _r, _done, infos = venv.step(np.stack([venv.action_space.sample() for _ in range(2)]))
            assert np.all(np.isfinite(obs)) and len(infos) == 2
    finally:
        venv.close()


def test_ppo_trains():
    env = gym.make("ToeWalkerPlanar-v1")
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=16, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)


def test_make_in_fresh_interpreter_without_import():
    code = ("import gymnasium as gym, sys\n"
            "env = gym.make('toe_env:ToeWalker-v1')\n"
            "obs, info = env.reset(seed=0)\n"
            "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
            "assert obs.shape == (9,)\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_every_id_listed():
    assert set(toe_env.ANALYTIC_ENV_IDS) <= set(toe_env.ENV_IDS)


@pytest.mark.parametrize("context", ["spawn", "fork"])
def test_nan_action_in_an_async_vector_env_reaches_the_parent_as_the_envs_error(context):
    """Issue 27: a NaN action in a vector env. Gymnasium's AsyncVectorEnv sends the worker's
    exception to the parent, which re-raises it: the env's ValueError naming the action
    (SB3's SubprocVecEnv does not: its worker dies and the parent reads a bare EOFError)."""
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("toe_env:ToeWalkerPlanar-v1")] * 2,
                                     context=context)
    try:
        envs.reset(seed=0)
        with pytest.raises(ValueError, match=r"action must be finite real numbers, got \[nan\]"):
            envs.step(np.array([[np.nan], [0.0]], dtype=np.float32))
    finally:
        envs.close(terminate=True)
