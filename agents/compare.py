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
are independent jobs, run through an executor (:mod:`agents.executor`: in this process,
local worker processes, or Ray); the same seeds give the same figures on every executor.

:func:`compare` runs the four in order. By default everything goes under ``runs/``
(ignored by git): the report to ``runs/compare/ENV-BUDGET/report``. The committed reports
in ``docs/compare/`` are written with an explicit ``--out``.

Budgets (``--budget``): ``tiny`` (seconds; for tests and CI, says nothing about the
policies; 1 training seed), ``quick`` (default; 3 seeds of PPO 150k steps, 20 held-out
episodes per slope bin) and ``long`` (5 seeds of PPO 600k, SAC/TD3 100k when asked, 40 per
bin); :data:`ENV_BUDGETS` changes them for an env id. ``--seeds N`` overrides the budget's
number of seeds. An env whose slope is fixed has one slope bin
(:func:`agents.conditions.bin_edges`) and no "hand-tuned per slope" rung.

The residual rung (ToeWalkerPlanar-v0: "PPO residual on ..."): an agent that learns a
bounded correction to fixed heights (agents/residual.py), trained when its algorithm is
among ``algos``. Its base is the tuning stage's global or per-slope heights, whichever
walked further on the tuning set's validation part, episodes the heights were not fitted
on (:func:`residual_base`; the held-out set never chooses); each run dir keeps a copy of
those heights, so it reloads by itself and is retrained when a new tuning changes them.

``--course``: every policy is evaluated on the held-out course instead (the same episodes
with the slope changing along each one: ``evaluation_set(..., course=True)``,
agents/conditions.py ``COURSES``; planar id only). Tuning and training are unchanged (the
same runs serve both tasks); the report goes to ``RUNS/compare/ENV-BUDGET/report-course``
by default and its title says the course.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import toe_env
from toe_env.fileio import savefig_atomic

from .conditions import COURSES, DEFAULT_ENV, ConditionSet, check_training_seed, evaluation_set
from .evaluate import (
    format_table,
    make_env,
    policy_env_kwargs,
    rollout,
    run_policy,
    write_results,
)
from .fileio import OutputPathError, RunLock, check_writable_dir
from .hand_tuning import better_on_validation, summary_line, tune_heights
from .jsonfiles import write_json, write_output
from .policies.base import Policy, PolicyError, format_height, walker_kwargs
from .policies.fixed import heights_file_spec, load_heights_json, no_toe_policy
from .policies.registry import load_policy, make_base
from .policies.residual import ResidualPolicy
from .policies.sb3 import SB3Policy
from .rundir import (
    BASE_FILE,
    RunDirError,
    command_line,
    completed_timesteps,
    read_run_config,
    versions,
)
from .train import TrainResult, load_hyperparams, resume, train

BUDGETS = {
    # tiny: seconds, for tests and CI; too small to tell the policies apart
    "tiny": {"timesteps": {"ppo": 2048, "sac": 600, "td3": 600, "tqc": 600, "crossq": 600,
                           "ars": 2048}, "eval_per_bin": 2,
             "tune_per_bin": 2, "n_coarse": 3, "n_fine": 2, "seeds": 1, "bootstrap_reps": 200},
    # bootstrap_reps: replications of the stratified bootstraps across seeds (report stage)
    # quick: the README's main job; 3 seeds (the fewest the statistics across seeds ask
    # for), two at a time on 2 cores (PPO ~2,000 env steps/s on one quiet core, docs/agents.md)
    "quick": {"timesteps": {"ppo": 150_000, "sac": 10_000, "td3": 10_000, "tqc": 10_000,
                            "crossq": 10_000, "ars": 150_000}, "eval_per_bin": 20,
              "tune_per_bin": 8, "n_coarse": 9, "n_fine": 5, "seeds": 3,
              "bootstrap_reps": 2000},
    "long": {"timesteps": {"ppo": 600_000, "sac": 100_000, "td3": 100_000, "tqc": 100_000,
                           "crossq": 100_000, "ars": 600_000}, "eval_per_bin": 40,
             "tune_per_bin": 16, "n_coarse": 13, "n_fine": 7, "seeds": 5,
             "bootstrap_reps": 2000},
}

TUNED_FILE = "hand_tuned_heights.json"
EXAMPLE_FILE = "example_trajectories.json"
AGGREGATE_FILE = "aggregate.json"
PROFILE_PLOT = "performance_profile.png"
#: Policy kinds (``as_dict()["kind"]``) that stand for fixed heights, and for trained agents.
FIXED_KINDS = ("fixed", "slope_schedule")
AGENT_KINDS = ("sb3", "residual")


@dataclass(frozen=True)
class ResidualRung:
    """A residual rung (agents/residual.py): ``algo`` learns a correction of at most
    ``scale`` action units [-1, 1 = the ends of a pin's range] added to the fixed heights
    ``base``, deciding at ``decision`` (the env's ``decision`` argument). ``base`` is a
    residual base spec, set by the comparison from its tuning stage
    (:func:`residual_base`)."""

    algo: str
    decision: str
    scale: float
    base: str | None = None


#: The residual rung of an env id's comparison, trained with the same seeds and
#: timesteps as ``algo``'s plain runs when ``algo`` is among the compared algorithms.
#: ToeWalkerPlanar-v0: PPO at the heel strike, scale 0.2 (agents.residual.DEFAULT_SCALE):
#: on the per-slope heights, 2 seeds at the quick budget, held-out IQM 132.7 at the strike
#: against 107.9 at mid-stance (docs/agents.md, "Headroom on the planar default"). The 3D
#: ids and the treadmill have none (their reports are unchanged).
RESIDUAL_RUNGS: dict[str, ResidualRung] = {
    "ToeWalkerPlanar-v0": ResidualRung("ppo", decision="strike", scale=0.2),
}


