"""The comparison's plots: steps walked against the slope, the example trajectories and
the performance profiles across seeds, each written atomically into the report folder.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)
from toe_env.fileio import savefig_atomic

from ..aggregate import plot_performance_profiles
from ..conditions import ConditionSet
from ..fileio import OutputPathError
from .budgets import PROFILE_PLOT, budget_of
from .stats import seed_scores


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


def plot_steps(out: Path, rows, cset: ConditionSet) -> None:
    import matplotlib  # (here, not at the top: start-up time of the CLI, whose parser imports
    # this package; matplotlib is needed only when a report is drawn)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    names = list(dict.fromkeys(r["policy"] for r in rows))
    # (the policies side by side; 0.02 deg apart where all episodes share one slope)
    dodge = 0.004 * math.degrees(cset.bin_edges[-1] - cset.bin_edges[0]) or 0.02
    for i, n in enumerate(names):
        rs = [r for r in rows if r["policy"] == n and r["condition"] != "all"]
        x = floats(r["slope_deg"] for r in rs) + (i - len(names) / 2) * dodge
        y = floats(r["mean_steps"] for r in rs)
        err = np.array([y - floats(r["ci_low"] for r in rs),
                        floats(r["ci_high"] for r in rs) - y])
        ax.errorbar(x, y, yerr=err, marker="o", capsize=3, label=n)
    ax.set_xlabel("slope [deg]")
    ax.set_ylabel("steps walked (mean, 95 % bootstrap CI)")
    ax.set_title(f"{cset.env_id}: held-out set, {len(cset)} episodes per policy")
    ax.legend(fontsize=7)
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
        raise OutputPathError(f"could not write {path} ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
