"""The belt's lateral axis (``TreadmillParams.lateral_follow``, an omnidirectional
treadmill): the same belt-speed law as along x brings a lateral offset back, within the
same acceleration bound; without it the belt is a plain 1-D belt; a straight walk's gait
is the same on both (docs/bullet.md, *Belt*)."""

import math

import numpy as np
import pytest

from toe_env.bullet.params import TreadmillParams
from toe_env.bullet.sim import BulletSim
from toe_env.bullet.treadmill import Treadmill
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.urdf_gen import treadmill_urdf
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchNoise

pytestmark = pytest.mark.bullet


def _treadmill(sim, tp=None):
    tp = tp or TreadmillParams()
    return Treadmill(sim, tp, text=None if tp == TreadmillParams() else treadmill_urdf(tp))


def _belt_world_y(tm):
    return tm.sim.get_link_state(tm.uid, tm.belt_link)[4][1]


def test_lateral_law_brings_a_drifting_swaying_walker_back_to_the_centre():
    """A walker 0.3 m to the left of the centre, drifting 0.03 m/s further left (its heading
    turned by about 4 deg at 0.4 m/s) and swaying +-0.15 m/s once a stride (1.25 Hz): it
    never leaves the 1.0 m belt, comes back to the centre line (over the last 4 s: mean
    within 1 cm, no farther than the sway's own 19 mm plus 1 cm), and the belt ends up
    carrying it sideways at its drift speed."""
    sim = BulletSim()
    try:
        tm = _treadmill(sim)
        p = tm.params
        assert tm.across is not None
        y, t, drift = 0.3, 0.0, 0.03
        worst = 0.0
        last = []
        tm.start_control(0.0, drift)
        n = int(60 / p.control_period)
        for k in range(n):
            v_rel = drift + 0.15 * np.sin(2 * np.pi * 1.25 * t)
            y += (v_rel - tm.lateral_speed) * p.control_period
            t += p.control_period
            tm.control(0.0, 0.0, y, v_rel - tm.lateral_speed)
            worst = max(worst, abs(y))
            if k >= n - int(4 / p.control_period):
                last.append(y)
        assert worst < p.width / 2
        assert abs(np.mean(last)) < 0.01
        assert np.max(np.abs(last)) < 0.029
        assert tm.lateral_speed == pytest.approx(drift, abs=0.01)
        assert tm.speed == 0.0  # nothing along x moved it
    finally:
        sim.close()


def test_lateral_belt_accelerates_at_most_max_acceleration_and_really_moves():
    sim = BulletSim()
    try:
        tm = _treadmill(sim)
        p = tm.params
        tm.reset(0.2)
        tm.start_control(0.0, -1.0)
        speeds = [tm.lateral_speed]
        for _ in range(50):  # walker far to the right and running away: beyond the bound
            tm.control(0.0, 0.0, -0.45, -1.0)
            speeds.append(tm.lateral_speed)
        assert np.diff(speeds) == pytest.approx(-p.max_acceleration * p.control_period, rel=1e-12)
        for _ in range(2000):
            tm.control(0.0, 0.0, -0.45, -1.0)
        assert tm.lateral_speed == pytest.approx(-p.max_speed)
        assert tm.speed == pytest.approx(0.2)  # the x axis kept its own speed
        # the motor really runs the belt sideways at the commanded speed, wrapping it
        y0 = _belt_world_y(tm)
        n = int(round(1.0 / sim.params.time_step))
        for _ in range(n):
            sim.step()
            tm.update()
        v = sim.get_joint_states(tm.uid, [tm.lateral_slide])[0][1]
        assert -v == pytest.approx(tm.lateral_speed, rel=1e-3)
        assert tm.across.wraps >= 1
        assert tm.lateral_travel == pytest.approx(tm.lateral_speed * n * sim.params.time_step, rel=0.02)
        assert abs(_belt_world_y(tm) - y0) <= 2 * p.wrap_distance
    finally:
        sim.close()


def test_one_dimensional_belt_has_no_lateral_joint_and_never_moves_sideways():
    """``lateral_follow=False`` is the former 1-D belt: no lateral joint, and under the
    belt-speed law, walking, the belt's sideways position stays 0 while the 2-D belt's
    moves."""
    tp = TreadmillParams(lateral_follow=False)
    assert "belt_slide_lateral" not in treadmill_urdf(tp)
    assert "belt_slide_lateral" in treadmill_urdf(TreadmillParams())
    moved = {}
    for follow in (False, True):
        w = TreadmillWalk(treadmill=TreadmillParams(lateral_follow=follow), belt_mode="match")
        try:
            tm = w.treadmill
            assert (tm.across is None) == (not follow)
            w.reset(TUNED_LAUNCH, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS,
                    swing_pins=TUNED_PINS)
            worst = 0.0

            def watch(tm=tm):
                nonlocal worst
                worst = max(worst, abs(_belt_world_y(tm)), abs(tm.lateral_speed))

            for _ in range(10):
                assert w.step(watch, 5).event == "heel_strike"
            moved[follow] = worst
        finally:
            w.close()
    assert moved[False] == 0.0
    assert moved[True] > 1e-3


def _gait(follow: bool, n: int = 30):
    """Step times, lengths (steps 3 on) and headings [deg] of the walks from the tuned
    launch and three noisy hand launches (seed 0), pooled."""
    w = TreadmillWalk(treadmill=TreadmillParams(lateral_follow=follow), belt_mode="match")
    times, lengths, yaws = [], [], []
    try:
        for ls in (TUNED_LAUNCH, *LaunchNoise().launches(TUNED_LAUNCH, 3, seed=0)):
            w.rebuild()
            w.reset(ls, belt_speed=TUNED_BELT_SPEED, stance_pins=TUNED_PINS, swing_pins=TUNED_PINS)
            for k in range(n):
                w.command_swing_pins(*TUNED_PINS)
                r = w.step()
                if r.event == "fall":
                    break
                if k >= 3:
                    times.append(r.step_time)
                    lengths.append(r.step_length)
                yaws.append(math.degrees(w.body_angles()[0][2]))
        return np.array(times), np.array(lengths), np.array(yaws)
    finally:
        w.close()


@pytest.mark.slow
def test_straight_walk_gait_is_unchanged_by_the_lateral_axis():
    """The same four launches on both belts, steps 3-30 pooled: mean step time within 5 %,
    mean step length within 15 % (the launch-to-launch spread of the walks' means is
    about 10 % in time and 30 % in length), their spread at most doubled, and the heading
    within 15 deg of straight on both belts (the lateral law does not follow the sway
    within a stride)."""
    t1, l1, y1 = _gait(False)
    t2, l2, y2 = _gait(True)
    assert len(t1) > 80 and len(t2) > 80
    assert t2.mean() == pytest.approx(t1.mean(), rel=0.05)
    assert l2.mean() == pytest.approx(l1.mean(), rel=0.15)
    assert t2.std() <= 2 * t1.std() + 0.005
    assert l2.std() <= 2 * l1.std() + 0.005
    assert np.max(np.abs(y1)) < 15 and np.max(np.abs(y2)) < 15
