"""What agents read from either env: its plant's ``slope`` and ``decision`` and its
interface's ``observation_structure`` (``env.unwrapped.plant``, ``env.unwrapped.interface``),
never ``_slope`` or hand-counted observation indices."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from agents.policies.base import PolicyError
from agents.policies.fixed import SlopeScheduledHeights

BINS: list[tuple[float, float, float | None, float | None]] = [  # [rad, rad, m, m]
    (-0.1, 0.008, 0.005, 0.004), (0.008, 0.3, 0.015, 0.012)]


def _schedule_action(env, slope_option: dict) -> np.ndarray:
    policy = SlopeScheduledHeights(BINS)
    obs, info = env.reset(seed=0, options=slope_option)
    policy.reset(env)
    return policy.act(obs, info)


def test_per_slope_heights_follow_the_analytic_envs_slope():
    # (slopes outside the 3D gait family's range: the deviation observation needs a gait
    # there, so the absolute one)
    env = gym.make("toe_env:ToeWalkerToeOnly-v1", observation="absolute")
    low = _schedule_action(env, {"slope": 0.005})
    high = _schedule_action(env, {"slope": 0.02})
    policy = SlopeScheduledHeights(BINS)
    for slope, action in ((0.005, low), (0.02, high)):
        policy.pick(slope).reset(env)
        np.testing.assert_array_equal(action, policy.pick(slope).act(None, {}))
    assert not np.array_equal(low, high)


def test_an_env_without_a_slope_is_an_error_not_slope_zero():
    """Per-slope heights on an env that does not tell its slope (no plant) must fail
    loudly, naming it (they used to read 0.0 and pick the first bin)."""

    class NoSlope(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
        action_space = gym.spaces.Box(-1.0, 1.0, (2,))

        def height_ranges(self):
            return (0.0, 0.06), (0.0, 0.05)

    with pytest.raises(PolicyError, match="no plant"):
        SlopeScheduledHeights(BINS).reset(NoSlope())


def test_both_plants_declare_their_decision_point():
    """``plant.decision`` is where the action is taken, on either env: the analytic
    plant's is its argument, the treadmill's always the heel strike."""
    for decision in ("strike", "mid_stance"):
        env = gym.make("toe_env:ToeWalkerPlanar-v1", decision=decision)
        assert env.unwrapped.plant.decision == decision
    treadmill_plant = pytest.importorskip("toe_env.envs.treadmill_plant")
    assert treadmill_plant.TreadmillPlant.decision == "strike"


def _treadmill_has_slope() -> bool:
    try:
        from toe_env.envs.treadmill_walker import TreadmillWalkerEnv
    except ImportError:  # (no pybullet)
        return False
    return isinstance(getattr(TreadmillWalkerEnv, "slope", None), property)


@pytest.mark.skipif(not _treadmill_has_slope(),
                    reason="needs pybullet and TreadmillWalkerEnv.slope (wired on the "
                           "treadmill env's branch)")
def test_per_slope_heights_follow_the_treadmill_envs_slope():
    env = gym.make("toe_env:TreadmillWalker-v1")
    try:
        actions = {}
        for deg in (0.3, 5.5):  # 0.005 rad and 0.096 rad: one per bin
            actions[deg] = _schedule_action(env, {"slope": math.radians(deg)})
            assert env.unwrapped.plant.slope == pytest.approx(math.radians(deg))
        policy = SlopeScheduledHeights(BINS)
        for deg, action in actions.items():
            fixed = policy.pick(math.radians(deg))
            fixed.reset(env)
            np.testing.assert_array_equal(action, fixed.act(None, {}))
        assert not np.array_equal(actions[0.3], actions[5.5])
    finally:
        env.close()