#: Budget entries that differ for one env id, merged over :data:`BUDGETS` (``timesteps``
#: entry by entry). TreadmillWalker-v0: one env step is one walking step of the PyBullet
#: walker, about 60 env steps per second of one core (not ~2,000), an episode up to 300
#: of them (about 5 s of a core), and its slope is fixed, so the held-out and tuning sets
#: have one slope bin, all their episodes in it. The quick budget ends within 10 minutes
#: on 2 free cores, the long within about 45 (docs/bullet.md, "The comparison").
ENV_BUDGETS: dict[str, dict[str, dict]] = {
    "TreadmillWalker-v0": {
        "quick": {"timesteps": {"ppo": 3_072}, "eval_per_bin": 20, "tune_per_bin": 4,
                  "n_coarse": 4, "n_fine": 1},
        "long": {"timesteps": {"ppo": 20_480}, "eval_per_bin": 40, "tune_per_bin": 8,
                 "n_coarse": 6, "n_fine": 3},
    },
}


def budget_of(budget: str, env_id: str | None = None) -> dict:
    """The entries of ``budget``, with those of :data:`ENV_BUDGETS` for ``env_id`` over them."""
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}; known: {', '.join(BUDGETS)}")
    base: dict[str, Any] = BUDGETS[budget]
    over: dict[str, Any] = ENV_BUDGETS.get(str(env_id), {}).get(budget, {})
    return {**base, **over, "timesteps": {**base["timesteps"], **over.get("timesteps", {})}}


def comparison_root(env_id: str, budget: str, runs_root: str | Path = "runs") -> Path:
    """``RUNS/compare/ENV-BUDGET``: the training runs of this comparison."""
    return Path(runs_root) / "compare" / f"{env_id}-{budget}"


def default_out(env_id: str, budget: str, runs_root: str | Path = "runs",
                course: bool = False) -> Path:
    """The report folder when none is given: ``RUNS/compare/ENV-BUDGET/report``
    (``report-course`` with ``course``)."""
    return comparison_root(env_id, budget, runs_root) / ("report-course" if course else "report")


def check_course(env_id: str, course: bool) -> None:
    """Refuse ``--course`` (a :class:`ValueError` naming it) for an env id without a
    held-out course in :data:`agents.conditions.COURSES`."""
    if course and env_id not in COURSES:
        raise ValueError(f"--course: no held-out course for {env_id!r} (only "
                         f"{', '.join(COURSES)} takes a slope course); drop --course")


def _say(msg: str) -> None:
    print(f"[compare] {msg}", flush=True)


# --------------------------------------------------------------------------------------
# Stage 1: tune.

def tune(env_id: str, budget: str, out: str | Path, progress: bool = True,
         executor=None) -> dict:
    """Hand-tune fixed heights on the tuning set (each height a job of ``executor``,
    default this process); writes and returns ``out/TUNED_FILE``."""
    b = budget_of(budget, env_id)
    _say(f"{env_id}, budget {budget}: tuning fixed heights")
    doc = tune_heights(env_id, n_coarse=b["n_coarse"], n_fine=b["n_fine"],
                       n_per_bin=b["tune_per_bin"], progress=progress,
                       out=Path(out) / TUNED_FILE, executor=executor)
    _say(summary_line(doc))
    return doc


# --------------------------------------------------------------------------------------
# Stage 2: train.

@dataclass
class TrainedRun:
    """One agent's training run: where it is, how far it got, whether it was reused."""

    algo: str
    seed: int
    run_dir: Path
    num_timesteps: int
    seconds: float
    reused: bool
    residual: bool = False


def run_name(algo: str, seed: int, residual: bool = False) -> str:
    """The folder name of one training run under :func:`comparison_root`
    (``ppo_seed0``; ``ppo_residual_seed0`` for the residual rung's)."""
    return f"{algo}{'_residual' if residual else ''}_seed{seed}"


def residual_base(out: str | Path) -> str:
    """The residual rung's base: the hand-tuned heights in ``out/TUNED_FILE``, global
    (``FILE``) or per slope (``FILE:per-slope``), whichever walked further on the
    validation part of the tuning set (:func:`agents.hand_tuning.better_on_validation`:
    neither the episodes the heights were fitted on, where the per-slope heights win by
    construction, nor the held-out set). A :class:`agents.policies.PolicyError` naming
    the file if it has no validation scores (written before the tuning set had a
    validation part)."""
    path = Path(out) / TUNED_FILE
    load_heights_json(path)  # (a PolicyError naming the file if it is not one)
    per_slope = better_on_validation(json.loads(path.read_text()), path) == "per_slope"
    return f"{path.resolve()}{':per-slope' if per_slope else ''}"


def training_seeds(seed: int, n_seeds: int) -> list[int]:
    """The ``n_seeds`` training seeds ``seed, seed + 1, ...``, each checked to lie outside
    the held-out and tuning seed ranges."""
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"seeds must be a positive integer, got {n_seeds!r}")
    seeds = [seed + i for i in range(n_seeds)]
    for s in seeds:
        check_training_seed(s)
    return seeds


