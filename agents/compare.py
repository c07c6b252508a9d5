"""``toe-walker compare``: tune fixed heights, train agents, evaluate all on the held-out set,
write a report folder (Markdown table, plots, JSON/CSV) and say who won.

Four stages, each callable alone; they hand over through files in the report folder
``out`` and the training runs under ``runs_root``:

1. :func:`tune` -- fixed heights searched on the tuning set -> ``out/hand_tuned_heights.json``;
2. :func:`train_agents` -- SB3 runs -> ``RUNS/compare/ENV-BUDGET/<algo>_seed<S>/``
   (a complete run of the same budget is reused, a cut-off one resumed);
3. :func:`evaluate_all` -- every policy on the held-out set -> ``out/summary.json``,
   ``summary.csv``, ``episodes.csv``, ``example_trajectories.json``;
4. :func:`report` -- ``out/README.md`` and the plots from those files, and the verdict.

:func:`compare` runs the four in order. By default everything goes under ``runs/``
(ignored by git): the report to ``runs/compare/ENV-BUDGET/report``. The committed reports
in ``docs/compare/`` are written with an explicit ``--out``.

Budgets (``--budget``): ``tiny`` (seconds; for tests and CI, says nothing about the
policies), ``quick`` (default; PPO 150k steps, 20 held-out episodes per slope bin; about
3 minutes on 2 cores) and ``long`` (PPO 600k, SAC/TD3 100k when asked, 40 per bin).
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .conditions import DEFAULT_ENV, ConditionSet, evaluation_set
from .evaluate import format_table, make_env, rollout, run_policy, write_results
from .fileio import RunLock
from .hand_tuning import summary_line, tune_heights
from .jsonfiles import write_json
from .policies import (
    PolicyError,
    SB3Policy,
    format_height,
    load_heights_json,
    load_policy,
)
from .train import command_line, train, versions

BUDGETS = {
    # tiny: seconds, for tests and CI; too small to tell the policies apart
    "tiny": {"timesteps": {"ppo": 2048, "sac": 600, "td3": 600}, "eval_per_bin": 2,
             "tune_per_bin": 2, "n_coarse": 3, "n_fine": 2},
    # quick: the README's main job, about 3 minutes on 2 cores (PPO ~1,000 env steps/s)
    "quick": {"timesteps": {"ppo": 150_000, "sac": 10_000, "td3": 10_000}, "eval_per_bin": 20,
              "tune_per_bin": 8, "n_coarse": 9, "n_fine": 5},
    "long": {"timesteps": {"ppo": 600_000, "sac": 100_000, "td3": 100_000}, "eval_per_bin": 40,
             "tune_per_bin": 16, "n_coarse": 13, "n_fine": 7},
}

TUNED_FILE = "hand_tuned_heights.json"
EXAMPLE_FILE = "example_trajectories.json"
#: Policy kinds (``as_dict()["kind"]``) that stand for fixed heights, and for trained agents.
FIXED_KINDS = ("fixed", "slope_schedule")
AGENT_KINDS = ("sb3",)


def budget_of(budget: str) -> dict:
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}; known: {', '.join(BUDGETS)}")
    return BUDGETS[budget]


def comparison_root(env_id: str, budget: str, runs_root: str | Path = "runs") -> Path:
    """``RUNS/compare/ENV-BUDGET``: the training runs of this comparison."""
    return Path(runs_root) / "compare" / f"{env_id}-{budget}"


def default_out(env_id: str, budget: str, runs_root: str | Path = "runs") -> Path:
    """The report folder when none is given: ``RUNS/compare/ENV-BUDGET/report``."""
    return comparison_root(env_id, budget, runs_root) / "report"


def _say(msg: str) -> None:
    print(f"[compare] {msg}", flush=True)


# --------------------------------------------------------------------------------------
# Stage 1: tune.

def tune(env_id: str, budget: str, out: str | Path, progress: bool = True) -> dict:
    """Hand-tune fixed heights on the tuning set; writes and returns ``out/TUNED_FILE``."""
    b = budget_of(budget)
    _say(f"{env_id}, budget {budget}: tuning fixed heights")
    doc = tune_heights(env_id, n_coarse=b["n_coarse"], n_fine=b["n_fine"],
                       n_per_bin=b["tune_per_bin"], progress=progress,
                       out=Path(out) / TUNED_FILE)
    _say(summary_line(doc))
    return doc


# --------------------------------------------------------------------------------------
# Stage 2: train.

@dataclass
class TrainedRun:
    """One agent's training run: where it is, how far it got, whether it was reused."""

    algo: str
    run_dir: Path
    num_timesteps: int
    seconds: float
    reused: bool


