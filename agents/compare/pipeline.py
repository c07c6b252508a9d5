"""The comparison's pipeline: its jobs (tuning, training runs, evaluation shards) on an
executor, the reuse or resumption of training runs, the evaluation of every policy of
the ladder on the held-out set, and :func:`compare`, the four stages in order (the
package docstring, :mod:`agents.compare`).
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

import numpy as np

import toe_env
from toe_env.executor import SerialExecutor
from toe_env.tasks import task

from ..conditions import DEFAULT_ENV, ConditionSet, check_training_seed, course_id, evaluation_set
from ..evaluate import make_env, policy_env_kwargs, rollout, run_policy, write_results
from ..fileio import RunLock, check_writable_dir, write_json
from ..hand_tuning import better_on_validation, summary_line, tune_heights
from ..policies.base import Policy, PolicyError
from ..policies.fixed import heights_file_spec, load_heights_json
from ..policies.registry import load_policy, make_base
from ..policies.residual import ResidualPolicy
from ..policies.sb3 import SB3Policy
from ..rundir import (
    BASE_FILE,
    RunDirError,
    command_line,
    completed_timesteps,
    read_run_config,
    training_seconds,
    versions,
)
from ..train import TrainResult, load_hyperparams, resume, train
from .budgets import AGENT_KINDS, EXAMPLE_FILE, TUNED_FILE, budget_of
from .report import report
from .stats import agent_entry, best_policies


@dataclass(frozen=True)
class ResidualRung:
    """A residual rung (agents/residual.py): ``algo`` learns a correction of at most
    ``scale`` action units added to the fixed heights ``base``, deciding where the id
    decides (``TaskSpec.decision``). ``base`` is a residual base spec: a named policy
    (``"tuned-pins"``), or None for the comparison to set it from its tuning stage
    (:func:`residual_base`)."""

    algo: str
    scale: float
    base: str | None = None


#: The residual rung of an env id's comparison, trained with the same seeds and
#: timesteps as ``algo``'s plain runs when ``algo`` is among the compared algorithms.
#: The planar ids: PPO on the per-slope heights, scale 0.2 (agents.residual.DEFAULT_SCALE),
#: at the id's decision point (docs/agents.md, "Headroom on the planar default", has the
#: measurements at both points). The treadmill: PPO on the walker's own tuned pins, scale
#: 0.1 (the id's relative action has 0.02 m per unit, so a correction of at most 2 mm per
#: pin: the heights that walk lie within a few mm of the tuned pins, docs/bullet.md
#: "Headroom"). The 3D ids have none.
RESIDUAL_RUNGS: dict[str, ResidualRung] = {
    "ToeWalkerPlanar-v1": ResidualRung("ppo", scale=0.2),
    "ToeWalkerPlanarCourse-v1": ResidualRung("ppo", scale=0.2),
    "TreadmillWalker-v1": ResidualRung("ppo", scale=0.1, base="tuned-pins"),
}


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
    course variant (:func:`agents.conditions.course_id`)."""
    if course:
        course_id(env_id)


def say(msg: str) -> None:
    print(f"[compare] {msg}", flush=True)


# --------------------------------------------------------------------------------------
# Stage 1: tune.

def tune(env_id: str, budget: str, out: str | Path, progress: bool = True,
         executor=None) -> dict:
    """Hand-tune fixed heights on the tuning set (each height a job of ``executor``,
    default this process); writes and returns ``out/TUNED_FILE``."""
    b = budget_of(budget, env_id)
    say(f"{env_id}, budget {budget}: tuning fixed heights")
    doc = tune_heights(env_id, n_coarse=b["n_coarse"], n_fine=b["n_fine"],
                       n_per_bin=b["tune_per_bin"], progress=progress,
                       out=Path(out) / TUNED_FILE, executor=executor,
                       search_ranges=b["tune_ranges"])
    say(summary_line(doc))
    return doc


# --------------------------------------------------------------------------------------
# Stage 2: train.

@dataclass
class TrainedRun:
    """One agent's training run: where it is, how far it got, whether it was reused.
    ``seconds`` [s]: what this comparison spent on it (about 0 for a reused run);
    ``train_seconds`` [s]: the run's own training time as its run dir records it, from its
    start over every resume (:func:`agents.rundir.training_seconds`; None when not
    recorded), the time a reused run took when it was trained."""

    algo: str
    seed: int
    run_dir: Path
    num_timesteps: int
    seconds: float
    reused: bool
    residual: bool = False
    train_seconds: float | None = None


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
    """One training run for an executor (picklable: plain values only). ``command``: the
    command line the run's command.txt records (the comparison's, taken in the process
    that made the job; a worker process has its own); None: the training process's."""

    env_id: str
    algo: str
    seed: int
    run_dir: Path
    n_timesteps: int
    progress: bool
    fresh: bool
    residual: ResidualRung | None = None
    command: str | None = None


