"""``toe-walker compare``: tune fixed heights, train agents, evaluate all on the held-out set,
write a report folder (Markdown table, plots, JSON/CSV) and say who won.

Four stages, each callable alone; they hand over through files in the report folder
``out`` and the training runs under ``runs_root``:

1. :func:`tune` -- fixed heights searched on the tuning set -> ``out/hand_tuned_heights.json``;
2. :func:`train_agents` -- SB3 runs, one per algorithm and training seed ->
   ``RUNS/compare/ENV-BUDGET/<algo>_seed<S>/`` (a complete run of the same budget is
   reused, a cut-off one resumed), and the env's residual rung (:data:`RESIDUAL_RUNGS`)
   with the same seeds -> ``<algo>_residual_seed<S>/``;
3. :func:`evaluate_all` -- every policy on the held-out set (each fixed-height baseline
   once, each agent seed on the same episodes) -> ``out/summary.json``, ``summary.csv``,
   ``episodes.csv``, ``example_trajectories.json``;
4. :func:`report` -- ``out/README.md``, the plots and ``aggregate.json`` (statistics
   across seeds, :mod:`agents.aggregate`) from those files, and the verdict.

The training runs and the evaluation shards (one policy on a slice of the held-out set)
are independent jobs, run through an executor (:mod:`toe_env.executor`: in this process,
local worker processes, or Ray); the same seeds give the same figures on every executor.

:func:`compare` runs the four in order. By default everything goes under ``runs/``
(ignored by git): the report to ``runs/compare/ENV-BUDGET/report``. The committed reports
in ``docs/compare/`` are written with an explicit ``--out``.

Budgets (``--budget``, :mod:`agents.compare.budgets`): ``tiny`` (seconds; for tests and
CI, says nothing about the policies; 1 training seed), ``quick`` (default; 3 seeds, 20
held-out episodes per slope bin) and ``long`` (5 seeds, 40 per bin); :data:`ENV_BUDGETS`
changes them for an env id. ``--seeds N`` overrides the budget's
number of seeds. An env whose slope is fixed has one slope bin
(:func:`agents.conditions.bin_edges`) and no "hand-tuned per slope" rung.

The residual rung (ToeWalkerPlanar-v1: "PPO residual on ..."): an agent that learns a
bounded correction to fixed heights (agents/residual.py), trained when its algorithm is
among ``algos``. Its base is the tuning stage's global or per-slope heights, whichever
walked further on the tuning set's validation part, episodes the heights were not fitted
on (:func:`residual_base`; the held-out set never chooses); each run dir keeps a copy of
those heights, so it reloads by itself and is retrained when a new tuning changes them.

``--course``: every policy is evaluated on the held-out course instead (the same episodes
with the slope changing along each one: ``evaluation_set(..., course=True)``,
the id's course variant, ``TaskSpec.course_id``; planar id only). Tuning and training are unchanged (the
same runs serve both tasks); the report goes to ``RUNS/compare/ENV-BUDGET/report-course``
by default and its title says the course.

The package, one module per job (each depends only on those listed before it):

- :mod:`agents.compare.budgets` -- the budgets and the names of the files the stages
  hand over;
- :mod:`agents.compare.stats` -- the best policies, the score matrices across seeds,
  their IQMs and CIs (rliable), the verdict;
- :mod:`agents.compare.plots` -- the report's figures;
- :mod:`agents.compare.report` -- stage 4: ``README.md`` and ``aggregate.json``;
- :mod:`agents.compare.pipeline` -- stages 1 to 3 (the jobs, the training runs' reuse,
  the evaluation) and :func:`compare`.
"""

from .budgets import (
    AGENT_KINDS,
    AGGREGATE_FILE,
    BUDGETS,
    ENV_BUDGETS,
    EXAMPLE_FILE,
    FIXED_KINDS,
    PROFILE_PLOT,
    TUNED_FILE,
    budget_of,
)
from .pipeline import (
    RESIDUAL_RUNGS,
    EvalShard,
    ResidualRung,
    TrainedRun,
    TrainJob,
    check_course,
    compare,
    comparison_root,
    default_out,
    evaluate_all,
    evaluate_shard,
    lineup,
    residual_base,
    run_name,
    train_agents,
    train_one,
    training_seeds,
    tune,
)
from .report import Report, no_toe_note, report
from .stats import (
    agent_group,
    agent_label,
    agent_runs,
    aggregate_across_seeds,
    best_policies,
    seed_scores,
    verdict,
)

__all__ = ["AGENT_KINDS", "AGGREGATE_FILE", "BUDGETS", "ENV_BUDGETS", "EXAMPLE_FILE",
           "FIXED_KINDS", "PROFILE_PLOT", "RESIDUAL_RUNGS", "TUNED_FILE", "EvalShard",
           "Report", "ResidualRung", "TrainJob", "TrainedRun", "agent_group", "agent_label",
           "agent_runs", "aggregate_across_seeds", "best_policies", "budget_of",
           "check_course", "compare", "comparison_root", "default_out", "evaluate_all",
           "evaluate_shard", "lineup", "no_toe_note", "report", "residual_base", "run_name",
           "seed_scores", "train_agents", "train_one", "training_seeds", "tune", "verdict"]
