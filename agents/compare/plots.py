"""The comparison's plots: steps walked against the slope, the example trajectories and
the performance profiles across seeds, each written atomically into the report folder.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)
from toe_env.fileio import savefig_atomic, write_failure

from ..aggregate import plot_performance_profiles
from ..conditions import ConditionSet
from ..fileio import OutputPathError
from .budgets import PROFILE_PLOT, budget_of
from .stats import agent_group, agent_runs, seed_scores


def plot_profiles(out: Path, doc: dict) -> None:
    limit = gym.spec(doc["env_id"]).max_episode_steps
    if limit is None:  # (the profile's thresholds run up to the episode's step limit)
        raise ValueError(f"env {doc['env_id']!r} has no max_episode_steps to plot the "
                         f"performance profiles up to")
    plot_performance_profiles(
        seed_scores(doc), out / PROFILE_PLOT, max_score=limit,
        reps=budget_of(doc["budget"], doc["env_id"])["bootstrap_reps"],
        title=f"{doc['env_id']}: runs x slope bins, 95 % bootstrap bands")


def floats(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


#: Line styles cycled with the colours, so that no two series of a plot look alike.
LINE_STYLES = ("-", "--", "-.", ":")


def plot_steps(out: Path, doc: dict, cset: ConditionSet) -> None:
    """Mean steps walked per slope bin: one line per baseline (its 95 % bootstrap CI over
    episodes as error bars) and one line and band per agent (the mean over its training
    seeds, the band their range), each its own colour and line style, the legend outside
    the axes."""
    import matplotlib  # (here, not at the top: start-up time of the CLI, whose parser imports
    # this package; matplotlib is needed only when a report is drawn)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in doc["summary"] if r["condition"] != "all"]
    runs = agent_runs(doc["policies"])
    seeds_of = {n: label for label, names in runs.items() for n in names}
    baselines = [n for n in dict.fromkeys(r["policy"] for r in rows) if n not in seeds_of]
    bins = sorted({r["bin"] for r in rows})

    def column(name: str, key: str) -> np.ndarray:
        by_bin = {r["bin"]: r for r in rows if r["policy"] == name}
        return floats(by_bin[b][key] if b in by_bin else None for b in bins)

    slope = np.array([np.nanmean(floats(r["slope_deg"] for r in rows if r["bin"] == b))
                      for b in bins])
    series = len(baselines) + len(runs)
    # (the policies side by side; 0.02 deg apart where all episodes share one slope)
    dodge = 0.004 * math.degrees(cset.bin_edges[-1] - cset.bin_edges[0]) or 0.02
    cmap = plt.get_cmap("tab20" if series > 10 else "tab10")
    colours = [cmap(k) for k in range(cmap.N)]
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    for i, name in enumerate(baselines + list(runs)):
        colour, ls = colours[i % len(colours)], LINE_STYLES[i % len(LINE_STYLES)]
        x = slope + (i - series / 2) * dodge
        if name in runs:  # an agent: the mean over its seeds, the band their range
            per_seed = np.array([column(n, "mean_steps") for n in runs[name]])
            mean = np.nanmean(per_seed, axis=0)
            ax.plot(x, mean, marker="s", color=colour, ls=ls,
                    label=agent_group(name, len(runs[name])))
            if len(per_seed) > 1:
                ax.fill_between(x, np.nanmin(per_seed, axis=0), np.nanmax(per_seed, axis=0),
                                color=colour, alpha=0.2)
        else:
            y = column(name, "mean_steps")
            err = np.array([y - column(name, "ci_low"), column(name, "ci_high") - y])
            ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=name, color=colour, ls=ls)
    ax.set_xlabel("slope [deg]")
    ax.set_ylabel("steps walked (mean)")
    ax.set_title(f"{cset.env_id}: held-out set, {len(cset)} episodes per policy\n"
                 "baselines: 95 % bootstrap CI; agents: mean over seeds, band = their range",
                 fontsize=9)
    handles, labels = ax.get_legend_handles_labels()  # (in report order: the baselines
    order = sorted(range(len(labels)), key=lambda k: (labels[k] not in baselines, k))  # first)
    ax.legend([handles[k] for k in order], [labels[k] for k in order], fontsize=7,
              loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / "steps_vs_slope.png")


def plot_example(out: Path, example: dict) -> None:
    import matplotlib  # (here, not at the top: start-up time of the CLI, whose parser imports
    # this package; matplotlib is needed only when a report is drawn)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theta = example.get("observation_structure", {}).get("theta")
    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    for name, tr in example["trajectories"].items():
        steps = [s["step"] for s in tr]
        toe = 1000 * floats(s.get("toe_height") for s in tr)
        axes[0].plot(steps, toe, marker=".", label=name)
        arch = 1000 * floats(s.get("arch_height") for s in tr)
        if not np.isnan(arch).all():
            axes[0].plot(steps, arch, ls="--", marker=".", label=f"{name}: arch")
        axes[1].plot(steps, floats(s.get("step_length") for s in tr), marker=".", label=name)
        if theta is not None:
            axes[2].plot(steps, floats(s["obs"][theta[0]] for s in tr), marker=".", label=name)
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
    save_figure(fig, out / "example_trajectories.png")


def save_figure(fig, path: Path) -> None:
    """``fig`` saved to ``path`` atomically and closed; OutputPathError when it cannot be
    written (the report's data files are written before, so they are kept)."""
    import matplotlib.pyplot as plt  # (start-up time, as in plot_steps)

    try:
        savefig_atomic(fig, path, dpi=120)
    except OSError as exc:
        raise OutputPathError(f"could not write {path} ({write_failure(exc)})") from None
    finally:
        plt.close(fig)