@dataclass(frozen=True)
class TrainJob:
    """One training run for an executor (picklable: plain values only)."""

    env_id: str
    algo: str
    seed: int
    run_dir: Path
    n_timesteps: int
    progress: bool
    fresh: bool
    residual: ResidualRung | None = None


def train_one(job: TrainJob) -> TrainedRun:
    """Run one :class:`TrainJob` (in whichever process the executor picked), holding the run
    dir's lock from the decision to reuse/resume/delete it to the end of training."""
    t = time.time()
    # a job's messages go to stderr: in a worker process, stdout is the terminal's own,
    # past the parent's redirection of everything but the JSON document (--json)
    with contextlib.redirect_stdout(sys.stderr), RunLock(job.run_dir):
        res, reused = _train_or_reuse(job.env_id, job.algo, job.run_dir, job.n_timesteps,
                                      job.seed, job.progress, job.fresh, job.residual)
    return TrainedRun(job.algo, job.seed, job.run_dir, int(res.num_timesteps),
                      time.time() - t, reused, job.residual is not None)


def train_agents(env_id: str, budget: str, algos=("ppo",), runs_root: str | Path = "runs",
                 seed: int = 0, progress: bool = True, fresh: bool = False,
                 n_seeds: int | None = None, executor=None,
                 residual: ResidualRung | None = None) -> dict[str, TrainedRun]:
    """Train each of ``algos`` with each of ``training_seeds(seed, n_seeds)`` (default the
    budget's number of seeds) for the budget's timesteps into
    ``comparison_root(...)/<algo>_seed<S>`` (reusing or resuming what is there unless
    ``fresh``), and the ``residual`` rung (its ``base`` set) with the same seeds and its
    algorithm's timesteps into ``<algo>_residual_seed<S>``; the runs as jobs of
    ``executor`` (default: one after the other in this process). Returns the runs by
    :func:`run_name`, in (algo, seed) order, the residual rung's last. A residual base
    that cannot be built is a ValueError naming it, before any training."""
    from .executor import SerialExecutor

    b = budget_of(budget, env_id)
    seeds = training_seeds(seed, b["seeds"] if n_seeds is None else n_seeds)
    root = comparison_root(env_id, budget, runs_root)
    executor = executor if executor is not None else SerialExecutor()
    # SB3's own progress bars only when the runs take turns in this process
    bars = progress and executor.workers == 1
    jobs = [TrainJob(env_id, algo, s, root / run_name(algo, s), b["timesteps"][algo], bars,
                     fresh) for algo in algos for s in seeds]
    names = [a.upper() for a in algos]
    if residual is not None:
        if residual.base is None:
            raise ValueError("the residual rung needs its base (residual_base)")
        make_base(residual.base, env_id)  # (a bad base: its error, before any training)
        jobs += [TrainJob(env_id, residual.algo, s, root / run_name(residual.algo, s, True),
                          b["timesteps"][residual.algo], bars, fresh, residual) for s in seeds]
        names.append(f"{residual.algo.upper()} residual")
    _say(f"training {len(jobs)} runs ({', '.join(names)} x seeds "
         f"{', '.join(map(str, seeds))}) on {executor!r}")
    runs = executor.map(train_one, jobs, desc="train", progress=progress)
    return {run_name(r.algo, r.seed, r.residual): r for r in runs}


def _train_or_reuse(env_id, algo, rd: Path, n: int, seed: int, progress: bool, fresh: bool,
                    residual: ResidualRung | None = None):
    """Train ``algo`` into ``rd`` (as the ``residual`` rung if given); unless ``fresh``, a
    complete run of the same env, algo, seed, budget, residual base heights and scale and
    package version there is reused, and a cut-off one is resumed, so a comparison that
    was interrupted loses no training. Returns (result, reused)."""
    from toe_env import __version__

    what = f"{algo.upper()}{' residual' if residual is not None else ''} seed {seed}"
    if not fresh and (rd / "config.yml").exists():
        try:
            cfg = read_run_config(rd)
            made_by = json.loads((rd / "versions.json").read_text()).get("toe_env")
        except (RunDirError, OSError, ValueError):
            cfg, made_by = {}, None
        wanted = _hyperparams(algo, env_id, n, residual)
        same = (cfg.get("env_id") == env_id and cfg.get("algo") == algo
                and int(cfg.get("seed", -1)) == seed and int(cfg.get("n_timesteps", -1)) == n
                and cfg.get("hyperparams") == wanted and made_by == __version__
                and _same_residual(rd, cfg.get("residual"), residual))
        # complete = state.json says so and the final files read whole (a damaged
        # model.zip is written again from the newest intact checkpoint by the resume)
        done = completed_timesteps(rd, n, bool(cfg.get("normalize"))) if same else None
        if done is not None:
            _say(f"reusing the complete {what} run in {rd} ({done} steps; --fresh retrains)")
            return TrainResult(rd, done, 0.0), True
        if same:
            _say(f"resuming the cut-off {what} run in {rd}")
            return resume(rd, progress=progress), False
    if (rd / "config.yml").exists():
        shutil.rmtree(rd)
    as_rung: dict = {} if residual is None else {
        "extra_env_kwargs": {"decision": residual.decision}, "residual": residual.base,
        "residual_scale": residual.scale}
    _say(f"training {what} for {n} timesteps"
         + ("" if residual is None else f" on {residual.base}"))
    return train(env_id, algo, run_dir=rd, n_timesteps=n, seed=seed, progress=progress,
                 **as_rung), False