def train_agents(env_id: str, budget: str, algos=("ppo",), runs_root: str | Path = "runs",
                 seed: int = 0, progress: bool = True, fresh: bool = False
                 ) -> dict[str, TrainedRun]:
    """Train each of ``algos`` for the budget's timesteps into
    ``comparison_root(...)/<algo>_seed<seed>`` (reusing or resuming what is there unless
    ``fresh``)."""
    b = budget_of(budget)
    root = comparison_root(env_id, budget, runs_root)
    runs = {}
    for algo in algos:
        t = time.time()
        rd = root / f"{algo}_seed{seed}"
        # locked from the decision to reuse/resume/delete it (compare() holds the lock
        # on until lineup has loaded the model)
        with RunLock(rd):
            res, reused = _train_or_reuse(env_id, algo, rd, b["timesteps"][algo], seed,
                                          progress, fresh)
        runs[algo] = TrainedRun(algo, rd, int(res.num_timesteps), time.time() - t, reused)
    return runs


def _train_or_reuse(env_id, algo, rd: Path, n: int, seed: int, progress: bool, fresh: bool):
    """Train ``algo`` into ``rd``; unless ``fresh``, a complete run of the same env, algo,
    seed, budget and package version there is reused, and a cut-off one is resumed, so a
    comparison that was interrupted loses no training. Returns (result, reused)."""
    from toe_env import __version__

    from .train import (
        RunDirError,
        TrainResult,
        load_hyperparams,
        read_run_config,
        read_state,
        resume,
    )

    if not fresh and (rd / "config.yml").exists():
        try:
            cfg = read_run_config(rd)
            made_by = json.loads((rd / "versions.json").read_text()).get("toe_env")
        except (RunDirError, OSError, ValueError):
            cfg, made_by = {}, None
        wanted = {**load_hyperparams(algo, env_id), "n_timesteps": n}
        same = (cfg.get("env_id") == env_id and cfg.get("algo") == algo
                and int(cfg.get("seed", -1)) == seed and int(cfg.get("n_timesteps", -1)) == n
                and cfg.get("hyperparams") == wanted and made_by == __version__)
        done = read_state(rd)
        if same and done.get("complete") and (rd / "model.zip").exists():
            _say(f"reusing the complete {algo.upper()} run in {rd} "
                 f"({done.get('num_timesteps')} steps; --fresh retrains)")
            return TrainResult(rd, int(done.get("num_timesteps", n)), 0.0), True
        if same:
            _say(f"resuming the cut-off {algo.upper()} run in {rd}")
            return resume(rd, progress=progress), False
    if (rd / "config.yml").exists():
        shutil.rmtree(rd)
    _say(f"training {algo.upper()} for {n} timesteps")
    return train(env_id, algo, run_dir=rd, n_timesteps=n, seed=seed, progress=progress), False


# --------------------------------------------------------------------------------------
# Stage 3: evaluate.

def lineup(env_id: str, out: str | Path, run_dirs: dict[str, str | Path], cset: ConditionSet):
    """The compared policies, in report order: no toe, the paper's toe, the hand-tuned
    heights of ``out`` (global, per slope), the LQR controller when it can be built on
    this env, then one SB3 agent per run dir."""
    tuned = Path(out) / TUNED_FILE
    policies = [load_policy("none", env_id), load_policy("paper", env_id),
                load_heights_json(tuned), load_heights_json(tuned, per_slope=True)]
    lqr = _lqr_policy(env_id, cset)
    if lqr is not None:
        policies.append(lqr)
    for algo, rd in run_dirs.items():
        with RunLock(rd):
            pol = SB3Policy(rd)
        pol.name = f"{algo.upper()} ({pol.model.num_timesteps} steps)"
        policies.append(pol)
    return policies


