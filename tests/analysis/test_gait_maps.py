"""The 3D gait maps of ``analyze_grid`` (multi-start search + continuation) and
``toe-walker analyze --walker 3d``."""

import json
import math

import numpy as np
import pytest

from toe_env.analytic import AnalyticWalker, AnalyticWalkerParams
from toe_env.analytic.analysis import analyze_grid, most_stable
from toe_env.analytic.gait import search_gaits, step_map
from toe_env.analytic.params import FootHeights
from toe_env.cli import main

SLOPES = [math.radians(d) for d in (1.0, 1.5, 2.0, 3.0)]
TOE = 0.00894


def test_papers_walker_has_toe_gaits_and_none_without_the_toe():
    rows = analyze_grid("3d", SLOPES[:2], [None, TOE], [None], n_starts=64, basin_trials=2,
                        basin_steps=10, basin_sizes=[1e-6, 1e-3], progress=False)
    assert [r.found for r in rows] == [False, True, False, True]  # (slope, toe) order
    for r in rows:
        assert r.k == 0.5
        if not r.found:
            assert r.n_gaits == 0 and math.isnan(r.max_multiplier)
            continue
        walker = AnalyticWalker(AnalyticWalkerParams(), r.slope)
        x = np.array(r.state)
        fx, fell = step_map(walker, x, FootHeights(toe=TOE, arch=None))
        assert not fell and np.max(np.abs(fx - x)) < 1e-9
        assert r.n_gaits == len(r.gaits) >= 1 and r.gaits[0]["pivots"] == ["heel", "toe"]
        assert r.max_multiplier == min(g["max_multiplier"] for g in r.gaits)
        assert 1.9 < r.max_multiplier < 2.3 and 0.02 < r.step_length < 0.06
        assert r.theta < 0 and r.contacts == "toe"
        assert len(r.basin_mean_steps) == 2 and 1 <= r.basin_steps_smallest <= 10
    best = most_stable(rows)
    assert [b["toe"] for b in best] == [TOE, TOE]


def test_continuation_reaches_what_the_multi_start_alone_misses():
    """With 32 starts (seed 0) Newton reaches the toe gait at 1, 1.5 and 2 deg but not at
    3 deg; continuation from the 2 deg gait reaches it there."""
    heights = FootHeights(toe=TOE, arch=None)
    alone = [search_gaits(AnalyticWalker(AnalyticWalkerParams(), s), heights, n_starts=32,
                          seed=0).found for s in SLOPES]
    assert alone == [True, True, True, False]
    rows = analyze_grid("3d", SLOPES, [TOE], [None], n_starts=32, seed=0, basin_trials=0,
                        progress=False)
    assert all(r.found for r in rows)
    walker = AnalyticWalker(AnalyticWalkerParams(), SLOPES[-1])
    fx, fell = step_map(walker, np.array(rows[-1].state), heights)
    assert not fell and np.max(np.abs(fx - np.array(rows[-1].state))) < 1e-9


def test_analyze_3d_command_writes_maps_named_by_k(tmp_path):
    rc = main(["analyze", "--walker", "3d", "--k", "0.5", "--slopes", "0.0262",
               "--toe-heights", "none,0.00894", "--arch-heights", "none", "--starts", "64",
               "--basin-trials", "0", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    data = json.loads((tmp_path / "gaits_3d_k0.5.json").read_text())
    assert data["settings"]["n_starts"] == 64 and data["settings"]["k"] == 0.5
    assert set(data["settings"]["guess_ranges"]) == {"theta", "alpha", "theta_dot", "alpha_dot"}
    assert [r["found"] for r in data["rows"]] == [False, True]
    assert (tmp_path / "analysis_3d_k0.5_map.png").stat().st_size > 10_000
    assert (tmp_path / "gaits_3d_k0.5.csv").read_text().count("\n") == 3


def test_analyze_rejects_negative_starts(capsys):
    with pytest.raises(SystemExit) as exc:  # refused by the parser, before any work
        main(["analyze", "--walker", "3d", "--starts", "-1", "--no-plots"])
    assert exc.value.code == 2
    assert "--starts" in capsys.readouterr().err
