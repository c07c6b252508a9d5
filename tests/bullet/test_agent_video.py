"""Frames within walking steps of the env (the plant's frame_observer) and the policy GIF maker."""

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401
from agents.bullet_video import record

pytestmark = pytest.mark.bullet


class _Constant:
    """A policy with the agents' Policy interface: the same pins every step."""

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)
        self.resets = 0

    def reset(self, env):
        self.resets += 1

    def act(self, obs, info):
        return self.action


def test_frame_observer_is_called_every_frame_every_physics_steps():
    env = gym.make("TreadmillWalker-v1")
    try:
        env.reset(seed=0)
        base = env.unwrapped.plant
        calls = []
        base.frame_every = 5
        base.frame_observer = lambda: calls.append(base.walk.time)
        _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert not terminated
        dt = base.walk.dt
        assert len(calls) == pytest.approx(info["step_time"] / (5 * dt), abs=1.5)
        assert np.allclose(np.diff(calls), 5 * dt)
        base.frame_observer = None
        env.step(np.zeros(2, dtype=np.float32))
        assert len(calls) == pytest.approx(info["step_time"] / (5 * dt), abs=1.5)
    finally:
        env.close()


def test_record_gives_side_and_front_frames_at_the_frame_rate():
    env = gym.make("TreadmillWalker-v1")
    pol = _Constant([-1.0, 1.0])
    try:
        frames, steps, end = record(env, pol, seed=0, max_steps=2, fps=20.0, size=(64, 48))
        t = env.unwrapped.plant.walk.time
    finally:
        env.close()
    assert pol.resets == 1
    assert steps + (end != "step_limit") >= 1
    assert frames[0].shape == (48, 128, 3)
    assert len(frames) == pytest.approx(1 + t * 20.0, abs=1.5)
    assert len({f.tobytes() for f in frames}) > 2  # the walker moves
