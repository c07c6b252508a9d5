"""Physics of the treadmill walker: the belt's drag, Galilean invariance, pins, the walk.

The walks' statistics are in docs/bullet.md; the tests here check what holds for every
walk (the belt's edges, the pins' hold, Galilean invariance), not one launch's count.
"""

import numpy as np
import pytest

from toe_env.bullet.params import PRECISE_SIM, SimParams, TreadmillParams
from toe_env.bullet.sim import BulletSim
from toe_env.bullet.treadmill import Treadmill
from toe_env.bullet.trials import walk_trials
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchNoise

pytestmark = pytest.mark.bullet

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


def test_belt_law_accelerates_at_most_max_acceleration():
    sim = BulletSim()
    try:
        tm = Treadmill(sim)
        p = tm.params
        tm.reset(0.2)
        tm.start_control(1.0)
        speeds = [tm.speed]
        for _ in range(50):  # walker far ahead and running away: beyond the bound
            tm.control(0.7, 1.0)
            speeds.append(tm.speed)
        dv = np.diff(speeds)
        assert dv == pytest.approx(p.max_acceleration * p.control_period, rel=1e-12)
        for _ in range(2000):
            tm.control(0.7, 1.0)
        assert tm.speed == pytest.approx(p.max_speed)  # and the speed bound
        # the belt's motor really runs the belt at the commanded speed
        for _ in range(int(round(0.1 / sim.params.time_step))):
            sim.step()
            tm.update()
        v = sim.get_joint_states(tm.uid, [tm.slide])[0][1]
        assert -v == pytest.approx(tm.speed, rel=1e-3)
    finally:
        sim.close()


def test_belt_law_centres_a_swaying_walker_and_takes_its_speed():
    """A walker moving at 0.35 m/s over the belt, swaying +-0.1 m/s at 3 Hz, launched
    0.3 m ahead of the centre on a belt at 0.1 m/s: it never leaves the 1.6 m belt, comes
    back to the centre, and the belt ends at the walker's mean speed."""
    sim = BulletSim()
    try:
        tm = Treadmill(sim)
        p = tm.params
        tm.reset(0.1)
        x, t, v_mean = 0.3, 0.0, 0.35
        worst = 0.0
        tm.start_control(v_mean - tm.speed)
        for _ in range(int(40 / p.control_period)):
            v_rel = v_mean + 0.1 * np.sin(2 * np.pi * 3.0 * t)
            x += (v_rel - tm.speed) * p.control_period
            t += p.control_period
            tm.control(x, v_rel - tm.speed)
            worst = max(worst, abs(x))
        assert worst < p.length / 2
        assert abs(x) < 0.01
        assert tm.speed == pytest.approx(v_mean, abs=0.03)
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
    for a, b in zip(moving, fixed, strict=True):
        assert a.stance == b.stance
        assert a.step_time == pytest.approx(b.step_time, rel=0.02)
        assert a.step_length == pytest.approx(b.step_length, abs=3e-3)


@pytest.mark.parametrize("sim,tolerance", [(SimParams(), 8e-4), (PRECISE_SIM, 1.5e-4)],
                         ids=["default", "precise"])
def test_pins_hold_their_height_in_stance(sim, tolerance):
    """A held pin drifts less than 0.8 mm over a stance at the default 2 ms / 50 solver
    iterations (measured 0.64 mm with the tuned walk, whose flush pins bear weight in
    nearly every step; 0.36 mm with the walk before it), less than 0.15 mm at 1 ms / 150
    (measured 0.115 mm; the cost of the speed-up, docs/bullet.md)."""
    w = TreadmillWalk(sim=sim, belt_mode="fixed")
    try:
        w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS, swing_pins=TUNED_PINS)
        worst = 0.0
        samples = 0
        for _ in range(6):
            w.command_swing_pins(*TUNED_PINS)
            st = w.stance
            held = None

            def watch(st=st):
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
        assert worst < tolerance
    finally:
        w.close()


@pytest.mark.slow
def test_no_walk_ends_by_leaving_the_belt_at_front_or_back():
    """Under the belt-speed law, from the tuned launch and three noisy hand launches on the
    1.6 m belt: each walk ends by a fall or the step limit, never off the belt's front or
    back, and the pins really touch."""
    walk = TreadmillWalk(belt_mode="match")
    try:
        launches = [TUNED_LAUNCH, *LaunchNoise().launches(TUNED_LAUNCH, 3, seed=0)]
        out = walk_trials(walk, launches, TUNED_PINS, 60, TUNED_BELT_SPEED)
        assert all(o.end not in ("off_belt_front", "off_belt_back") for o in out), out
        assert max(o.steps for o in out) >= 10
        walk.rebuild()
        walk.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
                   swing_pins=TUNED_PINS)
        assert any("toe_pin" in c for r in walk.walk(10) for c in r.contacts)
    finally:
        walk.close()
