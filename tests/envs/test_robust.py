"""``ToeWalkerRobust-v1`` and the robustness options (toe_env/envs/robustness.py): the
walker's lengths and slope drawn per episode from the env's seed and named in ``info``,
the servo's rate bound and tracking error, the sensors' noise and delay; each option
refuses bad values by name and is off by default."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import toe_env
from toe_env.analytic import FootHeights
from toe_env.envs.robustness import Servo
from toe_env.tasks import task

ROBUST = "ToeWalkerRobust-v1"
TOE_ONLY = "ToeWalkerToeOnly-v1"


def _drawn(env_id: str, seed: int) -> tuple[dict, float]:
    env = gym.make(env_id)
    try:
        _, info = env.reset(seed=seed)
        return info["walker_params"], info["true_slope"]
    finally:
        env.close()


def test_the_id_is_registered_and_passes_the_checker():
    assert ROBUST in toe_env.ANALYTIC_ENV_IDS
    spec = task(ROBUST)
    assert spec.decision == "mid_stance" and spec.plant["use_arch"] is False
    assert spec.version_history[0].startswith("v1: first registered")
    assert spec.settings_why
    env = gym.make(f"toe_env:{ROBUST}")
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert env.unwrapped.observation == "sensed"
    finally:
        env.close()


def test_seeds_draw_different_walkers_and_the_same_seed_the_same():
    p0, s0 = _drawn(ROBUST, 0)
    p1, s1 = _drawn(ROBUST, 1)
    assert p0 != p1 and s0 != s1
    assert _drawn(ROBUST, 0) == (p0, s0)
    nominal = task(ROBUST).plant["params_error"]
    for field, half_width in nominal.items():
        for p in (p0, p1):
            assert abs(p[field] - getattr(toe_env.envs.toe_walker.AnalyticWalkerParams(),
                                          field)) <= half_width


def test_info_names_the_drawn_walker_at_reset_and_step():
    env = gym.make(ROBUST)
    try:
        _, info = env.reset(seed=3)
        plant = env.unwrapped.plant
        drawn = {f: getattr(plant.true_params, f) for f in ("l", "k", "l_fx", "w")}
        assert info["walker_params"] == drawn
        assert info["true_slope"] == plant.true_slope != plant.slope == info["slope"]
        assert plant.walker.params == plant.true_params != plant.params
        assert plant.walker.slope == plant.true_slope
        _, _, _, _, step_info = env.step(np.zeros(1, dtype=np.float32))
        assert step_info["walker_params"] == drawn
        assert step_info["true_slope"] == info["true_slope"]
    finally:
        env.close()


def test_off_by_default_the_walker_is_the_nominal_one():
    p, s = _drawn(TOE_ONLY, 0)
    env = gym.make(TOE_ONLY)
    try:
        _, info = env.reset(seed=0)
        plant = env.unwrapped.plant
        assert plant.true_params is plant.params and info["true_slope"] == info["slope"]
        assert plant.reading.noise is None
    finally:
        env.close()


@pytest.mark.parametrize("name, value", [
    ("params_error", {"m_h": 0.1}),
    ("params_error", {"k": -0.01}),
    ("params_error", {"l": float("nan")}),
    ("params_error", {"l": 2.0}),  # draws legs of length <= 0
    ("params_error", [0.01]),
    ("slope_error", -0.001),
    ("slope_error", 0.6),
    ("slope_error", True),
    ("servo_rate", 0.0),
    ("servo_rate", float("inf")),
    ("servo_error", -1e-4),
    ("sensor_noise", -0.001),
    ("sensor_noise", (0.001, 0.001)),
    ("sensor_noise", "x"),
    ("sensor_delay", -1),
    ("sensor_delay", 0.5),
    ("sensor_delay", True),
])
def test_bad_values_are_refused_by_name(name, value):
    with pytest.raises(ValueError, match=name):
        gym.make(TOE_ONLY, **{name: value})


def test_the_servo_rate_bounds_the_height_reached_per_decision():
    rate = 0.01  # [m/s]
    env = gym.make(TOE_ONLY, servo_rate=rate)
    try:
        env.reset(seed=0)
        feet = [env.unwrapped.plant.heights.toe] * 2  # (both feet start on init_heights)
        limited = 0
        for i in range(6):
            action = np.full(1, 1.0 if i % 2 == 0 else -1.0, dtype=np.float32)
            _, _, terminated, _, info = env.step(action)
            if terminated:
                break
            # the servo moves from the decision to the landing, within the stance walked
            assert abs(info["toe_height"] - feet[i % 2]) <= rate * info["step_time"] + 1e-12
            limited += abs(info["toe_height"] - info["toe_command"]) > 1e-4
            feet[i % 2] = info["toe_height"]
        assert limited >= 2
    finally:
        env.close()


def test_the_servo_reaches_the_command_plus_its_error_within_its_rate():
    rng = np.random.default_rng(0)
    ranges = ((0.0, 0.06), (0.0, 0.05))
    free = Servo(rate=None, error=0.0).reach(FootHeights(0.01, None), FootHeights(0.03, None),
                                             0.1, ranges, rng)
    assert free == FootHeights(0.03, None)
    noisy = [Servo(rate=None, error=1e-4).reach(FootHeights(0.01, None),
                                                FootHeights(0.03, None), 0.1, ranges, rng).toe
             for _ in range(200)]
    assert 5e-5 < float(np.std(noisy)) < 2e-4 and abs(float(np.mean(noisy)) - 0.03) < 5e-5
    slow = Servo(rate=0.05, error=0.0).reach(FootHeights(0.01, None), FootHeights(0.03, None),
                                             0.1, ranges, rng)
    assert slow.toe == pytest.approx(0.015)


def test_the_delay_returns_the_previous_decisions_sensed_observation():
    kw = dict(observation="sensed")
    now, late = gym.make(TOE_ONLY, **kw), gym.make(TOE_ONLY, sensor_delay=1, **kw)
    try:
        o_now, _ = now.reset(seed=5)
        o_late, _ = late.reset(seed=5)
        np.testing.assert_array_equal(o_late, o_now)  # (no earlier reading at the start)
        previous = o_now
        a = np.zeros(1, dtype=np.float32)
        for _ in range(4):
            o_now, _, t_now, _, _ = now.step(a)
            o_late, _, t_late, _, _ = late.step(a)
            assert not (t_now or t_late)
            np.testing.assert_array_equal(o_late, previous)
            assert not np.array_equal(o_late, o_now)
            previous = o_now
    finally:
        now.close()
        late.close()


def test_sensor_noise_is_added_to_the_readings_and_seeded():
    kw = dict(observation="sensed")
    clean = gym.make(TOE_ONLY, **kw)
    noisy = gym.make(TOE_ONLY, sensor_noise=0.001, **kw)
    try:
        o_clean, _ = clean.reset(seed=2)
        o_noisy, _ = noisy.reset(seed=2)
        n = len(noisy.unwrapped.config.idx)
        d = (o_noisy - o_clean)[:n]
        assert np.all(d != 0) and np.all(np.abs(d) < 0.01)
        np.testing.assert_array_equal(o_noisy[n:], o_clean[n:])  # (heights, slope)
        again, _ = noisy.reset(seed=2)
        np.testing.assert_array_equal(again, o_noisy)
    finally:
        clean.close()
        noisy.close()


def test_the_sensed_angles_are_measured_against_the_true_slope():
    env = gym.make(TOE_ONLY, observation="sensed", slope_error=0.002)
    try:
        obs, _ = env.reset(seed=4)
        u = env.unwrapped
        leg_pitch = float(obs[u.observation_structure["leg_pitch"]][0])
        truth = u.interface.sensed_state(u.plant.decision_state, u.plant.true_slope)[0]
        assert leg_pitch == pytest.approx(truth, abs=1e-6)
        assert u.plant.true_slope != u.slope
        state, _, slope = u.interface.decode(obs, slope=u.plant.true_slope)
        assert slope == u.plant.true_slope
        assert state[0] == pytest.approx(u.plant.decision_state[0], abs=1e-5)
    finally:
        env.close()