def _hyperparams(algo: str, env_id: str, n: int, residual: ResidualRung | None) -> dict:
    """The hyperparameters :func:`agents.train.train` keeps in config.yml for this run."""
    raw = {**load_hyperparams(algo, env_id), "n_timesteps": n}
    if residual is not None:
        raw["env_kwargs"] = {**(raw.get("env_kwargs") or {}), "decision": residual.decision}
    return raw


def _same_residual(rd: Path, cfg_residual: dict | None, residual: ResidualRung | None) -> bool:
    """Whether a run dir's config.yml ``residual`` entry is the rung ``residual`` (both
    None for a plain run): the same scale, and base heights that equal those of the rung's
    base file (the run dir keeps a copy, agents.residual.BASE_FILE)."""
    if residual is None or cfg_residual is None:
        return residual is None and cfg_residual is None
    spec = heights_file_spec(str(residual.base))
    if spec is None or cfg_residual.get("scale") != residual.scale:
        return False
    kept = BASE_FILE + (":per-slope" if spec[1] else "")
    try:
        return (cfg_residual.get("base") == kept and make_base(kept, None, rd).as_dict()
                == make_base(str(residual.base), None).as_dict())
    except (PolicyError, OSError):
        return False


# --------------------------------------------------------------------------------------
# Stage 3: evaluate.

def lineup(env_id: str, out: str | Path, run_dirs: dict[str, str | Path],
           cset: ConditionSet) -> list[tuple[str, Policy]]:
    """The compared policies, in report order, each with its :func:`load_policy` spec
    (what an evaluation job in another process rebuilds it from): no toe, the paper's toe,
    the hand-tuned heights of ``out`` (global, and per slope where the held-out set ``cset``
    has several slope bins: on an env whose slope is fixed there is nothing to retune
    per slope), the LQR controllers (at the strike, at mid-stance) where they can be built
    on this env, then one SB3 agent per run dir (named by algo and seed)."""
    tuned = Path(out) / TUNED_FILE
    specs = ["none", "paper", str(tuned)] + ([f"{tuned}:per-slope"] if len(cset.bins) > 1
                                             else [])
    entries = [(spec, load_policy(spec, env_id)) for spec in specs]
    lqr = _lqr_policy(env_id, cset)
    if lqr is not None:
        entries.append(("lqr", lqr))
    for rd in run_dirs.values():
        with RunLock(rd):
            pol = load_policy(str(rd), env_id)
        seed = int(read_run_config(rd)["seed"])
        agent = pol.agent if isinstance(pol, ResidualPolicy) else pol
        assert isinstance(agent, SB3Policy)  # (a run dir)
        kind = " residual" if isinstance(pol, ResidualPolicy) else ""
        pol.name = f"{agent.algo.upper()}{kind} seed {seed} ({agent.model.num_timesteps} steps)"
        entries.append((str(rd), pol))
    return entries


@dataclass(frozen=True)
class EvalShard:
    """One policy on a slice of the held-out set, for an executor (picklable)."""

    env_id: str
    spec: str
    name: str
    cset: ConditionSet


def evaluate_shard(shard: EvalShard) -> list:
    """The episodes of one :class:`EvalShard`: the policy rebuilt from its spec and name."""
    with contextlib.redirect_stdout(sys.stderr):  # as in train_one
        pol = load_policy(shard.spec, shard.env_id)
        pol.name = shard.name
        return run_policy(shard.env_id, pol, shard.cset)


def _shards(env_id: str, entries, cset: ConditionSet, workers: int) -> list[EvalShard]:
    """Each policy's episodes cut into slices so that there are at least twice as many
    jobs as workers (one slice per policy for one worker). Every episode is reset with its
    own seed, so how the set is cut does not change a result."""
    per_policy = min(len(cset), max(1, math.ceil(2 * workers / len(entries)))) \
        if workers > 1 else 1
    bounds = np.linspace(0, len(cset), per_policy + 1).round().astype(int)
    return [EvalShard(env_id, spec, pol.name,
                      dataclasses.replace(cset, conditions=cset.conditions[a:b]))
            for spec, pol in entries for a, b in itertools.pairwise(bounds.tolist()) if b > a]