def train_one(job: TrainJob) -> TrainedRun:
    """Run one :class:`TrainJob` (in whichever process the executor picked), holding the run
    dir's lock from the decision to reuse/resume/delete it to the end of training. A run dir
    another live process holds (another compare on the same ``--runs-root`` training or
    evaluating it) is waited for, saying so, and then decided on as found."""
    t = time.time()
    # a job's messages go to stderr: in a worker process, stdout is the terminal's own,
    # past the parent's redirection of everything but the JSON document (--json)
    with contextlib.redirect_stdout(sys.stderr), RunLock(job.run_dir, wait=say):
        res, reused = _train_or_reuse(job.env_id, job.algo, job.run_dir, job.n_timesteps,
                                      job.seed, job.progress, job.fresh, job.residual,
                                      job.command)
        recorded = training_seconds(job.run_dir)
    return TrainedRun(job.algo, job.seed, job.run_dir, int(res.num_timesteps),
                      time.time() - t, reused, job.residual is not None, recorded)


def train_agents(env_id: str, budget: str, algos=("ppo",), runs_root: str | Path = "runs",
                 seed: int = 0, progress: bool = True, fresh: bool = False,
                 n_seeds: int | None = None, executor=None,
                 residual: ResidualRung | None = None) -> dict[str, TrainedRun]:
    """Train each of ``algos`` with each of ``training_seeds(seed, n_seeds)`` (default the
    budget's number of seeds) for the budget's timesteps into
    ``comparison_root(...)/<algo>_seed<S>`` (reusing or resuming what is there unless
    ``fresh``), and the ``residual`` rung (its ``base`` set) with the same seeds and its
    algorithm's timesteps into ``<algo>_residual_seed<S>``; the runs as jobs of
    ``executor`` (default: one after the other in this process), each recording this
    process's command line in its command.txt. Returns the runs by
    :func:`run_name`, in (algo, seed) order, the residual rung's last. A residual base
    that cannot be built is a ValueError naming it, before any training."""
    b = budget_of(budget, env_id)
    seeds = training_seeds(seed, b["seeds"] if n_seeds is None else n_seeds)
    root = comparison_root(env_id, budget, runs_root)
    executor = executor if executor is not None else SerialExecutor()
    # SB3's own progress bars only when the runs take turns in this process
    bars = progress and executor.workers == 1
    command = command_line()  # (the user's: a worker process has its own)
    jobs = [TrainJob(env_id, algo, s, root / run_name(algo, s), b["timesteps"][algo], bars,
                     fresh, command=command) for algo in algos for s in seeds]
    names = [a.upper() for a in algos]
    if residual is not None:
        if residual.base is None:
            raise ValueError("the residual rung needs its base (residual_base)")
        make_base(residual.base, env_id)  # (a bad base: its error, before any training)
        jobs += [TrainJob(env_id, residual.algo, s, root / run_name(residual.algo, s, True),
                          b["timesteps"][residual.algo], bars, fresh, residual, command)
                 for s in seeds]
        names.append(f"{residual.algo.upper()} residual")
    say(f"training {len(jobs)} runs ({', '.join(names)} x seeds "
         f"{', '.join(map(str, seeds))}) on {executor!r}")
    runs = executor.map(train_one, jobs, desc="train", progress=progress)
    return {run_name(r.algo, r.seed, r.residual): r for r in runs}


