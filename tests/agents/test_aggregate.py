"""agents/aggregate.py: IQM, probability of improvement and performance profiles over seeds."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from agents import aggregate as A

pytest.importorskip("rliable.library", exc_type=ImportError)

REPS = 300


def test_iqm_is_the_mean_of_the_middle_half_and_its_ci_is_seeded():
    rng = np.random.default_rng(3)
    agent = rng.uniform(0, 100, size=(4, 5))  # 20 scores: the middle 10 after sorting
    fixed = np.full((1, 5), 40.0)
    est = A.interquartile_means({"agent": agent, "fixed": fixed}, reps=REPS, seed=1)
    middle = np.sort(agent.ravel())[5:15]
    assert est["agent"].value == pytest.approx(middle.mean())
    assert est["agent"].low < est["agent"].value < est["agent"].high
    # One run per task (a deterministic baseline): nothing to resample, the CI is a point.
    assert est["fixed"] == A.Estimate(40.0, 40.0, 40.0)
    again = A.interquartile_means({"agent": agent, "fixed": fixed}, reps=REPS, seed=1)
    other = A.interquartile_means({"agent": agent, "fixed": fixed}, reps=REPS, seed=2)
    assert again == est
    assert other["agent"] != est["agent"]


def test_probability_of_improvement_counts_wins_and_half_ties():
    base = np.array([[2.0, 5.0]])
    scores = {"base": base,
              "always": np.array([[3.0, 6.0], [4.0, 9.0]]),        # beats base on every task
              "never": np.array([[1.0, 4.0], [0.0, 1.0]]),
              "half": np.array([[1.0, 5.0], [3.0, 5.0]])}          # task 1: 1 win 1 loss; task 2: ties
    p = A.probabilities_of_improvement(scores, "base", reps=REPS, seed=0)
    assert set(p) == {"always", "never", "half"}
    assert p["always"] == A.Estimate(1.0, 1.0, 1.0)
    assert p["never"] == A.Estimate(0.0, 0.0, 0.0)
    assert p["half"].value == pytest.approx(0.5)
    assert p["half"].low <= 0.5 <= p["half"].high
    only = A.probabilities_of_improvement(scores, "base", candidates=["half"], reps=REPS)
    assert list(only) == ["half"] and only["half"] == p["half"]
    with pytest.raises(ValueError, match="policy 'nope' is not among"):
        A.probabilities_of_improvement(scores, "nope")
    with pytest.raises(ValueError, match="policy 'nope' is not among"):
        A.probabilities_of_improvement(scores, "base", candidates=["nope"])


def test_performance_profile_is_the_fraction_above_tau():
    scores = {"a": np.array([[10.0, 30.0], [50.0, 70.0]])}
    profiles, cis = A.performance_profiles(scores, [0, 20, 60, 100], reps=REPS, seed=0)
    np.testing.assert_allclose(profiles["a"], [1.0, 0.75, 0.25, 0.0])
    assert cis["a"].shape == (2, 4)
    assert np.all(cis["a"][0] <= profiles["a"]) and np.all(profiles["a"] <= cis["a"][1])


def test_summary_table_and_plot(tmp_path):
    scores = {"fixed": np.array([[20.0, 30.0, 40.0]]),
              "PPO": np.array([[25.0, 35.0, 60.0], [10.0, 20.0, 30.0], [50.0, 60.0, 70.0]])}
    scores["other"] = np.array([[1.0, 2.0, 3.0]])
    rows = A.summary_rows(scores, "fixed", candidates=["PPO"], reps=REPS)
    assert [r["policy"] for r in rows] == ["fixed", "PPO", "other"]
    assert rows[0]["p_improve"] is None and rows[1]["runs"] == 3
    assert rows[2]["p_improve"] is None and rows[2]["iqm"] == pytest.approx(2.0)
    text = A.format_summary(rows, "fixed")
    # one run: no CI over runs shown (a point interval would read as certainty)
    assert "| fixed | 1 | 30.0 | (baseline) |" in text
    assert "| other | 1 | 2.0 |  |" in text
    assert (f"| PPO | 3 | {rows[1]['iqm']:.1f} [{rows[1]['iqm_ci_low']:.1f}, "
            f"{rows[1]['iqm_ci_high']:.1f}] |") in text
    png = A.plot_performance_profiles(scores, tmp_path / "profile.png", max_score=100,
                                      reps=REPS, title="test")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("bad, match", [
    ({}, "no policies"),
    ({"a": np.ones(3)}, r"scores\['a'\] must have shape \(n_runs, n_tasks\)"),
    ({"a": np.ones((0, 3))}, r"scores\['a'\] must have shape"),
    ({"a": np.array([[1.0, np.nan]])}, r"scores\['a'\] has NaN"),
    ({"a": np.ones((2, 3)), "b": np.ones((2, 2))}, r"scores\['b'\] has 2 tasks, the others 3"),
])
def test_bad_scores_are_named(bad, match):
    with pytest.raises(ValueError, match=match):
        A.interquartile_means(bad, reps=REPS)


def test_bad_reps_and_taus_are_named():
    s = {"a": np.ones((2, 2))}
    with pytest.raises(ValueError, match="reps"):
        A.interquartile_means(s, reps=0)
    with pytest.raises(ValueError, match="taus"):
        A.performance_profiles(s, [1.0], reps=REPS)


def test_missing_rliable_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "rliable", None)
    with pytest.raises(ImportError, match=r'pip install "\.\[stats\]"'):
        A.interquartile_means({"a": np.ones((2, 2))})
