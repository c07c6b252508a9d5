"""The tuning set's validation part (agents/conditions.py ``tuning_set(..., part=...)``) and
the validation scores that tune-heights records (agents/hand_tuning.py ``validate``)."""

from __future__ import annotations

import numpy as np
import pytest

from agents import conditions as C
from agents.evaluate import run_policy
from agents.hand_tuning import better_on_validation, summary_line, tune_heights
from agents.policies.base import PolicyError
from agents.policies.fixed import FixedHeights

ENV = "ToeWalkerPlanar-v1"


def test_the_validation_part_shares_no_seed_with_the_fitting_part_or_the_held_out_set():
    fit = C.tuning_set(ENV, n_per_bin=C.MAX_PER_BIN)
    val = C.tuning_set(ENV, n_per_bin=C.MAX_PER_BIN, part="validation")
    ev = C.evaluation_set(ENV, n_per_bin=C.MAX_PER_BIN)
    seeds = [{c.seed for c in s.conditions} for s in (fit, val, ev)]
    assert seeds[0].isdisjoint(seeds[1]) and seeds[1].isdisjoint(seeds[2])
    assert len(seeds[1]) == len(val) == C.MAX_PER_BIN * C.N_SLOPE_BINS
    # the same slopes as the fitting part, none of them a held-out slope
    assert [c.slope for c in val.conditions] == [c.slope for c in fit.conditions]
    assert {c.slope for c in val.conditions}.isdisjoint({c.slope for c in ev.conditions})
    assert (val.name, fit.name) == ("validation", "tuning")
    # training may not use them
    with pytest.raises(ValueError, match="overlaps the tuning seed range"):
        C.check_training_seed(max(seeds[1]))
    with pytest.raises(ValueError, match="unknown part 'test' of the tuning set"):
        C.tuning_set(ENV, part="test")


def test_tune_heights_records_the_validation_scores_of_the_heights_it_found():
    doc = tune_heights(ENV, n_coarse=3, n_fine=2, n_per_bin=1, n_validation_per_bin=2,
                       progress=False)
    v = doc["validation"]
    vset = C.tuning_set(ENV, n_per_bin=2, part="validation")
    assert v["seeds"] == [c.seed for c in vset.conditions] and v["n_per_bin"] == 2
    assert set(v["seeds"]).isdisjoint(doc["tuning_set"]["seeds"])

    # the scores are those of the found heights walked on the validation episodes
    def steps(h, cset):
        return np.array([e.steps for e in run_policy(ENV, FixedHeights(h["toe"], h["arch"]),
                                                     cset)], dtype=float)

    assert v["global_mean_steps"] == pytest.approx(steps(doc["global"], vset).mean())
    for b, h in enumerate(doc["per_slope"]):
        one_bin = C.ConditionSet("bin", ENV, tuple(c for c in vset.conditions if c.bin == b),
                                 vset.env_kwargs, vset.bin_edges)
        assert v["per_slope_bin_mean_steps"][b] == pytest.approx(steps(h, one_bin).mean())
    assert v["per_slope_mean_steps"] == pytest.approx(np.mean(v["per_slope_bin_mean_steps"]))
    assert v["better"] == better_on_validation(doc, "doc")
    assert f"validation episodes {v['global_mean_steps']:.1f} mean steps" in summary_line(doc)


def test_better_on_validation_names_the_file_without_scores():
    with pytest.raises(PolicyError, match="heights.json have no validation scores"):
        better_on_validation({"global": {"toe": 0.02, "arch": None, "mean_steps": 9.0}},
                             "heights.json")
    assert better_on_validation({"validation": {"global_mean_steps": 9.0,
                                                "per_slope_mean_steps": 9.5}}, "f") == "per_slope"


def test_search_ranges_narrow_the_grids_and_bad_ranges_are_refused_by_pin():
    """``search_ranges`` puts every tried height inside the ranges given (the treadmill's
    compare tunes within a few mm: agents.compare.ENV_BUDGETS) and says so in the method."""
    doc = tune_heights(ENV, n_coarse=4, n_fine=2, n_per_bin=1, progress=False,
                       search_ranges={"toe": (0.01, 0.02)})
    toes = [s["toe"] for s in doc["all_scores"]]
    assert min(toes) == pytest.approx(0.01) and max(toes) <= 0.02 + 1e-12
    assert "heights searched within toe 10 mm to 20 mm" in doc["method"]
    whole = tune_heights(ENV, n_coarse=4, n_fine=2, n_per_bin=1, progress=False)
    assert min(s["toe"] for s in whole["all_scores"]) < 0.01
    for bad, match in (({"toe": (0.02, 0.01)}, "toe range"), ({"toe": (-1.0, 0.01)}, "toe range"),
                       ({"heel": (0.0, 0.01)}, "unknown pin"),
                       ({"arch": (0.0, 0.001)}, "no arch pin")):
        with pytest.raises(ValueError, match=match):
            tune_heights(ENV, n_coarse=2, n_fine=1, n_per_bin=1, progress=False,
                         search_ranges=bad)
