"""The comparison's statistics: the best policies of a summary, the score matrices across
training seeds, their IQMs with stratified-bootstrap CIs and probabilities of improvement
(Agarwal et al. 2021, through rliable: :mod:`agents.aggregate`), and the verdict.
"""

from __future__ import annotations

import math

import numpy as np

from .. import aggregate
from .budgets import AGENT_KINDS, FIXED_KINDS, budget_of


def overall_rows(rows) -> dict[str, dict]:
    return {r["policy"]: r for r in rows if r["condition"] == "all"}


def _mean(r: dict) -> float:
    v = r["mean_steps"]
    return -math.inf if v is None or not math.isfinite(v) else float(v)


def best_policies(rows, policies_meta) -> tuple[str, str | None]:
    """(best fixed heights, best agent or None) by mean steps over all slopes; ties go to
    the one listed first."""
    overall = overall_rows(rows)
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


def agent_entry(m: dict) -> dict:
    """The trained agent's entry of a policy's metadata (a residual run's is nested)."""
    return m["agent"] if m["kind"] == "residual" else m


def agent_label(m: dict) -> str:
    """What an agent run's seeds are grouped under: its algorithm, ``"PPO"``, or for a
    residual run ``"PPO residual on <base>"``."""
    algo = agent_entry(m)["algo"].upper()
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
    overall = overall_rows(rows)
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
