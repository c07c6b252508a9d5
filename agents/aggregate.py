"""Scores across training seeds, the way Agarwal et al. (2021) recommend, through ``rliable``.

A policy's scores are a matrix of shape ``(n_runs, n_tasks)``: one row per training seed (a
fixed-height baseline, which has no training seed and is deterministic on the held-out set,
has one row), one column per task. In ``toe-walker compare`` the tasks are the held-out
set's slope bins and a score is the mean number of steps walked in that bin (completed heel
strikes, 0 to the episode's step limit). From these:

- :func:`interquartile_means`: the interquartile mean (IQM: the mean of the middle 50 % of
  all ``n_runs x n_tasks`` scores) with a stratified-bootstrap confidence interval (runs
  resampled within each task);
- :func:`probabilities_of_improvement`: P(X > Y), the probability that a run of policy X
  walks further than a run of the baseline Y on a task drawn at random (ties count half),
  averaged over tasks, with a stratified-bootstrap CI;
- :func:`performance_profiles` and :func:`plot_performance_profiles`: the fraction of
  (run, task) scores above each threshold tau, with bootstrap CI bands.

All bootstraps are seeded (``seed``), so the same scores give the same figures.
Needs the ``stats`` extra: ``pip install ".[stats]"`` (see pyproject.toml for the pins).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STATS_INSTALL = 'pip install ".[stats]"'
DEFAULT_REPS = 2000


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its confidence interval, in the scores' unit (steps walked)
    or, for a probability, in [0, 1]."""

    value: float
    low: float
    high: float

    def as_dict(self, prefix: str = "") -> dict:
        return {f"{prefix}value" if prefix else "value": self.value,
                f"{prefix}ci_low": self.low, f"{prefix}ci_high": self.high}


def _rliable():
    """rliable's ``library`` and ``metrics`` modules, or an ImportError naming the extra."""
    try:
        from rliable import library, metrics
    except ImportError as exc:
        raise ImportError(f"the statistics across seeds need rliable: {STATS_INSTALL}") \
            from exc
    except TypeError as exc:  # arch 7 on pandas 3: see the stats extra in pyproject.toml
        raise ImportError(f"rliable could not be imported ({exc}); its dependency arch 7 "
                          f"needs pandas < 3: {STATS_INSTALL}") from exc
    return library, metrics


