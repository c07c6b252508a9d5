"""``observation="sensed"``: what the robot's own sensors give (docs/env.md, "What a robot
senses"): the stance leg's IMU angles to gravity, the hip encoder, the gyro rates, the pin
heights it set, and the slope only with ``observe_slope``."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401
from toe_env.analytic import dynamics as dyn
from toe_env.envs.toe_walker import OBS_UNITS

PLANAR = "ToeWalkerPlanar-v1"


@pytest.mark.parametrize("env_id, observe_slope, names", [
    (PLANAR, True, ["leg_pitch", "hip_angle", "leg_pitch_rate", "hip_rate", "toe_height",
                    "slope"]),
    (PLANAR, False, ["leg_pitch", "hip_angle", "leg_pitch_rate", "hip_rate", "toe_height"]),
    ("ToeWalker-v1", False, ["leg_pitch", "hip_angle", "leg_roll", "leg_pitch_rate",
                             "hip_rate", "leg_roll_rate", "toe_height", "arch_height"]),
])
def test_entries_with_and_without_slope(env_id, observe_slope, names):
    env = gym.make(env_id, observation="sensed", observe_slope=observe_slope)
    u = env.unwrapped
    assert list(u.observation_structure) == names
    assert all(n in OBS_UNITS for n in names)
    assert env.observation_space.shape == (len(names),)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (len(names),) and obs.dtype == np.float32
    if observe_slope:
        assert obs[u.observation_structure["slope"]][0] == pytest.approx(u.slope, rel=1e-6)
    env.close()


def test_planar_readings_are_the_state_seen_from_gravity():
    """Sensed and absolute twins (same seed, same course): pitch = theta - slope, the hip
    angle and the rates are the state's."""
    kw = dict(slope_course="piecewise:3", init_noise=0.005, push_prob=0.2, push_std=0.02)
    sensed = gym.make(PLANAR, observation="sensed", **kw)
    absolute = gym.make(PLANAR, observation="absolute", **kw)
    o_s, _ = sensed.reset(seed=5)
    o_a, info = absolute.reset(seed=5)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(60):
        assert o_s[0] == pytest.approx(o_a[0] - info["slope"], abs=1e-6)
        assert o_s[1:] == pytest.approx(o_a[1:], abs=1e-6)
        a = rng.uniform(0.3, 1.0, size=1).astype(np.float32)
        o_s, _, t_s, _, _ = sensed.step(a)
        o_a, _, t_a, _, info = absolute.step(a)
        assert t_s == t_a
        seen += 1
        if t_s:
            o_s, _ = sensed.reset()
            o_a, info = absolute.reset()
    assert seen == 60
    sensed.close()
    absolute.close()


def test_3d_readings_match_the_leg_axis_in_the_world():
    """The 3D pitch and roll are the angles of the leg axis (foot to hip, from the
    physics' own hip kinematics with k = 0) rotated into the world frame."""
    env = gym.make("ToeWalker-v1", observation="sensed", initial_state="paper",
                   action_mode="absolute", init_noise=0.0)
    u = env.unwrapped
    rng = np.random.default_rng(1)
    for _ in range(20):
        gamma = float(rng.uniform(-0.3, 0.3))
        state = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.uniform(-3, 3, 3)])
        env.reset(seed=0, options={"slope": gamma})
        par = dyn.model_array(u.params, gamma)
        par[dyn.P_K] = 0.0
        r, _ = dyn.hip_state(state, par, np.zeros(3))
        d = r / np.linalg.norm(r)
        c, s = math.cos(gamma), math.sin(gamma)
        world = np.array([d[0] * c + d[2] * s, d[1], -d[0] * s + d[2] * c])
        got = u.sensed_state(state)
        assert got[0] == pytest.approx(math.atan2(-world[0], world[2]), abs=1e-12)
        assert got[2] == pytest.approx(math.asin(world[1]), abs=1e-12)
        assert got[1] == state[1] and list(got[3:]) == list(state[3:])
        # without roll, the pitch is theta - slope, as in the planar model
        flat = u.sensed_state(np.array([state[0], state[1], 0.0, *state[3:]]))
        assert flat[0] == pytest.approx(state[0] - gamma, abs=1e-12) and flat[2] == 0.0
    env.close()


def test_bounds_hold_on_falls_and_walks():
    env = gym.make(PLANAR, observation="sensed", slope_course="piecewise:5",
                   init_noise=0.02, push_prob=0.3, push_std=0.1)
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(2)
    for _ in range(200):
        assert space.contains(obs), obs
        obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, size=1).astype(np.float32))
        if term or trunc:
            assert space.contains(obs), obs
            obs, _ = env.reset()
    env.close()


def test_bad_observation_names_choices():
    with pytest.raises(ValueError, match="observation must be one of"):
        gym.make(PLANAR, observation="imu")


def test_agent_trained_sensed_without_slope_evaluates_on_its_own_observation(tmp_path):
    """A PPO run trained on the sensed observation without the slope (5 entries, with
    VecNormalize) loads and is evaluated on an env with that observation, on the held-out
    course: its VecNormalize checks the spaces against such an env, not the id's default."""
    from agents.conditions import evaluation_set
    from agents.evaluate import run_policy
    from agents.policies.sb3 import SB3Policy
    from agents.train import train

    run = tmp_path / "ppo"
    train(PLANAR, "ppo", run_dir=run, n_timesteps=64, n_envs=1, progress=False,
          extra_env_kwargs={"observation": "sensed", "observe_slope": False,
                            "slope_course": "piecewise:3"})
    pol = SB3Policy(run)
    assert pol.vec_normalize is not None
    assert pol.trained_interface == {"observation": "sensed", "observe_slope": False}
    eps = run_policy(PLANAR, pol, evaluation_set(PLANAR, n_per_bin=1, course=True))
    assert len(eps) == 5 and all(e.steps >= 0 for e in eps)
