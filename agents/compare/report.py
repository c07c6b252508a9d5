"""The comparison's report: ``README.md`` (the tables, the statistics across seeds, the
hand-tuned heights, the verdict, the notes) and ``aggregate.json`` from the files of the
tuning and evaluation stages, and the plots (:mod:`agents.compare.plots`).
"""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym

import toe_env  # noqa: F401  (registers the ids)
from toe_env.tasks import TASKS, TASKS_BY_ID

from ..aggregate import format_summary
from ..conditions import ConditionSet
from ..evaluate import format_table, touch_share_text
from ..fileio import write_json, write_output
from ..hand_tuning import summary_line
from ..policies.base import format_height, walker_kwargs
from ..policies.fixed import no_toe_policy
from .budgets import AGGREGATE_FILE, EXAMPLE_FILE, PROFILE_PLOT, TUNED_FILE
from .plots import plot_example, plot_profiles, plot_steps
from .stats import aggregate_across_seeds, overall_rows, verdict


@dataclass
class Report:
    """What :func:`report` wrote, and what the terminal shows at the end."""

    out: Path
    table: str
    verdict: str
    aggregate: list[dict]
    aggregate_table: str


def report(out: str | Path, timings: dict | None = None,
           reused: Mapping[str, float | None] | None = None) -> Report:
    """Write ``out/README.md``, ``steps_vs_slope.png``, ``example_trajectories.png``,
    ``AGGREGATE_FILE`` and ``PROFILE_PLOT`` from the files of :func:`tune` and
    :func:`evaluate_all` in ``out``. ``timings`` [s] per stage and the runs that were
    ``reused`` (run name -> the training time [s] its run dir records, None when it
    records none) go into its "Time" section."""
    out = Path(out)
    doc = json.loads((out / "summary.json").read_text())
    tuned = json.loads((out / TUNED_FILE).read_text())
    example = json.loads((out / EXAMPLE_FILE).read_text())
    cset = ConditionSet.from_dict(doc["condition_set"])
    rows, meta = doc["summary"], doc["policies"]
    agg = aggregate_across_seeds(doc)
    write_json(out / AGGREGATE_FILE, agg)
    text = verdict(rows, meta, agg["rows"])
    plot_steps(out, doc, cset)
    plot_example(out, example)
    plot_profiles(out, doc)
    agg_table = _aggregate_table(agg)
    _write_readme(out, doc, tuned, cset, text, timings or {}, dict(reused or {}), agg_table)
    return Report(out, format_table(rows, "all"), text, agg["rows"], agg_table)


def _aggregate_table(agg: dict) -> str:
    return format_summary(agg["rows"], agg["baseline"])


def _step_limit(env_id: str) -> str:
    """The registered step limit of ``env_id`` (``max_episode_steps``), as text."""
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


def made_by(doc: dict, out: Path, on_course: bool) -> str:
    """The portable command that makes this report: ``toe-walker compare`` with the id, the
    budget, the algorithms and seeds the report holds and its folder (relative to the
    working folder when inside it), no machine path."""
    env_id = doc["env_id"]
    if on_course:  # (the course id's report is made by --course on the id it varies)
        env_id = next(t.id for t in TASKS if t.course_id == env_id)
    seeds = sorted({int(m["seed"]) for m in doc.get("policies", []) if "seed" in m})
    parts = ["toe-walker", "compare", "--env", env_id, "--budget", str(doc["budget"])]
    algos = list(doc.get("algos") or [])
    if algos and algos != ["ppo"]:
        parts += ["--algos", ",".join(algos)]
    if seeds:
        parts += ["--seeds", str(len(seeds))] + (["--seed", str(seeds[0])] if seeds[0] else [])
    if on_course:
        parts.append("--course")
    where = Path(out).resolve()
    try:
        shown = where.relative_to(Path.cwd().resolve())
    except ValueError:
        shown = Path(where.name)
    return " ".join(shlex.quote(p) for p in parts + ["--out", str(shown)])


def _version_lines(env_id: str) -> list[str]:
    """The id's newest Version History entry (toe_env/tasks.py): what the task scored
    here is, against the id's earlier versions and their reports."""
    spec = TASKS_BY_ID.get(env_id)
    if spec is None or not spec.version_history:
        return []
    return [f"Task version ({env_id}'s Version History, toe_env/tasks.py): "
            f"{spec.version_history[0]}", ""]


def _pins_section(rows) -> list[str]:
    """"How the pins act": per policy, each pin's share of steps touched and the body's
    |roll| and pitch at its first touch in a step (envs whose info gives the angles: the
    treadmill), or nothing."""
    def num(r, key) -> float:
        v = r.get(key)
        return math.nan if v is None else float(v)

    over = [r for r in rows if r["condition"] == "all"]
    if not any(math.isfinite(num(r, f"{k}_touch_roll")) for r in over for k in ("toe", "arch")):
        return []

    def pin(r, kind) -> str:
        roll, pitch = num(r, f"{kind}_touch_roll"), num(r, f"{kind}_touch_pitch")
        angles = "-" if not math.isfinite(roll) else f"{roll:.1f}, {pitch:.1f}"
        return f"{touch_share_text(r, kind)} | {angles}"

    return ["## How the pins act", "",
            "Per policy, over its held-out episodes: the share of steps in which each pin "
            "touched the belt (either foot), and the body's |roll| and pitch at the first "
            "touch of each pin in a step (the mean over episodes of each episode's mean; "
            "roll + when the walker leans to its right, pitch + with the feet behind the "
            "hip). A pin that catches a lean first touches at a larger lean than one that "
            "bears weight in every step.", "",
            "| policy | toe touches | \\|roll\\|, pitch at first toe touch [deg] | "
            "arch touches | \\|roll\\|, pitch at first arch touch [deg] |",
            "|---|---:|---|---:|---|",
            *(f"| {r['policy']} | {pin(r, 'toe')} | {pin(r, 'arch')} |" for r in over), ""]