def evaluate_all(env_id: str, budget: str, out: str | Path,
                 run_dirs: dict[str, str | Path] | None = None, progress: bool = True,
                 executor=None, course: bool = False) -> dict:
    """Every policy of :func:`lineup` on the budget's held-out set (the held-out course
    with ``course``; as shards on ``executor``, default this process), plus example
    trajectories of the best fixed heights and the best agent run; writes the files of
    :func:`agents.evaluate.write_results` and ``EXAMPLE_FILE`` in ``out``; returns the
    summary document."""
    from .executor import SerialExecutor

    b = budget_of(budget, env_id)
    out = Path(out)
    run_dirs = {k: Path(rd) for k, rd in (run_dirs or {}).items()}
    executor = executor if executor is not None else SerialExecutor()
    cset = evaluation_set(env_id, n_per_bin=b["eval_per_bin"], course=course)
    entries = lineup(env_id, out, run_dirs, cset)
    policies = [pol for _, pol in entries]
    shards = _shards(env_id, entries, cset, executor.workers)
    _say(f"evaluating {len(policies)} policies on {len(cset)} {cset.name} episodes "
         f"({len(shards)} jobs)")
    episodes = [e for eps in executor.map(evaluate_shard, shards, desc="evaluate",
                                          progress=progress) for e in eps]
    meta = [p.as_dict() for p in policies]
    for m in meta:
        if m["kind"] in AGENT_KINDS:
            m["seed"] = int(read_run_config(_agent(m)["run_dir"])["seed"])
    doc = write_results(out, episodes, cset, meta,
                        extra={"budget": budget,
                               "algos": list(dict.fromkeys(_agent(m)["algo"] for m in meta
                                                           if m["kind"] in AGENT_KINDS)),
                               "run_dirs": {k: str(rd) for k, rd in run_dirs.items()},
                               "versions": versions()})
    best_fixed, best_agent = best_policies(doc["summary"], meta)
    by_name = {p.name: p for p in policies}
    example = next(c for c in cset.conditions if c.bin == len(cset.bins) // 2)
    trajs, structure = {}, {}
    for name in [best_fixed] + ([best_agent] if best_agent else []):
        pol = by_name[name]
        ex_env = make_env(env_id, {**cset.env_kwargs, **policy_env_kwargs(pol, env_id)})
        try:
            trajs[name] = rollout(ex_env, pol, example, record=True).trajectory
            # which entries of the recorded observations are what (envs that name them)
            structure = {k: [sl.start, sl.stop] for k, sl in
                         ex_env.unwrapped.interface.observation_structure.items()}
        finally:
            ex_env.close()
    write_json(out / EXAMPLE_FILE, {"condition": {"slope": example.slope, "seed": example.seed},
                                    "observation_structure": structure,
                                    "trajectories": trajs}, indent=1)
    return doc


def _lqr_policy(env_id: str, cset: ConditionSet):
    """The model-based LQR controller (named ``lqr``) when it can be built on this env (it
    needs a periodic gait to linearise about: the analytic envs' gait families), else
    None with the reason printed."""
    if env_id not in toe_env.ANALYTIC_ENV_IDS:
        return None
    pol = load_policy("lqr", env_id)
    env = make_env(env_id, cset.env_kwargs)
    try:
        env.reset(seed=0, options=cset.conditions[0].options_for(env_id))
        pol.reset(env)
    except PolicyError as exc:
        _say(f"no lqr controller on {env_id}: {exc}")
        return None
    finally:
        env.close()
    return pol


def _overall(rows) -> dict[str, dict]:
    return {r["policy"]: r for r in rows if r["condition"] == "all"}


def _mean(r: dict) -> float:
    v = r["mean_steps"]
    return -math.inf if v is None or not math.isfinite(v) else float(v)


def best_policies(rows, policies_meta) -> tuple[str, str | None]:
    """(best fixed heights, best agent or None) by mean steps over all slopes; ties go to
    the one listed first."""
    overall = _overall(rows)
    fixed = [m["name"] for m in policies_meta if m["kind"] in FIXED_KINDS]
    agents = [m["name"] for m in policies_meta if m["kind"] in AGENT_KINDS]
    best_fixed = max(fixed, key=lambda n: _mean(overall[n]))
    best_agent = max(agents, key=lambda n: _mean(overall[n])) if agents else None
    return best_fixed, best_agent


def seed_scores(doc: dict) -> dict[str, np.ndarray]:
    """The score matrices of :mod:`agents.aggregate` from a summary document: one column
    per slope bin (a score = the mean steps walked in that bin), one row per run. Each
    policy that is not a trained agent is one run under its own name; each algorithm's
    agent seeds are the runs of ``"ALGO (N seeds)"``."""
    rows, meta = doc["summary"], doc["policies"]
    bins = sorted({r["bin"] for r in rows if r["condition"] != "all"})
    per_bin = {(r["policy"], r["bin"]): r["mean_steps"] for r in rows if r["condition"] != "all"}

    def vector(name: str) -> list[float]:
        return [per_bin[(name, b)] for b in bins]

    scores = {m["name"]: np.array([vector(m["name"])]) for m in meta
              if m["kind"] not in AGENT_KINDS}
    for label, names in agent_runs(meta).items():
        scores[agent_group(label, len(names))] = np.array([vector(n) for n in names])
    return scores


def _agent(m: dict) -> dict:
    """The trained agent's entry of a policy's metadata (a residual run's is nested)."""
    return m["agent"] if m["kind"] == "residual" else m


def agent_label(m: dict) -> str:
    """What an agent run's seeds are grouped under: its algorithm, ``"PPO"``, or for a
    residual run ``"PPO residual on <base>"``."""
    algo = _agent(m)["algo"].upper()
    return f"{algo} residual on {m['base']['name']}" if m["kind"] == "residual" else algo


def agent_runs(meta) -> dict[str, list[str]]:
    """The agent runs' names by :func:`agent_label`, in report order."""
    runs: dict[str, list[str]] = {}
    for m in meta:
        if m["kind"] in AGENT_KINDS:
            runs.setdefault(agent_label(m), []).append(m["name"])
    return runs


def agent_group(label: str, n_seeds: int) -> str:
    """The name of an agent's seeds taken together, e.g. ``"PPO (3 seeds)"``."""
    return f"{label} ({n_seeds} seed{'s' if n_seeds != 1 else ''})"


def aggregate_across_seeds(doc: dict) -> dict:
    """IQM with stratified-bootstrap CIs and P(better than the best fixed heights) for
    every policy and every algorithm's seeds (:func:`seed_scores`); the document that
    :func:`report` writes to ``AGGREGATE_FILE``."""
    from . import aggregate

    best_fixed, _ = best_policies(doc["summary"], doc["policies"])
    scores = seed_scores(doc)
    agents = [k for k in scores if k not in {m["name"] for m in doc["policies"]}]
    reps = budget_of(doc["budget"], doc["env_id"])["bootstrap_reps"]
    return {"score": "mean steps walked per slope bin (one column per bin, one row per "
                     "training seed; fixed heights and LQR: one run)",
            "baseline": best_fixed, "bootstrap": {"reps": reps, "seed": 0, "level": 0.95,
                                                  "kind": "stratified"},
            "rows": aggregate.summary_rows(scores, best_fixed, candidates=agents, reps=reps)}


def verdict(rows, policies_meta, aggregate_rows) -> str:
    """Who won, in one paragraph, across training seeds: the algorithm with the best IQM
    against the best fixed heights, and whether the goal (agents at least twice the best
    fixed heights, the agents' IQM CI above the fixed heights' IQM) is met. A single
    training seed gives no verdict (it says so)."""
    overall = _overall(rows)
    best_fixed, _ = best_policies(rows, policies_meta)
    f = overall[best_fixed]
    agg = {r["policy"]: r for r in aggregate_rows}
    fixed_text = (f"best fixed heights {best_fixed}: IQM over slope bins "
                  f"{_num(agg[best_fixed]['iqm'])} steps (held-out mean "
                  f"{_num(f['mean_steps'])} [{_num(f['ci_low'])}, {_num(f['ci_high'])}])")
    runs = agent_runs(policies_meta)
    if not runs:
        return f"No agent was trained; {fixed_text}."
    label, best = max(((lb, agent_group(lb, len(n))) for lb, n in runs.items()),
                      key=lambda g: agg[g[1]]["iqm"])
    a, fixed_iqm = agg[best], agg[best_fixed]["iqm"]
    ratio = a["iqm"] / fixed_iqm if fixed_iqm > 0 else math.inf
    above = a["iqm_ci_low"] > fixed_iqm
    one_seed = a["runs"] < 2
    judged = "met." if ratio >= 2 and above and not one_seed else "NOT met."
    return (("One training seed: a single run is no verdict (use --seeds 3 or more). "
             if one_seed else "")
            + f"Best agent {best}: IQM {_num(a['iqm'])} steps [{_num(a['iqm_ci_low'])}, "
            f"{_num(a['iqm_ci_high'])}] over seeds and slope bins; {fixed_text}. "
            f"P({label} run > {best_fixed}) = {_num(a['p_improve'], '.2f')} "
            f"[{_num(a['p_ci_low'], '.2f')}, {_num(a['p_ci_high'], '.2f')}]. "
            f"Ratio of IQMs {ratio:.2f}; the agent's IQM CI is "
            f"{'above' if above else 'not above'} the fixed heights' IQM. "
            f"Goal (agent at least twice the best fixed heights, CI above them) {judged}")


def _num(x, fmt: str = ".1f") -> str:
    return "n/a" if x is None or not math.isfinite(x) else format(x, fmt)


# --------------------------------------------------------------------------------------
# Stage 4: report.

@dataclass
class Report:
    """What :func:`report` wrote, and what the terminal shows at the end."""

    out: Path
    table: str
    verdict: str
    aggregate: list[dict]
    aggregate_table: str


def report(out: str | Path, timings: dict | None = None, reused=()) -> Report:
    """Write ``out/README.md``, ``steps_vs_slope.png``, ``example_trajectories.png``,
    ``AGGREGATE_FILE`` and ``PROFILE_PLOT`` from the files of :func:`tune` and
    :func:`evaluate_all` in ``out``. ``timings`` [s] per stage and the runs that were
    ``reused`` go into its "Time" section."""
    out = Path(out)
    doc = json.loads((out / "summary.json").read_text())
    tuned = json.loads((out / TUNED_FILE).read_text())
    example = json.loads((out / EXAMPLE_FILE).read_text())
    cset = ConditionSet.from_dict(doc["condition_set"])
    rows, meta = doc["summary"], doc["policies"]
    agg = aggregate_across_seeds(doc)
    write_json(out / AGGREGATE_FILE, agg)
    text = verdict(rows, meta, agg["rows"])
    _plot_steps(out, rows, cset)
    _plot_example(out, example)
    _plot_profiles(out, doc)
    agg_table = _aggregate_table(agg)
    _write_readme(out, doc, tuned, cset, text, timings or {}, reused, agg_table)
    return Report(out, format_table(rows, "all"), text, agg["rows"], agg_table)


def _aggregate_table(agg: dict) -> str:
    from .aggregate import format_summary

    return format_summary(agg["rows"], agg["baseline"])


def _plot_profiles(out: Path, doc: dict) -> None:
    import gymnasium as gym

    import toe_env  # noqa: F401  (registers the ids)

    from .aggregate import plot_performance_profiles

    limit = gym.spec(doc["env_id"]).max_episode_steps
    if limit is None:  # (the profile's thresholds run up to the episode's step limit)
        raise ValueError(f"env {doc['env_id']!r} has no max_episode_steps to plot the "
                         f"performance profiles up to")
    plot_performance_profiles(
        seed_scores(doc), out / PROFILE_PLOT, max_score=limit,
        reps=budget_of(doc["budget"], doc["env_id"])["bootstrap_reps"],
        title=f"{doc['env_id']}: runs x slope bins, 95 % bootstrap bands")


def _floats(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _plot_steps(out: Path, rows, cset: ConditionSet) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    # (the policies side by side; 0.02 deg apart where all episodes share one slope)
    dodge = 0.004 * math.degrees(cset.bin_edges[-1] - cset.bin_edges[0]) or 0.02
    for i, n in enumerate(names):
        rs = [r for r in rows if r["policy"] == n and r["condition"] != "all"]
        x = _floats(r["slope_deg"] for r in rs) + (i - len(names) / 2) * dodge
        y = _floats(r["mean_steps"] for r in rs)
        err = np.array([y - _floats(r["ci_low"] for r in rs),
                        _floats(r["ci_high"] for r in rs) - y])
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=n)
    ax.set_xlabel("slope [deg]")
    ax.set_ylabel("steps walked (mean, 95 % bootstrap CI)")
    ax.set_title(f"{cset.env_id}: held-out set, {len(cset)} episodes per policy")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save_figure(fig, out / "steps_vs_slope.png")


def _plot_example(out: Path, example: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theta = example.get("observation_structure", {}).get("theta")
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    for name, tr in example["trajectories"].items():
        steps = [s["step"] for s in tr]
        toe = 1000 * _floats(s.get("toe_height") for s in tr)
        axes[0].plot(steps, toe, marker=".", label=name)
        arch = 1000 * _floats(s.get("arch_height") for s in tr)
        if not np.isnan(arch).all():
            axes[0].plot(steps, arch, ls="--", marker=".", label=f"{name}: arch")
        axes[1].plot(steps, _floats(s.get("step_length") for s in tr), marker=".", label=name)
        if theta is not None:
            axes[2].plot(steps, _floats(s["obs"][theta[0]] for s in tr), marker=".", label=name)
    axes[0].set_ylabel("height on stance foot [mm]")
    axes[1].set_ylabel("step length [m]")
    axes[2].set_ylabel("theta after strike [rad]" if theta is not None
                       else "(no theta in this env's observation)")
    axes[2].set_xlabel("step")
    axes[0].legend(fontsize=7)
    c = example["condition"]
    axes[0].set_title(f"example: slope {math.degrees(c['slope']):.3f} deg, seed {c['seed']}")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    _save_figure(fig, out / "example_trajectories.png")


def _save_figure(fig, path: Path) -> None:
    """``fig`` saved to ``path`` atomically and closed; OutputPathError when it cannot be
    written (the report's data files are written before, so they are kept)."""
    import matplotlib.pyplot as plt

    try:
        savefig_atomic(fig, path, dpi=120)
    except OSError as exc:
        raise OutputPathError(f"could not write {path} ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)


def _step_limit(env_id: str) -> str:
    """The registered step limit of ``env_id`` (``max_episode_steps``), as text."""
    import gymnasium as gym

    import toe_env  # noqa: F401  (registers the ids)

    limit = gym.spec(env_id).max_episode_steps
    return "none" if limit is None else f"{limit:,}"


def no_toe_note(env_id: str, row: dict) -> str:
    """The report's note on how "no toe" retracts its pins on ``env_id`` (in the analytic
    env itself, the first stance included; on the treadmill by its action, from the first
    heel strike on), with its contact counts from its summary ``row``."""
    contacts = (f"toe contacts in its episodes: {row['toe_contacts']}, arch contacts: "
                f"{row['arch_contacts']}")
    if walker_kwargs(no_toe_policy(), env_id):
        return ("Note: 'no toe' retracts both pins in the env itself (`retracted=('toe', "
                f"'arch')`), the first stance included; {contacts}. Every other policy "
                "starts from the same state with the env's default first-stance heights; "
                "the policies differ from the first heel strike on.")
    return ("Note: every policy, 'no toe' included, starts from the same state with the "
            "env's launch pins on the first stance foot; from the first heel strike on 'no "
            "toe' sets both pins to the top of their travel (retracted: out of the belt's "
            f"reach); {contacts} (the first stances' included).")


def _slopes_text(cset: ConditionSet) -> str:
    """How many slopes the held-out set has, e.g. ``"5 slopes"`` or, where the env's slope
    is fixed, ``"one slope, 5.50 deg: the env's slope is fixed"``."""
    if cset.bin_edges[0] != cset.bin_edges[-1]:
        return f"{len(cset.bins)} slopes"
    return f"one slope, {cset.bin_label(cset.bins[0])}: the env's slope is fixed"


def _write_readme(out: Path, doc: dict, tuned: dict, cset: ConditionSet, verdict_text: str,
                  timings: dict, reused, agg_table: str) -> None:
    rows = doc["summary"]
    kwargs = ", ".join(f"{k}={v}" for k, v in cset.env_kwargs.items()) or "none"
    on_course = cset.name == "course"
    held_out = (f"Held-out course: {len(cset)} episodes per policy ({len(cset.bins)} start "
                "slopes, the slope changing along each episode: docs/env.md, \"Slope "
                "courses\"; a slope bin is that of the start slope" if on_course else
                f"Held-out set: {len(cset)} episodes per policy ({_slopes_text(cset)}")
    lines = [f"# Agents against hand-tuned heights: {doc['env_id']} ({doc['budget']} budget"
             + (", held-out slope course)" if on_course else ")"),
             "", "Made by:", "", "```", command_line(), "```", "",
             (f"{held_out}, seeds from 1_000_000, env kwargs {kwargs}); see "
              "agents/conditions.py. Steps walked = completed heel strikes; limit "
              f"{_step_limit(doc['env_id'])}."), "",
             "## Across training seeds", "",
             ("Agarwal et al. (2021), with rliable (agents/aggregate.py): per policy, the "
              "interquartile mean (IQM) of its mean steps per slope bin over all its runs "
              "(training seeds) and bins, with a 95 % stratified-bootstrap CI (runs "
              "resampled within each bin), and for the agents P(better than the best "
              "fixed heights): the chance that one of its runs walks further than the "
              "baseline in a random bin (ties count half). Fixed heights and LQR are deterministic on the "
              f"held-out set: one run each. Performance profile: {PROFILE_PLOT}."), "",
             agg_table, "## All slopes (each seed its own row)", "", format_table(rows, "all")]
    several = len(cset.bins) > 1  # (one bin: its table is the one above)
    if several:
        lines += ["## Per slope bin", ""]
        for b in cset.bins:
            lines += [f"### {cset.bin_label(b)}", "", format_table(rows, cset.bin_label(b))]
    per_bin = "; ".join(f"bin {p['bin']}: toe {format_height(p['toe'])}"
                        + ("" if p["arch"] is None else f", arch {format_height(p['arch'])}")
                        for p in tuned["per_slope"])
    lines += ["## Hand-tuned heights", "", summary_line(tuned), ""]
    lines += [f"Per slope bin: {per_bin}", ""] if several else []
    lines += ["## Verdict", "", verdict_text, ""]
    nt = _overall(rows).get("no toe")
    if nt is not None:
        lines += [no_toe_note(doc["env_id"], nt), ""]
    if timings:
        lines += ["## Time", "", ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
                  + (f" (reused complete runs of this budget, their training time not "
                     f"included: {', '.join(reused)})" if reused else ""), ""]
    lines += [("Files: summary.csv / summary.json (per policy and slope bin), episodes.csv, "
               f"{AGGREGATE_FILE} (across seeds), {PROFILE_PLOT}, {TUNED_FILE}, "
               "steps_vs_slope.png, example_trajectories.png/json."), ""]
    write_output(out / "README.md", "\n".join(lines))


# --------------------------------------------------------------------------------------

def compare(env_id: str = DEFAULT_ENV, budget: str = "quick", algos=("ppo",),
            out: str | Path | None = None, seed: int = 0, progress: bool = True,
            runs_root: str | Path = "runs", fresh: bool = False, n_seeds: int | None = None,
            executor=None, course: bool = False) -> dict:
    """The four stages in order; ``out`` defaults to :func:`default_out`; ``n_seeds``
    training seeds per algorithm (default the budget's), the training runs and evaluation
    shards on ``executor`` (default: this process); ``course``: evaluate on the held-out
    course. Returns the summary rows, the timings [s], the best fixed heights and agent
    run, and the report.

    Before any work: the course (:func:`check_course`), the seeds, the report folder and
    the training folder are checked (:class:`agents.fileio.OutputPathError` naming
    ``--out`` or ``--runs-root``), and the
    report folder is locked (:class:`agents.fileio.RunLock`) for all four stages, so a
    second compare on the same ``out`` is refused (``RunLockedError``) before it
    rewrites a file of the first."""
    b = budget_of(budget, env_id)
    check_course(env_id, course)
    training_seeds(seed, b["seeds"] if n_seeds is None else n_seeds)  # checked before tuning
    out_flag = "--out" if out is not None else "--runs-root"
    out = Path(out) if out is not None else default_out(env_id, budget, runs_root, course)
    check_writable_dir(out, out_flag)
    check_writable_dir(comparison_root(env_id, budget, runs_root), "--runs-root")
    lock = RunLock(out, out_flag)  # (an OutputPathError naming out_flag if it cannot lock)
    lock.acquire()
    try:
        return _compare(env_id, budget, algos, out, seed, progress, runs_root, fresh,
                        n_seeds, executor, course)
    finally:
        lock.release()


def _compare(env_id: str, budget: str, algos, out: Path, seed: int, progress: bool,
             runs_root: str | Path, fresh: bool, n_seeds: int | None, executor,
             course: bool = False) -> dict:
    t0 = time.time()
    timings: dict[str, float] = {}

    t = time.time()
    tune(env_id, budget, out, progress, executor)
    timings["tune"] = time.time() - t
    t = time.time()
    # each job locks its run dir while it trains (in its own process)
    rung = RESIDUAL_RUNGS.get(env_id)
    if rung is not None and rung.algo in algos:
        rung = dataclasses.replace(rung, base=residual_base(out))
    else:
        rung = None
    runs = train_agents(env_id, budget, algos, runs_root, seed, progress, fresh, n_seeds,
                        executor, rung)
    timings["train"] = time.time() - t
    with contextlib.ExitStack() as locks:
        # the run dirs stay locked while their models are evaluated: no other process may
        # retrain them meanwhile (the evaluation jobs only read them)
        for r in runs.values():
            locks.enter_context(RunLock(r.run_dir))
        t = time.time()
        doc = evaluate_all(env_id, budget, out, {k: r.run_dir for k, r in runs.items()},
                           progress, executor, course)
        timings["evaluate"] = time.time() - t
    timings["total"] = time.time() - t0
    rep = report(out, timings, reused=[k for k, r in runs.items() if r.reused])
    best_fixed, best_agent = best_policies(doc["summary"], doc["policies"])
    _say(f"report in {out} ({timings['total']:.0f} s)")
    return {"rows": doc["summary"], "aggregate": rep.aggregate, "timings": timings,
            "best_fixed": best_fixed, "best_agent": best_agent, "verdict": rep.verdict,
            "table": rep.table, "aggregate_table": rep.aggregate_table, "out": str(out)}
