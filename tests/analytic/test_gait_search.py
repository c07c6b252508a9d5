"""The multi-start gait search, continuation and the ``toe-walker gait`` listing."""

import json
import math

import numpy as np
import pytest

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams
from toe_env.analytic.gait import (
    GUESS_RANGES,
    GaitNotFound,
    continue_gait,
    find_gait,
    merge_gaits,
    sample_guesses,
    search_gaits,
    step_map,
)
from toe_env.analytic.params import FootHeights
from toe_env.cli import main

PAPER_SLOPE = math.radians(1.5)
TOE = FootHeights(toe=0.00894, arch=None)  # the paper's toe as a user types it

# The gait the search finds for the paper's walker (k = 0.5 m) with its own toe at 1.5 deg:
# hip downhill of the stance heel (theta < 0), a 32 mm step, the landing foot rolling over
# its toe tip; unstable with one real multiplier of 2.07.
PAPER_GAIT = [-0.12191766712521801, 0.03191354129043605, 0.017392279486561215,
              -0.15340484561602474, -0.06088128203270847, 0.40207431288102097]
PAPER_MULTIPLIERS = [2.0707112463746284, -0.8185776543473341, 0.341553323177487 + 0.12680286790856443j,
                     0.341553323177487 - 0.12680286790856443j, 0.0, 0.0]
PAPER_PERIOD = 0.2811968643525647


def test_cli_lists_the_papers_3d_gait(capsys):
    assert main(["gait", "--slope-deg", "1.5", "--toe-height", "0.00894", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["found"] and not out["planar"] and out["k"] == 0.5
    assert out["n_gaits"] == len(out["gaits"]) >= 1
    g = out["gaits"][0]
    assert g == {k: out[k] for k in g}  # the least unstable gait is also at the top level
    np.testing.assert_allclose(g["state"], PAPER_GAIT, rtol=0, atol=1e-8)
    mult = np.array(g["multipliers_real"]) + 1j * np.array(g["multipliers_imag"])
    np.testing.assert_allclose(mult, PAPER_MULTIPLIERS, rtol=0, atol=1e-5)
    assert g["period_s"] == pytest.approx(PAPER_PERIOD, abs=1e-9)
    assert g["pivots"] == ["heel", "toe"] and g["stable"] is False
    assert g["max_multiplier"] == pytest.approx(2.0707, abs=1e-4)
    # a fixed point of the step map, checked here on a fresh walker
    walker = AnalyticWalker(AnalyticWalkerParams(), PAPER_SLOPE)
    x = np.array(g["state"])
    fx, fell = step_map(walker, x, TOE)
    assert not fell
    assert np.max(np.abs(fx - x)) < 1e-9
    # and one that Newton does not reach from Garcia's planar guess (the old search)
    with pytest.raises(GaitNotFound):
        find_gait(walker, TOE)


def test_cli_text_lists_every_gait_with_its_pivots(capsys):
    assert main(["gait", "--slope-deg", "4.5", "--toe-height", "0.00894",
                 "--param", f"k={1 / 3}"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("2 periodic gait(s)")
    assert text.count("pivots heel -> toe") == 2 and text.count(": unstable") == 2


def test_cli_no_gait_says_which_search(capsys):
    assert main(["gait", "--slope-deg", "1.5", "--toe-height", "none", "--starts", "16",
                 "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["found"] is False and out["search"]["n_starts"] == 16
    assert "16 starts" in out["reason"]


def test_cli_rejects_no_starts(capsys):
    assert main(["gait", "--slope-deg", "1.5", "--starts", "0"]) == 2
    assert "--starts" in capsys.readouterr().err


def test_search_is_seeded_and_merges_duplicates():
    walker = AnalyticWalker(AnalyticWalkerParams(), PAPER_SLOPE)
    a = search_gaits(walker, TOE, n_starts=64, seed=3)
    b = search_gaits(walker, TOE, n_starts=64, seed=3)
    assert a.n_converged > len(a.gaits) >= 1  # several starts reach the same gait
    assert [g.state.tolist() for g in a.gaits] == [g.state.tolist() for g in b.gaits]
    assert a.as_dict() == b.as_dict()
    np.testing.assert_allclose(a.gaits[0].state, PAPER_GAIT, atol=1e-8)
    assert len(merge_gaits(a.gaits + b.gaits)) == len(a.gaits)


def test_search_uses_its_continuation_guesses_first():
    walker = AnalyticWalker(AnalyticWalkerParams(), PAPER_SLOPE)
    r = search_gaits(walker, TOE, n_starts=0, guesses=[np.array(PAPER_GAIT) + 1e-4])
    assert r.n_starts == 1 and len(r.gaits) == 1
    np.testing.assert_allclose(r.gaits[0].state, PAPER_GAIT, atol=1e-8)


def test_sample_covers_the_ranges_and_validates():
    p = AnalyticWalkerParams()
    s = sample_guesses(p, 128, seed=0)
    assert s.shape == (128, 6)
    lo, hi = GUESS_RANGES["theta"]
    assert lo <= s[:, 0].min() < 0 < s[:, 0].max() <= hi  # theta < 0 is sampled
    assert (s[:, 2] < 0).any() and (s[:, 2] > 0).any()  # both roll directions
    np.testing.assert_allclose(s[:, 1], 2 * s[:, 0])
    rate = math.sqrt(p.g / p.l)
    assert s[:, 5].max() <= GUESS_RANGES["alpha_dot"][1] * rate
    np.testing.assert_array_equal(s, sample_guesses(p, 128, seed=0))
    assert not np.array_equal(s, sample_guesses(p, 128, seed=1))
    planar = sample_guesses(AnalyticWalkerParams.planar_garcia(), 8)
    assert not planar[:, [2, 5]].any()
    with pytest.raises(ValueError, match="n"):
        sample_guesses(p, -1)
    with pytest.raises(ValueError, match="ranges"):
        sample_guesses(p, 4, ranges={"theta": (0.3, 0.1)})
    with pytest.raises(ValueError, match="ranges"):
        sample_guesses(p, 4, ranges={"phi": (0.0, 0.1)})


@pytest.mark.parametrize("along,values", [
    ("slope", [math.radians(1.6), math.radians(1.7)]),
    ("toe", [0.0092, 0.0095]),
    ("k", [0.49, 0.48]),
])
def test_continuation_follows_the_gait(along, values):
    params = AnalyticWalkerParams()
    walker = AnalyticWalker(params, PAPER_SLOPE)
    g0 = find_gait(walker, TOE, guess=PAPER_GAIT)
    branch = continue_gait(g0, params, TOE, along, values)
    assert [v for v, _ in branch] == values
    for v, g in branch:
        p = params.replace(k=v) if along == "k" else params
        h = TOE._replace(toe=v) if along == "toe" else TOE
        w = AnalyticWalker(p, v if along == "slope" else PAPER_SLOPE)
        fx, fell = step_map(w, g.state, h)
        assert not fell and np.max(np.abs(fx - g.state)) < 1e-9
        assert np.max(np.abs(g.state - g0.state)) < 0.05  # the same branch, moved a little
    with pytest.raises(ValueError, match="along"):
        continue_gait(g0, params, TOE, "l", [1.0])


def test_continuation_stops_where_the_branch_ends():
    params = AnalyticWalkerParams()
    g0 = find_gait(AnalyticWalker(params, PAPER_SLOPE), TOE, guess=PAPER_GAIT)
    # a toe higher than the foot can pitch in this gait: the branch (heel -> toe) ends
    branch = continue_gait(g0, params, TOE, "toe", [0.0095, 0.03])
    assert [v for v, _ in branch] == [0.0095]