def reused_note(reused: Mapping[str, float | None]) -> str:
    """The "Time" line's note on the ``reused`` runs (run name -> the training time [s]
    its run dir records, None when it records none): each with its own training time
    (and their sum when every one is known), or ``""`` when none was reused."""
    if not reused:
        return ""
    runs = ", ".join(f"{name} {'unknown (not recorded in its run dir)' if t is None else f'{t:.0f} s'}"
                     for name, t in reused.items())
    known = [t for t in reused.values() if t is not None]
    total = f", {sum(known):.0f} s in all" if len(reused) > 1 and len(known) == len(reused) else ""
    return (" (reused complete runs of this budget, their training time not included; "
            f"they trained earlier in: {runs}{total})")


def _write_readme(out: Path, doc: dict, tuned: dict, cset: ConditionSet, verdict_text: str,
                  timings: dict, reused: dict[str, float | None], agg_table: str) -> None:
    rows = doc["summary"]
    env_id = doc["env_id"]
    task_text = (f"`gym.make(\"toe_env:{env_id}\")`, the id's own task (toe_env/tasks.py, "
                 f"docs/envs/{env_id}.md)")
    if cset.env_kwargs:
        task_text += " with " + ", ".join(f"{k}={v}" for k, v in cset.env_kwargs.items())
    on_course = cset.name == "course"
    held_out = (f"Held-out course: {len(cset)} episodes per policy ({len(cset.bins)} start "
                "slopes, the slope changing along each episode: docs/env.md, \"Slope "
                "courses\"; a slope bin is that of the start slope" if on_course else
                f"Held-out set: {len(cset)} episodes per policy ({_slopes_text(cset)}")
    lines = [f"# Agents against hand-tuned heights: {doc['env_id']} ({doc['budget']} budget"
             + (", held-out slope course)" if on_course else ")"),
             "", "Made by:", "", "```", made_by(doc, out, on_course), "```", "",
             (f"{held_out}, seeds from 1_000_000; see agents/conditions.py) on {task_text}. "
              "Steps walked = completed heel strikes; limit "
              f"{_step_limit(env_id)}."), "",
             *_version_lines(env_id),
             "## Verdict", "", verdict_text, "",
             "## Across training seeds", "",
             ("Agarwal et al. (2021), with rliable (agents/aggregate.py): per policy, the "
              "interquartile mean (IQM) of its mean steps per slope bin over all its runs "
              "(training seeds) and bins, with a 95 % stratified-bootstrap CI (runs "
              "resampled within each bin), and for the agents P(better than the best "
              "fixed heights): the chance that one of its runs walks further than the "
              "baseline in a random bin (ties count half). Fixed heights and LQR are "
              "deterministic on the held-out set: one run each, no CI over runs (their CIs "
              "over episodes are in the tables below)."), "",
             agg_table, f"![Performance profiles: the share of runs and bins walking at "
             f"least a given mean number of steps]({PROFILE_PLOT})", "",
             "## All slopes (each seed its own row)", "", format_table(rows, "all")]
    several = len(cset.bins) > 1  # (one bin: its table is the one above)
    if several:
        lines += ["![Mean steps per slope bin, per policy](steps_vs_slope.png)", "",
                  "<details><summary>Per slope bin: the table of each bin</summary>", ""]
        for b in cset.bins:
            lines += [f"### {cset.bin_label(b)}", "", format_table(rows, cset.bin_label(b))]
        lines += ["</details>", ""]
    lines += [f"![An example episode of the best fixed heights and the best agent run]"
              f"({EXAMPLE_FILE.replace('.json', '.png')})", ""]
    lines += _pins_section(rows)
    per_bin = "; ".join(f"bin {p['bin']}: toe {format_height(p['toe'])}"
                        + ("" if p["arch"] is None else f", arch {format_height(p['arch'])}")
                        for p in tuned["per_slope"])
    lines += ["## Hand-tuned heights", "", summary_line(tuned), ""]
    lines += [f"Per slope bin: {per_bin}", ""] if several else []
    nt = overall_rows(rows).get("no toe")
    if nt is not None:
        lines += [no_toe_note(doc["env_id"], nt), ""]
    if timings:
        lines += ["## Time", "", ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
                  + reused_note(reused), ""]
    lines += [("Files: summary.csv / summary.json (per policy and slope bin), episodes.csv, "
               f"{AGGREGATE_FILE} (across seeds), {PROFILE_PLOT}, {TUNED_FILE}, "
               "steps_vs_slope.png, example_trajectories.png/json."), ""]
    write_output(out / "README.md", "\n".join(lines))
