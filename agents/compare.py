"""``toe-walker compare``: tune fixed heights, train agents, evaluate all on the held-out set,
write a report folder (Markdown table, plots, JSON/CSV).

Budgets (``--budget``): ``quick`` (default; PPO 150k steps, 20 held-out episodes per slope
bin; about 3 minutes on 2 cores) and ``long`` (PPO 600k, SAC/TD3 100k when asked, 40 per bin).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from .conditions import DEFAULT_ENV, evaluation_set
from .evaluate import make_env, rollout, run_policy, write_results, format_table
from .fileio import RunLock
from .policies import (FixedHeights, SB3Policy, SlopeScheduledHeights, env_kwargs_for,
                       load_heights_json, no_toe_policy, paper_policy)
from .train import command_line, train, versions
from .hand_tuning import summary_line, tune_heights

BUDGETS = {
    "tiny": {"timesteps": {"ppo": 2048, "sac": 600, "td3": 600}, "eval_per_bin": 2,
             "tune_per_bin": 2, "n_coarse": 3, "n_fine": 2},
    # quick: the README's main job, about 3 minutes on 2 cores (PPO ~1,000 env steps/s)
    "quick": {"timesteps": {"ppo": 150_000, "sac": 10_000, "td3": 10_000}, "eval_per_bin": 20,
              "tune_per_bin": 8, "n_coarse": 9, "n_fine": 5},
    "long": {"timesteps": {"ppo": 600_000, "sac": 100_000, "td3": 100_000}, "eval_per_bin": 40,
             "tune_per_bin": 16, "n_coarse": 13, "n_fine": 7},
}


def compare(env_id: str = DEFAULT_ENV, budget: str = "quick", algos=("ppo",),
            out: str | Path = f"docs/compare/{DEFAULT_ENV}-quick", seed: int = 0,
            progress: bool = True, runs_root: str | Path | None = None,
            fresh: bool = False) -> dict:
    if budget not in BUDGETS:
        raise ValueError(f"unknown budget {budget!r}; known: {', '.join(BUDGETS)}")
    b = BUDGETS[budget]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs_root = Path(runs_root) if runs_root else Path("runs") / "compare" / out.name
    t0 = time.time()
    timings = {}
    reused: list[str] = []

    print(f"[compare] {env_id}, budget {budget}: tuning fixed heights", flush=True)
    t = time.time()
    tuned_path = out / "hand_tuned_heights.json"
    doc = tune_heights(env_id, n_coarse=b["n_coarse"], n_fine=b["n_fine"],
                       n_per_bin=b["tune_per_bin"], progress=progress, out=tuned_path)
    timings["tune"] = time.time() - t
    print("[compare] " + summary_line(doc), flush=True)

    policies = [no_toe_policy(), paper_policy(), load_heights_json(tuned_path),
                load_heights_json(tuned_path, per_slope=True)]
    run_dirs = {}
    for algo in algos:
        t = time.time()
        n = b["timesteps"][algo]
        rd = runs_root / f"{algo}_seed{seed}"
        # locked from the decision to reuse/resume/delete it until its model is loaded
        with RunLock(rd):
            res, was_reused = _train_or_reuse(env_id, algo, rd, n, seed, progress, fresh)
            policies.append(SB3Policy(rd, name=f"{algo.upper()} ({res.num_timesteps} steps)"))
        timings[f"train_{algo}"] = time.time() - t
        if was_reused:
            reused.append(algo)
        run_dirs[algo] = str(rd)

    cset = evaluation_set(env_id, n_per_bin=b["eval_per_bin"])
    lqr = _lqr_policy(env_id, cset)
    if lqr is not None:
        policies.insert(4, lqr)
    print(f"[compare] evaluating {len(policies)} policies on {len(cset)} held-out episodes",
          flush=True)
    t = time.time()
    episodes = []
    env = make_env(env_id, cset.env_kwargs)
    for p in policies:
        episodes += run_policy(env_id, p, cset, progress=progress, env=env)
    timings["evaluate"] = time.time() - t
    meta = [getattr(p, "as_dict", lambda: {"name": p.name})() for p in policies]
    doc_eval = write_results(out, episodes, cset, meta,
                             extra={"budget": budget, "algos": list(algos),
                                    "run_dirs": run_dirs, "versions": versions()})
    rows = doc_eval["summary"]

    # Example trajectories: best agent and best fixed heights, on the same condition.
    overall = {r["policy"]: r for r in rows if r["condition"] == "all"}
    fixed_names = [p.name for p in policies if isinstance(p, (FixedHeights, SlopeScheduledHeights))]
    agent_names = [p.name for p in policies if isinstance(p, SB3Policy)]
    best_fixed = max(fixed_names, key=lambda n: overall[n]["mean_steps"])
    best_agent = max(agent_names, key=lambda n: overall[n]["mean_steps"]) if agent_names else None
    by_name = {p.name: p for p in policies}
    mid = [c for c in cset.conditions if c.bin == len(cset.bins) // 2]
    example = mid[0]
    trajs = {}
    env.close()
    for name in [best_fixed] + ([best_agent] if best_agent else []):
        pol = by_name[name]
        ex_env = make_env(env_id, {**cset.env_kwargs, **env_kwargs_for(pol, env_id)})
        trajs[name] = rollout(ex_env, pol, example, record=True).trajectory
        ex_env.close()
    (out / "example_trajectories.json").write_text(json.dumps(
        {"condition": {"slope": example.slope, "seed": example.seed}, "trajectories": trajs},
        indent=1, default=str) + "\n")
    _plots(out, rows, cset, trajs, example)
    timings["total"] = time.time() - t0
    _report(out, env_id, budget, algos, rows, doc, best_fixed, best_agent, timings, cset,
            reused)
    print(f"[compare] report in {out} ({timings['total']:.0f} s)", flush=True)
    return {"rows": rows, "timings": timings, "best_fixed": best_fixed, "best_agent": best_agent}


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
            print(f"[compare] reusing the complete {algo.upper()} run in {rd} "
                  f"({done.get('num_timesteps')} steps; --fresh retrains)", flush=True)
            return TrainResult(rd, int(done.get("num_timesteps", n)), 0.0), True
        if same:
            print(f"[compare] resuming the cut-off {algo.upper()} run in {rd}", flush=True)
            return resume(rd, progress=progress), False
    if (rd / "config.yml").exists():
        import shutil

        shutil.rmtree(rd)
    print(f"[compare] training {algo.upper()} for {n} timesteps", flush=True)
    return train(env_id, algo, run_dir=rd, n_timesteps=n, seed=seed, progress=progress), False


def _lqr_policy(env_id: str, cset):
    """The model-based LQR controller when it can be built on this env (it needs a
    periodic gait to linearise about: the planar env has them; the registered 3D envs,
    with k = 0.5 m, do not), else None with the reason printed."""
    import toe_env

    if env_id not in toe_env.ANALYTIC_ENV_IDS:
        return None
    from .lqr import LQRPolicy
    from .policies import PolicyError

    pol = LQRPolicy()
    env = make_env(env_id, cset.env_kwargs)
    try:
        env.reset(seed=0, options=cset.conditions[0].options_for(env_id))
        pol.reset(env)
    except PolicyError as exc:
        print(f"[compare] no LQR controller on {env_id}: {exc}", flush=True)
        return None
    finally:
        env.close()
    return pol


def _plots(out: Path, rows, cset, trajs, example) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    for i, n in enumerate(names):
        rs = [r for r in rows if r["policy"] == n and r["condition"] != "all"]
        x = np.array([r["slope_deg"] for r in rs]) + (i - len(names) / 2) * 0.004 * \
            (math.degrees(cset.bin_edges[-1] - cset.bin_edges[0]))
        y = np.array([r["mean_steps"] for r in rs])
        err = np.array([[r["mean_steps"] - r["ci_low"] for r in rs],
                        [r["ci_high"] - r["mean_steps"] for r in rs]])
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=n)
    ax.set_xlabel("slope [deg]")
    ax.set_ylabel("steps walked (mean, 95 % bootstrap CI)")
    ax.set_title(f"{cset.env_id}: held-out set, {len(cset)} episodes per policy")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "steps_vs_slope.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    for name, tr in trajs.items():
        steps = [s["step"] for s in tr]
        toe = [np.nan if s.get("toe_height") is None else 1000 * s["toe_height"] for s in tr]
        axes[0].plot(steps, toe, marker=".", label=name)
        arch = [np.nan if s.get("arch_height") is None else 1000 * s["arch_height"] for s in tr]
        if not all(np.isnan(arch)):
            axes[0].plot(steps, arch, ls="--", marker=".", label=f"{name}: arch")
        axes[1].plot(steps, [s.get("step_length", np.nan) for s in tr], marker=".", label=name)
        axes[2].plot(steps, [s.get("obs", [np.nan])[0] for s in tr], marker=".", label=name)
    axes[0].set_ylabel("height on stance foot [mm]")
    axes[1].set_ylabel("step length [m]")
    axes[2].set_ylabel("theta after strike [rad]")
    axes[2].set_xlabel("step")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"example: slope {math.degrees(example.slope):.3f} deg, seed {example.seed}")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "example_trajectories.png", dpi=120)
    plt.close(fig)


def _report(out, env_id, budget, algos, rows, tuned, best_fixed, best_agent, timings, cset,
            reused=()):
    overall = {r["policy"]: r for r in rows if r["condition"] == "all"}
    lines = [f"# Agents against hand-tuned heights: {env_id} ({budget} budget)", "",
             "Made by:", "", "```", command_line(), "```", "",
             f"Held-out set: {len(cset)} episodes per policy ({len(cset.bins)} slopes, "
             f"seeds from 1_000_000, env kwargs {cset.env_kwargs}); see agents/conditions.py. "
             "Steps walked = completed heel strikes; limit 100.", "",
             "## All slopes", "", format_table(rows, "all"), "## Per slope bin", ""]
    for b in cset.bins:
        lines += [f"### {cset.bin_label(b)}", "", format_table(rows, cset.bin_label(b))]
    lines += ["## Hand-tuned heights", "", summary_line(tuned), "",
              "Per slope bin: " + "; ".join(
                  f"bin {p['bin']}: toe {1000 * p['toe']:.2f} mm"
                  + ("" if p["arch"] is None else f", arch {1000 * p['arch']:.2f} mm")
                  for p in tuned["per_slope"]), ""]
    if best_agent:
        a, f = overall[best_agent], overall[best_fixed]
        ratio = a["mean_steps"] / f["mean_steps"] if f["mean_steps"] > 0 else float("inf")
        sep = a["ci_low"] > f["ci_high"] or a["ci_high"] < f["ci_low"]
        lines += ["## Goal: agents at least twice the best fixed heights", "",
                  f"Best agent {best_agent}: {a['mean_steps']:.1f} steps "
                  f"[{a['ci_low']:.1f}, {a['ci_high']:.1f}]; best fixed {best_fixed}: "
                  f"{f['mean_steps']:.1f} [{f['ci_low']:.1f}, {f['ci_high']:.1f}]. "
                  f"Ratio {ratio:.2f}; CIs {'do not overlap' if sep else 'overlap'}. "
                  f"Goal {'met' if ratio >= 2 and sep and a['ci_low'] > f['ci_high'] else 'NOT met'}.", ""]
    nt = overall.get("no toe")
    if nt is not None:
        lines += ["Note: 'no toe' retracts both pins in the env itself (`retracted=('toe', "
                  "'arch')`), the first stance included; toe contacts in its episodes: "
                  f"{nt['toe_contacts']}, arch contacts: {nt['arch_contacts']}. Every other "
                  "policy starts from the same state with the env's default first-stance "
                  "heights; the policies differ from the first heel strike on.", ""]
    lines += ["## Time", "", ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
              + "".join(f" ({a.upper()}: a complete run of this budget in the run dir was "
                        "reused, its training time is not included)" for a in reused), "",
              "Files: summary.csv / summary.json (per policy and slope bin), episodes.csv, "
              "hand_tuned_heights.json, steps_vs_slope.png, example_trajectories.png/json.", ""]
    (out / "README.md").write_text("\n".join(lines))
