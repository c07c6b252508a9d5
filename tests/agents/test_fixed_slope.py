"""An env whose slope is fixed (``TreadmillWalker-v1`` on its 5.5 deg belt): one held-out
and one tuning bin, all the episodes in it, and no "hand-tuned per slope" rung; an env
that draws its slope from a range keeps its five bins."""

from __future__ import annotations

import json
import math

import pytest

from agents import compare
from agents import conditions as C

TREADMILL = "TreadmillWalker-v1"
PLANAR = "ToeWalkerPlanar-v1"


def test_a_fixed_slope_env_has_one_held_out_bin_with_every_episode_in_it():
    assert C.slope_range(TREADMILL) == (math.radians(5.5), math.radians(5.5))
    ev = C.evaluation_set(TREADMILL, n_per_bin=20)
    assert ev.bins == [0] and len(ev) == 20
    assert [c.slope for c in ev.conditions] == [pytest.approx(math.radians(5.5))] * 20
    assert len({c.seed for c in ev.conditions}) == 20  # twenty different episodes
    assert ev.bin_label(0) == "5.50 deg"
    tu = C.tuning_set(TREADMILL, n_per_bin=4)
    assert tu.bins == [0] and len(tu) == 4
    assert {c.seed for c in tu.conditions}.isdisjoint({c.seed for c in ev.conditions})


def test_an_env_that_draws_its_slope_keeps_its_bins():
    lo, hi = C.slope_range(PLANAR)
    assert hi > lo
    ev = C.evaluation_set(PLANAR, n_per_bin=2)
    assert ev.bins == list(range(C.N_SLOPE_BINS)) and len(ev) == 2 * C.N_SLOPE_BINS
    assert len({c.slope for c in ev.conditions}) == C.N_SLOPE_BINS
    assert C.tuning_set(PLANAR, n_per_bin=2).bins == list(range(C.N_SLOPE_BINS))
    # an explicit number of bins is kept, on either kind of env
    assert C.evaluation_set(PLANAR, n_per_bin=1, n_bins=3).bins == [0, 1, 2]


def test_the_treadmill_envs_slope_range_is_the_range_its_reset_draws_from():
    from toe_env.envs.treadmill_walker import TreadmillWalkerEnv

    env = TreadmillWalkerEnv(slope_deg=6.0, slope_range_deg=1.5)
    try:
        lo, hi = env.plant.slope_range
        assert (lo, hi) == (pytest.approx(math.radians(4.5)), pytest.approx(math.radians(7.5)))
        for seed in range(3):
            env.reset(seed=seed)
            assert lo <= env.plant.slope <= hi
    finally:
        env.close()


def _heights_file(path, n_bins: int) -> str:
    """A tune-heights document with ``n_bins`` per-slope entries (as tune_heights writes)."""
    entry = {"toe": 0.004, "arch": 0.002, "mean_steps": 1.0, "median_steps": 1.0}
    doc = {"kind": "hand_tuned_heights", "global": entry,
           "per_slope": [{"bin": b, "slope_lo": 0.01 * b, "slope_hi": 0.01 * (b + 1), **entry}
                         for b in range(n_bins)]}
    (path / compare.TUNED_FILE).write_text(json.dumps(doc))
    return str(path)


@pytest.mark.parametrize(("env_id", "per_slope"), [(TREADMILL, False), (PLANAR, True)])
def test_the_per_slope_rung_only_where_the_env_draws_its_slope(tmp_path, env_id, per_slope):
    cset = C.evaluation_set(env_id, n_per_bin=1)
    out = _heights_file(tmp_path, len(cset.bins))
    names = [pol.name for _, pol in compare.lineup(env_id, out, {}, cset)]
    assert "hand-tuned" in names and "no toe" in names
    assert ("hand-tuned per slope" in names) is per_slope


def test_the_report_on_a_fixed_slope_shows_one_slope(tmp_path, monkeypatch):
    """The planar walker with its slope range pinned to one slope (fast episodes): the
    tuning, the held-out set and the report have one bin, no per-slope rung and no
    per-bin tables repeating the overall one."""
    lo, hi = C.slope_range(PLANAR)
    s = 0.5 * (lo + hi)
    monkeypatch.setattr(C, "slope_range", lambda env_id: (s, s))
    out = tmp_path / "report"
    tuned = compare.tune(PLANAR, "tiny", out, progress=False)
    assert len(tuned["per_slope"]) == 1
    assert tuned["per_slope"][0]["toe"] == tuned["global"]["toe"]
    doc = compare.evaluate_all(PLANAR, "tiny", out, progress=False)
    per_policy = compare.budget_of("tiny", PLANAR)["eval_per_bin"]
    bins = {(r["policy"], r["condition"]): r["n"] for r in doc["summary"]}
    assert ("hand-tuned", f"{math.degrees(s):.2f} deg") in bins
    assert all(n == per_policy for n in bins.values())  # one bin row and "all" per policy
    assert not any(p == "hand-tuned per slope" for p, _ in bins)
    text = compare.report(out).out.joinpath("README.md").read_text()
    assert f"one slope, {math.degrees(s):.2f} deg: the env's slope is fixed" in text
    assert "## Per slope bin" not in text and "Per slope bin:" not in text
    assert "hand-tuned per slope" not in text


def test_the_no_toe_note_says_how_each_env_retracts_the_pins():
    row = {"toe_contacts": 3, "arch_contacts": 4}
    analytic = compare.no_toe_note(PLANAR, row)
    treadmill = compare.no_toe_note(TREADMILL, row)
    assert "retracted=('toe', 'arch')" in analytic and "first stance included" in analytic
    assert "retracted=" not in treadmill and "top of their travel" in treadmill
    assert all("toe contacts in its episodes: 3, arch contacts: 4" in t
               for t in (analytic, treadmill))