def _train_or_reuse(env_id, algo, rd: Path, n: int, seed: int, progress: bool, fresh: bool,
                    residual: ResidualRung | None = None, command: str | None = None):
    """Train ``algo`` into ``rd`` (as the ``residual`` rung if given, recording ``command``
    in its command.txt: :func:`agents.train.train`); unless ``fresh``, a
    complete run of the same env, algo, seed, budget, residual base heights and scale and
    package version there is reused, and a cut-off one is resumed, so a comparison that
    was interrupted loses no training. Returns (result, reused)."""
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
                and cfg.get("hyperparams") == wanted and made_by == toe_env.__version__
                and _same_residual(rd, cfg.get("residual"), residual))
        # complete = state.json says so and the final files read whole (a damaged
        # model.zip is written again from the newest intact checkpoint by the resume)
        done = completed_timesteps(rd, n, bool(cfg.get("normalize"))) if same else None
        if done is not None:
            say(f"reusing the complete {what} run in {rd} ({done} steps; --fresh retrains)")
            return TrainResult(rd, done, 0.0), True
        if same:
            say(f"resuming the cut-off {what} run in {rd}")
            return resume(rd, progress=progress, command=command), False
    if (rd / "config.yml").exists():
        shutil.rmtree(rd)
    as_rung: dict = {} if residual is None else {
        "residual": residual.base, "residual_scale": residual.scale}
    say(f"training {what} for {n} timesteps"
         + ("" if residual is None else f" on {residual.base}"))
    return train(env_id, algo, run_dir=rd, n_timesteps=n, seed=seed, progress=progress,
                 command=command, **as_rung), False


def _hyperparams(algo: str, env_id: str, n: int, residual: ResidualRung | None) -> dict:
    """The hyperparameters :func:`agents.train.train` keeps in config.yml for this run."""
    return {**load_hyperparams(algo, env_id), "n_timesteps": n}


def _same_residual(rd: Path, cfg_residual: dict | None, residual: ResidualRung | None) -> bool:
    """Whether a run dir's config.yml ``residual`` entry is the rung ``residual`` (both
    None for a plain run): the same scale, and the same named base, or base heights that
    equal those of the rung's base file (the run dir keeps a copy,
    agents.residual.BASE_FILE)."""
    if residual is None or cfg_residual is None:
        return residual is None and cfg_residual is None
    if cfg_residual.get("scale") != residual.scale:
        return False
    spec = heights_file_spec(str(residual.base))
    if spec is None:  # a named base (its heights are the policy's, not a file's)
        return cfg_residual.get("base") == residual.base
    kept = BASE_FILE + (":per-slope" if spec[1] else "")
    try:
        return (cfg_residual.get("base") == kept and make_base(kept, None, rd).as_dict()
                == make_base(str(residual.base), None).as_dict())
    except (PolicyError, OSError):
        return False


# --------------------------------------------------------------------------------------
# Stage 3: evaluate (stage 4, the report: agents.compare.report).

def lineup(env_id: str, out: str | Path, run_dirs: dict[str, str | Path],
           cset: ConditionSet) -> list[tuple[str, Policy]]:
    """The compared policies, in report order, each with its :func:`load_policy` spec
    (what an evaluation job in another process rebuilds it from): no toe, the paper's toe,
    the treadmill walker's own tuned pins and the simulator planner (on the treadmill
    ids), the hand-tuned heights
    of ``out`` (global, and per slope where the held-out set ``cset``
    has several slope bins: on an env whose slope is fixed there is nothing to retune
    per slope), the LQR controller where it can be built on this env (and, on an id whose
    task draws the walker's errors, ``lqr-oracle``, the LQR told the true walker), then
    one SB3 agent per run dir (named by algo and seed)."""
    tuned = Path(out) / TUNED_FILE
    specs = ["none", "paper", str(tuned)] + ([f"{tuned}:per-slope"] if len(cset.bins) > 1
                                             else [])
    if env_id in toe_env.BULLET_ENV_IDS:  # the walker's own tuned pins beside the tuner's,
        specs.insert(2, "tuned-pins")      # and the simulator planner (an upper reference)
        specs.append("sim-planner")
    entries = [(spec, load_policy(spec, env_id)) for spec in specs]
    lqr = _lqr_policy(env_id, cset)
    if lqr is not None:
        entries.append(("lqr", lqr))
        if draws_walker_errors(env_id):
            entries.append(("lqr-oracle", load_policy("lqr-oracle", env_id)))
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


def _runs_relative(run_dir: str | Path) -> str:
    """A run directory of :func:`comparison_root` as ``RUNS/compare/<ENV>-<BUDGET>/<run>``
    (``RUNS``: the ``--runs-root``), so that a committed summary.json names no folder of
    the machine that made it."""
    p = Path(run_dir)
    return str(Path("RUNS", *p.parts[-3:])) if len(p.parts) > 3 else str(p)


def _portable_run_dirs(meta: dict) -> dict:
    """``meta`` (a policy's ``as_dict``) with every ``run_dir`` in it :func:`_runs_relative`."""
    return {k: _runs_relative(v) if k == "run_dir" else
            _portable_run_dirs(v) if isinstance(v, dict) else v for k, v in meta.items()}