def evaluate_all(env_id: str, budget: str, out: str | Path,
                 run_dirs: dict[str, str | Path] | None = None, progress: bool = True) -> dict:
    """Every policy of :func:`lineup` on the budget's held-out set, plus example
    trajectories of the best fixed heights and the best agent; writes the files of
    :func:`agents.evaluate.write_results` and ``EXAMPLE_FILE`` in ``out``; returns the
    summary document."""
    b = budget_of(budget)
    out = Path(out)
    run_dirs = {a: Path(rd) for a, rd in (run_dirs or {}).items()}
    cset = evaluation_set(env_id, n_per_bin=b["eval_per_bin"])
    policies = lineup(env_id, out, run_dirs, cset)
    _say(f"evaluating {len(policies)} policies on {len(cset)} held-out episodes")
    env = make_env(env_id, cset.env_kwargs)
    try:
        episodes = [e for p in policies
                    for e in run_policy(env_id, p, cset, progress=progress, env=env)]
    finally:
        env.close()
    meta = [p.as_dict() for p in policies]
    doc = write_results(out, episodes, cset, meta,
                        extra={"budget": budget, "algos": list(run_dirs),
                               "run_dirs": {a: str(rd) for a, rd in run_dirs.items()},
                               "versions": versions()})
    best_fixed, best_agent = best_policies(doc["summary"], meta)
    by_name = {p.name: p for p in policies}
    example = next(c for c in cset.conditions if c.bin == len(cset.bins) // 2)
    trajs, structure = {}, {}
    for name in [best_fixed] + ([best_agent] if best_agent else []):
        pol = by_name[name]
        ex_env = make_env(env_id, {**cset.env_kwargs, **pol.env_kwargs(env_id)})
        try:
            trajs[name] = rollout(ex_env, pol, example, record=True).trajectory
            # which entries of the recorded observations are what (envs that name them)
            structure = {k: [sl.start, sl.stop] for k, sl in
                         getattr(ex_env.unwrapped, "observation_structure", {}).items()}
        finally:
            ex_env.close()
    write_json(out / EXAMPLE_FILE, {"condition": {"slope": example.slope, "seed": example.seed},
                                    "observation_structure": structure,
                                    "trajectories": trajs}, indent=1)
    return doc


def _lqr_policy(env_id: str, cset: ConditionSet):
    """The model-based LQR controller when it can be built on this env (it needs a
    periodic gait to linearise about: the planar env has them; the registered 3D envs,
    with k = 0.5 m, do not), else None with the reason printed."""
    import toe_env

    if env_id not in toe_env.ANALYTIC_ENV_IDS:
        return None
    pol = load_policy("lqr", env_id)
    env = make_env(env_id, cset.env_kwargs)
    try:
        env.reset(seed=0, options=cset.conditions[0].options_for(env_id))
        pol.reset(env)
    except PolicyError as exc:
        _say(f"no LQR controller on {env_id}: {exc}")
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


def verdict(rows, policies_meta) -> str:
    """Who won, in one paragraph: the best agent against the best fixed heights, and
    whether the goal (agents at least twice the best fixed heights, CIs apart) is met."""
    overall = _overall(rows)
    best_fixed, best_agent = best_policies(rows, policies_meta)
    f = overall[best_fixed]
    fixed_text = (f"best fixed heights {best_fixed}: {_num(f['mean_steps'])} steps "
                  f"[{_num(f['ci_low'])}, {_num(f['ci_high'])}]")
    if best_agent is None:
        return f"No agent was trained; {fixed_text}."
    a = overall[best_agent]
    ratio = a["mean_steps"] / f["mean_steps"] if f["mean_steps"] > 0 else math.inf
    apart = a["ci_low"] > f["ci_high"] or a["ci_high"] < f["ci_low"]
    met = ratio >= 2 and a["ci_low"] > f["ci_high"]
    return (f"Best agent {best_agent}: {_num(a['mean_steps'])} steps "
            f"[{_num(a['ci_low'])}, {_num(a['ci_high'])}]; {fixed_text}. "
            f"Ratio {ratio:.2f}; CIs {'do not overlap' if apart else 'overlap'}. "
            f"Goal (agent at least twice the best fixed heights, CIs apart) "
            f"{'met' if met else 'NOT met'}.")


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


def report(out: str | Path, timings: dict | None = None, reused=()) -> Report:
    """Write ``out/README.md``, ``steps_vs_slope.png`` and ``example_trajectories.png`` from
    the files of :func:`tune` and :func:`evaluate_all` in ``out``. ``timings`` [s] per
    stage and the algos whose run was ``reused`` go into its "Time" section."""
    out = Path(out)
    doc = json.loads((out / "summary.json").read_text())
    tuned = json.loads((out / TUNED_FILE).read_text())
    example = json.loads((out / EXAMPLE_FILE).read_text())
    cset = ConditionSet.from_dict(doc["condition_set"])
    rows, meta = doc["summary"], doc["policies"]
    text = verdict(rows, meta)
    _plot_steps(out, rows, cset)
    _plot_example(out, example)
    _write_readme(out, doc, tuned, cset, text, timings or {}, reused)
    return Report(out, format_table(rows, "all"), text)


def _floats(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _plot_steps(out: Path, rows, cset: ConditionSet) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    dodge = 0.004 * math.degrees(cset.bin_edges[-1] - cset.bin_edges[0])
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
    fig.savefig(out / "steps_vs_slope.png", dpi=120)
    plt.close(fig)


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
    fig.savefig(out / "example_trajectories.png", dpi=120)
    plt.close(fig)


def _step_limit(env_id: str) -> str:
    """The registered step limit of ``env_id`` (``max_episode_steps``), as text."""
    import gymnasium as gym

    import toe_env  # noqa: F401  (registers the ids)

    limit = gym.spec(env_id).max_episode_steps
    return "none" if limit is None else f"{limit:,}"


def _write_readme(out: Path, doc: dict, tuned: dict, cset: ConditionSet, verdict_text: str,
                  timings: dict, reused) -> None:
    rows = doc["summary"]
    kwargs = ", ".join(f"{k}={v}" for k, v in cset.env_kwargs.items()) or "none"
    lines = [f"# Agents against hand-tuned heights: {doc['env_id']} ({doc['budget']} budget)",
             "", "Made by:", "", "```", command_line(), "```", "",
             (f"Held-out set: {len(cset)} episodes per policy ({len(cset.bins)} slopes, "
              f"seeds from 1_000_000, env kwargs {kwargs}); see agents/conditions.py. "
              "Steps walked = completed heel strikes; limit "
              f"{_step_limit(doc['env_id'])}."), "",
             "## All slopes", "", format_table(rows, "all"), "## Per slope bin", ""]
    for b in cset.bins:
        lines += [f"### {cset.bin_label(b)}", "", format_table(rows, cset.bin_label(b))]
    per_bin = "; ".join(f"bin {p['bin']}: toe {format_height(p['toe'])}"
                        + ("" if p["arch"] is None else f", arch {format_height(p['arch'])}")
                        for p in tuned["per_slope"])
    lines += ["## Hand-tuned heights", "", summary_line(tuned), "", f"Per slope bin: {per_bin}",
              "", "## Verdict", "", verdict_text, ""]
    nt = _overall(rows).get("no toe")
    if nt is not None:
        lines += [("Note: 'no toe' retracts both pins in the env itself (`retracted=('toe', "
                   "'arch')`), the first stance included; toe contacts in its episodes: "
                   f"{nt['toe_contacts']}, arch contacts: {nt['arch_contacts']}. Every other "
                   "policy starts from the same state with the env's default first-stance "
                   "heights; the policies differ from the first heel strike on."), ""]
    if timings:
        lines += ["## Time", "", ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
                  + "".join(f" ({a.upper()}: a complete run of this budget in the run dir was "
                            "reused, its training time is not included)" for a in reused), ""]
    lines += [("Files: summary.csv / summary.json (per policy and slope bin), episodes.csv, "
               f"{TUNED_FILE}, steps_vs_slope.png, example_trajectories.png/json."), ""]
    (out / "README.md").write_text("\n".join(lines))


# --------------------------------------------------------------------------------------

def compare(env_id: str = DEFAULT_ENV, budget: str = "quick", algos=("ppo",),
            out: str | Path | None = None, seed: int = 0, progress: bool = True,
            runs_root: str | Path = "runs", fresh: bool = False) -> dict:
    """The four stages in order; ``out`` defaults to :func:`default_out`. Returns the
    summary rows, the timings [s], the best fixed heights and agent, and the report."""
    budget_of(budget)
    out = Path(out) if out is not None else default_out(env_id, budget, runs_root)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    timings: dict[str, float] = {}

    t = time.time()
    tune(env_id, budget, out, progress)
    timings["tune"] = time.time() - t
    root = comparison_root(env_id, budget, runs_root)
    with contextlib.ExitStack() as locks:
        # each run dir stays locked from training to the loading of its model
        for algo in algos:
            locks.enter_context(RunLock(root / f"{algo}_seed{seed}"))
        runs = train_agents(env_id, budget, algos, runs_root, seed, progress, fresh)
        timings.update({f"train_{a}": r.seconds for a, r in runs.items()})
        t = time.time()
        doc = evaluate_all(env_id, budget, out, {a: r.run_dir for a, r in runs.items()},
                           progress)
        timings["evaluate"] = time.time() - t
    timings["total"] = time.time() - t0
    rep = report(out, timings, reused=[a for a, r in runs.items() if r.reused])
    best_fixed, best_agent = best_policies(doc["summary"], doc["policies"])
    _say(f"report in {out} ({timings['total']:.0f} s)")
    return {"rows": doc["summary"], "timings": timings, "best_fixed": best_fixed,
            "best_agent": best_agent, "verdict": rep.verdict, "table": rep.table,
            "out": str(out)}
