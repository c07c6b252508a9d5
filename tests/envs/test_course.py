"""Slope courses (``ToeWalkerEnv(slope_course=...)``, docs/env.md "Slope courses"): the
slope changes along the episode within ``slope_range``, drawn from the env's ``np_random``;
at a change the walker keeps its pose in the world (energy continuous); the held-out
course of agents/conditions.py."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import toe_env  # noqa: F401
from agents.conditions import evaluation_set
from toe_env.analytic import AnalyticWalker
from toe_env.analytic.gait import PLANAR_IDX
from toe_env.envs.course import SlopeCourse
from toe_env.tasks import task

ENV = "ToeWalkerPlanar-v1"
#: Toe out of reach (the top of its range): the walker walks Garcia's passive gait.
OUT_OF_REACH = np.array([1.0], np.float32)


def _slopes(env, seed: int, n: int, action=OUT_OF_REACH, options=None) -> list[float]:
    """The slope of each stance (info["slope"] at reset, then after each step) until a fall
    or ``n`` steps."""
    _, info = env.reset(seed=seed, options=options)
    out = [info["slope"]]
    for _ in range(n):
        _, _, term, trunc, info = env.step(action)
        if term or trunc:
            break
        out.append(info["slope"])
        assert env.unwrapped.slope == info["slope"]
    return out


def test_piecewise_segments_within_range_and_seeded():
    env = gym.make(ENV, slope_course="piecewise:4", decision="strike", init_noise=0.0, push_prob=0.0)
    lo, hi = env.unwrapped.slope_range
    s = _slopes(env, 7, 30, options={"slope": 0.008})
    assert len(s) > 12  # (Garcia's gait walks through a few slope changes before a fall)
    assert s[:4] == [0.008] * 4  # the first segment is the start slope
    segments = [s[i:i + 4] for i in range(0, len(s), 4)]
    assert all(len(set(seg)) == 1 for seg in segments)  # constant within a segment
    assert len({seg[0] for seg in segments}) == len(segments)  # drawn anew for each one
    assert all(lo <= x <= hi for x in s)
    assert _slopes(env, 7, 30, options={"slope": 0.008}) == s  # same seed, same course
    assert _slopes(env, 8, 30, options={"slope": 0.008}) != s
    env.close()


def test_sinusoid_follows_its_curve():
    period, amp = 12, 0.002
    env = gym.make(ENV, slope_course={"kind": "sinusoid", "period": period, "amplitude": amp},
                   decision="strike", init_noise=0.0, push_prob=0.0)
    lo, hi = env.unwrapped.slope_range
    s = np.array(_slopes(env, 3, 40, options={"slope": 0.0115}))
    assert len(s) == 41 and s[0] == 0.0115
    # the centre moved inward so that the curve stays in the range: hi - amp
    centre = hi - amp
    assert np.all(np.abs(s - centre) <= amp + 1e-12)
    assert np.allclose(s[period:], s[:-period])  # periodic in the stance index
    assert s.max() == pytest.approx(centre + amp, abs=amp * (1 - math.cos(math.pi / period)))
    assert np.all((lo <= s) & (s <= hi))
    env.close()


def test_no_course_keeps_one_slope():
    env = gym.make(ENV)
    assert env.unwrapped.slope_course is None
    s = _slopes(env, 1, 20)
    assert len(set(s)) == 1
    env.close()


def test_slope_change_keeps_the_pose_in_the_world():
    """At a change from slope g0 to g1 the post-strike state is re-expressed in the new
    slope's frame: theta + (g1 - g0), phi and the rates kept; the energy (potential about
    the stance heel plus kinetic) is continuous. Keeping the slope-frame state instead
    would turn the walker about its heel and change the energy (checked as well)."""
    env = gym.make(ENV, slope_course="piecewise:1", observation="absolute", decision="strike")
    u = env.unwrapped
    g0 = 0.006
    obs, _ = env.reset(seed=0, options={"slope": g0})
    start = np.zeros(6)
    start[PLANAR_IDX] = obs[:4]
    old = AnalyticWalker(u.params, g0)
    res = old.step(start, u.init_heights)  # the step the env is about to take, on the old slope
    obs1, _, term, _, info = env.step(OUT_OF_REACH)
    g1 = info["slope"]
    assert not term and abs(g1 - g0) > 1e-4
    got = u.physical_observation(obs1)
    assert got[0] == pytest.approx(res.state[0] + (g1 - g0), abs=1e-6)
    assert got[1:4] == pytest.approx(res.state[[1, 3, 4]], abs=1e-5)
    new = AnalyticWalker(u.params, g1)
    state1 = res.state.copy()
    state1[0] += g1 - g0
    e_old, e_new = old.energy(res.state), new.energy(state1)
    assert e_new == pytest.approx(e_old, rel=1e-12)
    assert abs(new.energy(res.state) - e_old) > 1e-4 * e_old  # the other choice jumps
    # the world angle of the stance leg (theta - slope) is what it was
    assert got[0] - g1 == pytest.approx(res.state[0] - g0, abs=1e-6)
    env.close()


@pytest.mark.parametrize("bad", ["piecewise", "piecewise:0", "piecewise:2.5", "sinusoid:1",
                                 "sinusoid:10:-0.001", "sinusoid:10:nan", "wave:3",
                                 {"kind": "piecewise", "steps": 3}, 5])
def test_bad_specs_name_the_argument(bad):
    with pytest.raises(ValueError, match="slope_course"):
        gym.make(ENV, slope_course=bad)


def test_course_refused_where_it_has_no_meaning():
    with pytest.raises(ValueError, match="slope_course.*amplitude"):
        gym.make(ENV, slope_course="sinusoid:10:0.01")  # wider than the range
    with pytest.raises(ValueError, match="slope_course needs model='planar'"):
        gym.make("ToeWalker-v1", slope_course="piecewise:5")
    with pytest.raises(ValueError, match="slope_course cannot"):
        gym.make(ENV, slope_course="piecewise:5", reward="gait_tracking")


def test_spec_forms_agree_and_pickle():
    import pickle

    a = SlopeCourse.parse("sinusoid:30:0.002")
    assert a == SlopeCourse.parse({"kind": "sinusoid", "period": 30, "amplitude": 0.002})
    assert SlopeCourse.parse(a.as_dict()) == a
    env = gym.make(ENV, slope_course="piecewise:3")
    copy = pickle.loads(pickle.dumps(env.unwrapped))
    assert copy.slope_course == env.unwrapped.slope_course
    env.close()


def test_heldout_course_set():
    plain = evaluation_set(ENV, n_per_bin=2)
    course = evaluation_set(ENV, n_per_bin=2, course=True)
    assert course.name == "course" and plain.name == "heldout"
    assert course.conditions == plain.conditions
    assert course.env_id == task(ENV).course_id and course.env_kwargs == plain.env_kwargs == {}
    with pytest.raises(ValueError, match="no slope course"):
        evaluation_set("ToeWalker-v1", n_per_bin=1, course=True)
    # the course's episodes do change slope within the env's range
    env = gym.make(course.env_id)
    c = course.conditions[0]
    lo, hi = env.unwrapped.slope_range
    s = _slopes(env, c.seed, 200, options=c.reset_options())
    assert s[0] == c.slope
    if len(s) > 10:
        assert s[10] != s[9]
    assert all(lo <= x <= hi for x in s)
    env.close()


def test_evaluate_cli_course(tmp_path):
    """``toe-walker evaluate --course`` runs the held-out course and says so in its
    summary; without --course, the plain held-out set."""
    import json

    from toe_env.cli import main

    for flag, name in (([], "heldout"), (["--course"], "course")):
        out = tmp_path / name
        assert main(["evaluate", "--env", ENV, "--policy", "none", "--n-per-bin", "1",
                     "--no-progress", "--out", str(out), *flag]) == 0
        doc = json.loads((out / "summary.json").read_text())
        assert doc["condition_set"]["name"] == name
        assert doc["condition_set"]["env_id"] == (task(ENV).course_id if flag else ENV)


def test_per_slope_heights_follow_the_course():
    """The hand-tuned-per-slope baseline switches bins when the course's slope does (it
    reads info["slope"] each step), and keeps one bin without a course."""
    from agents.policies.fixed import SlopeScheduledHeights

    pol = SlopeScheduledHeights([(0.004, 0.008, 0.02, None), (0.008, 0.0121, 0.03, None)])
    for course, switches in (("piecewise:2", True), (None, False)):
        env = gym.make(ENV, slope_course=course)
        obs, info = env.reset(seed=4, options={"slope": 0.005})
        pol.reset(env)
        acts, slopes = [], []
        for _ in range(12):
            a = pol.act(obs, info)
            acts.append(float(a[0]))
            slopes.append(info["slope"])
            obs, _, term, _, info = env.step(a)
            if term:
                break
        want = [env.unwrapped.action_for_heights(0.02 if s < 0.008 else 0.03)[0]
                for s in slopes]
        assert acts == pytest.approx(want)
        assert (len(set(acts)) > 1) == switches
        env.close()


def test_mid_stance_follows_the_course():
    """Mid-stance decisions on a course: after a slope change, mid-stance is that of the
    new slope's gait, as in an episode reset on that slope."""
    env = gym.make(ENV, slope_course="piecewise:2", decision="mid_stance")
    fresh = gym.make(ENV, decision="mid_stance")
    env.reset(seed=5, options={"slope": 0.008})
    changed = 0
    for _ in range(8):
        _, _, term, trunc, info = env.step(OUT_OF_REACH)
        if term or trunc:
            break
        fresh.reset(seed=0, options={"slope": info["slope"]})
        assert env.unwrapped.mid_stance_theta == pytest.approx(
            fresh.unwrapped.mid_stance_theta, abs=1e-12)
        changed += info["slope"] != 0.008
    assert changed > 0
    env.close()
    fresh.close()