@contextlib.contextmanager
def _seeded(seed: int):
    """Seed NumPy's global generator for the block and restore its state after.

    rliable's stratified bootstraps draw their resampling indices from ``np.random.choice``
    (the global generator), whatever ``random_state`` they are given, so this is what makes
    the same scores and seed give the same intervals."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def check_scores(scores: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``scores`` as float arrays of shape (n_runs, n_tasks), the same n_tasks for all; a
    ValueError naming the policy otherwise (empty, not 2-D, NaN or inf)."""
    if not scores:
        raise ValueError("scores: no policies given")
    out, n_tasks = {}, None
    for name, s in scores.items():
        a = np.asarray(s, dtype=float)
        if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
            raise ValueError(f"scores[{name!r}] must have shape (n_runs, n_tasks) with at "
                             f"least one of each, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"scores[{name!r}] has NaN or infinite entries")
        if n_tasks is None:
            n_tasks = a.shape[1]
        elif a.shape[1] != n_tasks:
            raise ValueError(f"scores[{name!r}] has {a.shape[1]} tasks, the others {n_tasks}")
        out[name] = a
    return out


def _check_reps(reps: int) -> int:
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 10:
        raise ValueError(f"reps (bootstrap replications) must be an integer >= 10, got {reps!r}")
    return reps


def interquartile_means(scores: Mapping[str, np.ndarray], *, reps: int = DEFAULT_REPS,
                        seed: int = 0, confidence: float = 0.95) -> dict[str, Estimate]:
    """IQM of each policy's scores with a stratified-bootstrap CI (``confidence``, e.g.
    0.95), per policy name."""
    library, metrics = _rliable()
    scores = check_scores(scores)
    with _seeded(seed):
        point, ci = library.get_interval_estimates(
            scores, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=_check_reps(reps),
            confidence_interval_size=confidence)
    return {k: Estimate(float(point[k][0]), float(ci[k][0, 0]), float(ci[k][1, 0]))
            for k in scores}


def probabilities_of_improvement(scores: Mapping[str, np.ndarray], baseline: str, *,
                                 candidates: Sequence[str] | None = None,
                                 reps: int = DEFAULT_REPS, seed: int = 0,
                                 confidence: float = 0.95) -> dict[str, Estimate]:
    """P(policy > ``baseline``) for each of ``candidates`` (default: every other policy in
    ``scores``), with a stratified bootstrap CI (each policy's runs and the baseline's
    resampled independently). rliable computes it with one Mann-Whitney U per candidate,
    task and bootstrap sample, which takes a while, so name only the candidates wanted."""
    library, metrics = _rliable()
    scores = check_scores(scores)
    for name in [baseline, *(candidates or ())]:
        if name not in scores:
            raise ValueError(f"policy {name!r} is not among the scores' policies: "
                             f"{', '.join(scores)}")
    if candidates is None:
        candidates = [k for k in scores if k != baseline]
    pairs = {k: (scores[k], scores[baseline]) for k in candidates if k != baseline}
    if not pairs:
        return {}
    with _seeded(seed):
        point, ci = library.get_interval_estimates(
            pairs, metrics.probability_of_improvement, reps=_check_reps(reps),
            confidence_interval_size=confidence)
    # interval arrays come back as shape (2, 1): [[low], [high]]
    return {k: Estimate(float(point[k]), *map(float, np.ravel(ci[k]))) for k in pairs}


def performance_profiles(scores: Mapping[str, np.ndarray], taus: Sequence[float] | np.ndarray, *,
                         reps: int = DEFAULT_REPS, seed: int = 0, confidence: float = 0.95):
    """Score distributions: for each policy, the fraction of its (run, task) scores above
    each tau in ``taus`` (same unit as the scores), and the bootstrap CI band.
    Returns ``(profiles, cis)``: dicts of arrays of shape (len(taus),) and (2, len(taus))."""
    library, _ = _rliable()
    scores = check_scores(scores)
    thresholds = np.asarray(taus, dtype=float)
    if thresholds.ndim != 1 or thresholds.size < 2 or not np.all(np.isfinite(thresholds)):
        raise ValueError(f"taus must be at least two finite thresholds, got {taus!r}")
    # rliable's own profile function (score_distributions) through the interval estimate
    # that create_performance_profile makes, here under a seed.
    with _seeded(seed):
        return library.get_interval_estimates(
            scores, lambda x: library.score_distributions(x, thresholds), reps=_check_reps(reps),
            confidence_interval_size=confidence)


def plot_performance_profiles(scores: Mapping[str, np.ndarray], path: str | Path, *,
                              max_score: float, title: str = "", reps: int = DEFAULT_REPS,
                              seed: int = 0, xlabel: str = r"steps walked ($\tau$)") -> Path:
    """Write the performance-profile plot of ``scores`` (thresholds 0 to ``max_score``,
    e.g. the episode's step limit) to ``path`` (PNG); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    taus = np.linspace(0.0, float(max_score), 101)
    profiles, cis = performance_profiles(scores, taus, reps=reps, seed=seed)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    plot_utils.plot_performance_profiles(
        profiles, taus, performance_profile_cis=cis, ax=ax, xlabel=xlabel,
        ylabel=r"fraction of (run, bin) $> \tau$", labelsize="medium",
        ticklabelsize="medium")
    ax.legend(fontsize=7, loc="lower left")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def summary_rows(scores: Mapping[str, np.ndarray], baseline: str, *,
                 candidates: Sequence[str] | None = None, reps: int = DEFAULT_REPS,
                 seed: int = 0) -> list[dict]:
    """One row per policy: ``policy``, ``runs``, ``iqm`` with ``iqm_ci_low``/``iqm_ci_high``,
    and ``p_improve`` with its CI, P(policy > ``baseline``), for the ``candidates``
    (default: all but the baseline; None in the others' rows)."""
    iqm = interquartile_means(scores, reps=reps, seed=seed)
    poi = probabilities_of_improvement(scores, baseline, candidates=candidates, reps=reps,
                                       seed=seed)
    rows = []
    for name, s in check_scores(scores).items():
        row = {"policy": name, "runs": int(s.shape[0]), "iqm": iqm[name].value,
               "iqm_ci_low": iqm[name].low, "iqm_ci_high": iqm[name].high}
        p = poi.get(name)
        row.update({"p_improve": None, "p_ci_low": None, "p_ci_high": None} if p is None else
                   {"p_improve": p.value, "p_ci_low": p.low, "p_ci_high": p.high})
        rows.append(row)
    return rows


def format_summary(rows: Sequence[dict], baseline: str) -> str:
    """:func:`summary_rows` as a Markdown table."""
    head = (f"| policy | runs | IQM of mean steps [95 % CI over runs] | P(better than "
            f"{baseline}) [95 % CI] |")
    lines = [head, "|---|---|---|---|"]
    for r in rows:
        if r["p_improve"] is not None:
            p = f"{r['p_improve']:.2f} [{r['p_ci_low']:.2f}, {r['p_ci_high']:.2f}]"
        else:
            p = "(baseline)" if r["policy"] == baseline else ""
        # One deterministic run has no spread over training seeds: its CI would be a
        # point ("[98.7, 98.7]") that reads as certainty; its CIs over episodes are in the
        # per-slope tables.
        ci = ("" if r["iqm_ci_low"] == r["iqm_ci_high"] else
              f" [{r['iqm_ci_low']:.1f}, {r['iqm_ci_high']:.1f}]")
        lines.append(f"| {r['policy']} | {r['runs']} | {r['iqm']:.1f}{ci} | {p} |")
    return "\n".join(lines) + "\n"
