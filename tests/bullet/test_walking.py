"""Physics of the treadmill walker: the belt's drag, Galilean invariance, pins, the walk.

The walking counts are measured values (docs/bullet.md): the gait is chaotic-sensitive,
so they hold for this pybullet version (3.2.7) and these exact parameters.
"""

import numpy as np
import pytest

from toe_env.bullet.params import SimParams, TreadmillParams
from toe_env.bullet.sim import BulletSim
from toe_env.bullet.treadmill import Treadmill
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.envs.treadmill_walker import TreadmillWalkerEnv

pytestmark = pytest.mark.bullet

TUNED_STEPS = 33  # measured: then it leaves the 1.6 m belt at the front
RETRACTED_STEPS = 1  # measured: then no heel strike within 1.5 s


@pytest.mark.parametrize("slope_deg", [0.0, 5.5])
def test_belt_drags_a_resting_box_as_friction_predicts(slope_deg):
    sim = BulletSim(SimParams(slope_deg=slope_deg))
    try:
        tm = Treadmill(sim)
        c = sim.client
        half = [0.03, 0.03, 0.01]
        col = c.createCollisionShape(c.GEOM_BOX, halfExtents=half)
        box = c.createMultiBody(0.2, col, basePosition=[0, 0, half[2]])
        mu_box = 0.5
        c.changeDynamics(box, -1, lateralFriction=mu_box, linearDamping=0, angularDamping=0,
                         restitution=0)
        for _ in range(50):  # settle at rest
            sim.step()
        c.resetBaseVelocity(box, [0, 0, 0], [0, 0, 0])
        tm.set_speed(1.0)
        t = 0.05
        for _ in range(int(round(t / sim.params.time_step))):
            sim.step()
            tm.update()
        v = c.getBaseVelocity(box)[0][0]
        g = sim.params.gravity
        a = np.radians(slope_deg)
        mu = mu_box * tm.params.friction  # PyBullet multiplies the two coefficients
        expected = (-mu * g * np.cos(a) + g * np.sin(a)) * t  # still slipping at t
        assert v == pytest.approx(expected, rel=0.05)
    finally:
        sim.close()


def _walk(belt_speed, n, pins=TUNED_PINS, mode="fixed", treadmill=None):
    w = TreadmillWalk(treadmill=treadmill, belt_mode=mode)
    try:
        w.reset(TUNED_LAUNCH, belt_speed=belt_speed, stance_pins=pins, swing_pins=pins)
        out = []
        for _ in range(n):
            if pins is not None:
                w.command_swing_pins(*pins)
            r = w.step()
            out.append(r)
            if r.event == "fall":
                break
        return out, w
    finally:
        w.close()


def test_moving_belt_matches_fixed_slope_seen_from_the_belt():
    """A constant-speed belt is an inertial frame: the first 6 steps' times agree to
    within 2 % and their lengths (measured on the belt) to within 3 mm."""
    tp = TreadmillParams(length=6.0, wrap_distance=2.0)
    moving, _ = _walk(0.3, 6, treadmill=tp)
    fixed, _ = _walk(0.0, 6, treadmill=tp)
    assert all(r.event == "heel_strike" for r in moving + fixed)
    for a, b in zip(moving, fixed):
        assert a.stance == b.stance
        assert a.step_time == pytest.approx(b.step_time, rel=0.02)
        assert a.step_length == pytest.approx(b.step_length, abs=3e-3)


def test_pins_hold_their_height_in_stance():
    w = TreadmillWalk(belt_mode="fixed")
    try:
        w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS, swing_pins=TUNED_PINS)
        worst = 0.0
        samples = 0
        for _ in range(6):
            w.command_swing_pins(*TUNED_PINS)
            st = w.stance
            held = None

            def watch():
                nonlocal worst, held, samples
                if not w._touch[st]:
                    held = None  # in the air (stance foot rocking up): pins may move
                else:
                    h = np.array(w.walker.pin_heights(st))
                    if held is None:
                        held = h
                    worst = max(worst, float(np.max(np.abs(h - held))))
                    samples += 1

            r = w.step(watch, 1)
            assert r.event == "heel_strike"
        assert samples > 500
        assert worst < 1e-4  # 0.1 mm
    finally:
        w.close()


def test_tuned_pins_walk_at_least_20_steps_on_the_treadmill():
    env = TreadmillWalkerEnv()  # 5.5 deg, belt matched to the walker, tuned launch
    try:
        env.reset(seed=0)
        travel = env._travel
        action = 2.0 * np.asarray(TUNED_PINS) / travel - 1.0
        steps = 0
        contacts = set()
        for _ in range(50):
            obs, r, term, trunc, info = env.step(action)
            contacts |= set(info["contacts"])
            if term:
                break
            steps += 1
        assert steps >= 20
        assert steps == TUNED_STEPS
        assert "toe" in contacts  # the pins really touch
    finally:
        env.close()


def test_retracted_pins_walk_fewer_steps():
    out, _ = _walk(TUNED_BELT_SPEED, 50, pins=None, mode="match")
    steps = sum(r.event == "heel_strike" for r in out)
    assert steps == RETRACTED_STEPS
    assert steps < 20
    assert out[-1].event == "fall"