def evaluate_all(env_id: str, budget: str, out: str | Path,
                 run_dirs: dict[str, str | Path] | None = None, progress: bool = True,
                 executor=None, course: bool = False) -> dict:
    """Every policy of :func:`lineup` on the budget's held-out set (the held-out course
    with ``course``; as shards on ``executor``, default this process), plus example
    trajectories of the best fixed heights and the best agent run; writes the files of
    :func:`agents.evaluate.write_results` and ``EXAMPLE_FILE`` in ``out``; returns the
    summary document."""
    b = budget_of(budget, env_id)
    out = Path(out)
    run_dirs = {k: Path(rd) for k, rd in (run_dirs or {}).items()}
    executor = executor if executor is not None else SerialExecutor()
    cset = evaluation_set(env_id, n_per_bin=b["eval_per_bin"], course=course)
    entries = lineup(env_id, out, run_dirs, cset)
    policies = [pol for _, pol in entries]
    shards = _shards(env_id, entries, cset, executor.workers)
    say(f"evaluating {len(policies)} policies on {len(cset)} {cset.name} episodes "
         f"({len(shards)} jobs)")
    episodes = [e for eps in executor.map(evaluate_shard, shards, desc="evaluate",
                                          progress=progress) for e in eps]
    meta = [p.as_dict() for p in policies]
    for m in meta:
        if m["kind"] in AGENT_KINDS:
            m["seed"] = int(read_run_config(agent_entry(m)["run_dir"])["seed"])
    algos = list(dict.fromkeys(agent_entry(m)["algo"] for m in meta if m["kind"] in AGENT_KINDS))
    meta = [_portable_run_dirs(m) for m in meta]
    doc = write_results(out, episodes, cset, meta,
                        extra={"budget": budget, "algos": algos,
                               "run_dirs": {k: _runs_relative(rd) for k, rd in run_dirs.items()},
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


def draws_walker_errors(env_id: str) -> bool:
    """Whether the id's task draws a walker or slope other than the nominal one per
    episode (``params_error``, ``slope_error``: ToeWalkerRobust-v1), where the LQR told
    the true walker (``lqr-oracle``) differs from the nominal ``lqr``."""
    plant = task(env_id).plant
    return bool(plant.get("params_error") or plant.get("slope_error"))


def _lqr_policy(env_id: str, cset: ConditionSet):
    """The model-based LQR controller (named ``lqr``) when it can be built on this env (it
    needs a periodic gait to linearise about: the analytic envs' gait families), else
    None with the reason printed."""
    if env_id not in toe_env.ANALYTIC_ENV_IDS:
        return None
    pol = load_policy("lqr", env_id)
    env = make_env(env_id, cset.env_kwargs)
    try:
        env.reset(seed=0, options=cset.conditions[0].reset_options())
        pol.reset(env)
    except PolicyError as exc:
        say(f"no lqr controller on {env_id}: {exc}")
        return None
    finally:
        env.close()
    return pol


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
    rewrites a file of the first. Compares with different ``out`` on one ``runs_root``
    share training runs: a run dir the other holds is waited for (:func:`train_one`, and
    the locks around the evaluation), as long as its holder lives."""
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
        if rung.base is None:
            rung = dataclasses.replace(rung, base=residual_base(out))
    else:
        rung = None
    runs = train_agents(env_id, budget, algos, runs_root, seed, progress, fresh, n_seeds,
                        executor, rung)
    timings["train"] = time.time() - t
    with contextlib.ExitStack() as locks:
        # the run dirs stay locked while their models are evaluated: no other process may
        # retrain them meanwhile (the evaluation jobs only read them). One another compare
        # holds is waited for; all are taken in one order (by path), so two compares that
        # share run dirs cannot each wait for the other.
        for rd in sorted({r.run_dir for r in runs.values()}):
            locks.enter_context(RunLock(rd, wait=say))
        t = time.time()
        doc = evaluate_all(env_id, budget, out, {k: r.run_dir for k, r in runs.items()},
                           progress, executor, course)
        timings["evaluate"] = time.time() - t
    timings["total"] = time.time() - t0
    rep = report(out, timings, reused={k: r.train_seconds for k, r in runs.items() if r.reused})
    best_fixed, best_agent = best_policies(doc["summary"], doc["policies"])
    say(f"report in {out} ({timings['total']:.0f} s)")
    return {"rows": doc["summary"], "aggregate": rep.aggregate, "timings": timings,
            "best_fixed": best_fixed, "best_agent": best_agent, "verdict": rep.verdict,
            "table": rep.table, "aggregate_table": rep.aggregate_table, "out": str(out)}
