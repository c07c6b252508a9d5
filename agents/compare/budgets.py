"""The comparison's budgets and the names of the files it hands over between its stages.

Budgets (``--budget``): ``tiny`` (seconds; for tests and CI, says nothing about the
policies; 1 training seed), ``quick`` (default; 3 seeds, 20 held-out episodes per slope
bin) and ``long`` (5 seeds, 40 per bin); :data:`ENV_BUDGETS` changes them for an env id.
How long each takes on this project's machines is in the reports (docs/compare/,
docs/bullet.md "The comparison"), not here.

This module imports nothing else of :mod:`agents.compare`: the pipeline, the statistics,
the report and the plots all read it.
"""

from __future__ import annotations

from typing import Any

BUDGETS = {
    # tiny: seconds, for tests and CI; too small to tell the policies apart
    "tiny": {"timesteps": {"ppo": 2048, "sac": 600, "td3": 600, "tqc": 600, "crossq": 600,
                           "ars": 2048}, "eval_per_bin": 2,
             "tune_per_bin": 2, "n_coarse": 3, "n_fine": 2, "tune_ranges": None, "seeds": 1,
             "bootstrap_reps": 200},
    # bootstrap_reps: replications of the stratified bootstraps across seeds (report stage);
    # tune_ranges: the tuner's search ranges per pin (None: each pin's whole range)
    # quick: the README's main job; 3 seeds (the fewest the statistics across seeds ask
    # for), two at a time on 2 cores (training speeds: docs/agents.md)
    "quick": {"timesteps": {"ppo": 150_000, "sac": 10_000, "td3": 10_000, "tqc": 10_000,
                            "crossq": 10_000, "ars": 150_000}, "eval_per_bin": 20,
              "tune_per_bin": 8, "n_coarse": 9, "n_fine": 5, "tune_ranges": None, "seeds": 3,
              "bootstrap_reps": 2000},
    "long": {"timesteps": {"ppo": 600_000, "sac": 100_000, "td3": 100_000, "tqc": 100_000,
                           "crossq": 100_000, "ars": 600_000}, "eval_per_bin": 40,
             "tune_per_bin": 16, "n_coarse": 13, "n_fine": 7, "tune_ranges": None, "seeds": 5,
             "bootstrap_reps": 2000},
}

TUNED_FILE = "hand_tuned_heights.json"
EXAMPLE_FILE = "example_trajectories.json"
AGGREGATE_FILE = "aggregate.json"
PROFILE_PLOT = "performance_profile.png"
#: Policy kinds (``as_dict()["kind"]``) that stand for fixed heights, and for trained agents.
FIXED_KINDS = ("fixed", "slope_schedule")


AGENT_KINDS = ("sb3", "residual")


#: Budget entries that differ for one env id, merged over :data:`BUDGETS` (``timesteps``
#: entry by entry). TreadmillWalker-v1: one env step is one walking step of the PyBullet
#: walker, far slower than the analytic walker's, and its slope is fixed, so the held-out
#: and tuning sets have one slope bin, all their episodes in it (its speeds and the
#: budgets' durations: docs/bullet.md, "The comparison"). Its tuner searches the heights
#: where fixed pins walk, toe 0 to 2.4 mm and arch 0 to 0.6 mm (``tune_ranges`` [m], the
#: ``search_ranges`` of :func:`agents.hand_tuning.tune_heights`: toe steps of 0.4 mm, arch
#: steps of 0.2 mm on the coarse grid), not the whole 20 mm travel, whose coarse grid
#: steps over them (docs/bullet.md, "Headroom").
_TREADMILL_TUNE_RANGES = {"toe": (0.0, 0.0024), "arch": (0.0, 0.0006)}
ENV_BUDGETS: dict[str, dict[str, dict]] = {
    "TreadmillWalker-v1": {
        "quick": {"timesteps": {"ppo": 3_072}, "eval_per_bin": 20, "tune_per_bin": 8,
                  "n_coarse": 7, "n_fine": 3, "tune_ranges": _TREADMILL_TUNE_RANGES},
        "long": {"timesteps": {"ppo": 20_480}, "eval_per_bin": 40, "tune_per_bin": 16,
                 "n_coarse": 7, "n_fine": 3, "tune_ranges": _TREADMILL_TUNE_RANGES},
    },
}


def budget_of(budget: str, env_id: str | None = None) -> dict:
    """The entries of ``budget``, with those of :data:`ENV_BUDGETS` for ``env_id`` over them."""
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}; known: {', '.join(BUDGETS)}")
    base: dict[str, Any] = BUDGETS[budget]
    over: dict[str, Any] = ENV_BUDGETS.get(str(env_id), {}).get(budget, {})
    return {**base, **over, "timesteps": {**base["timesteps"], **over.get("timesteps", {})}}
