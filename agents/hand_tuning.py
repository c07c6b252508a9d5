"""The hand-tuned baseline: fixed toe and arch heights searched on the tuning set.

It stands for a person tuning the pins by hand: try a coarse grid of heights, then refine
around the best on a finer grid, keeping whatever walks most steps on average. Done once
over all tuning conditions (``global``) and once per slope bin (``per_slope``: a person
who retunes for each slope; where the env's slope is fixed the tuning set has one bin, and
its entry is the global heights). The tuning set (:func:`agents.conditions.tuning_set`) shares
no seed and no slope with the held-out evaluation set.

The search scores heights on the tuning set's fitting part only. Its validation part (the
same slopes, other seeds) then walks the global and the per-slope heights once more, and
the file records those scores and which did better there (:func:`better_on_validation`).
That is the score to choose between the two by (``compare``'s residual rung does): on the
fitting episodes the per-slope heights win by construction (each bin's are the best of
the bin's own episodes, the global heights among the candidates), however little their
lead carries over to other episodes.

Each height tried is one job of an executor (:mod:`toe_env.executor`: this process, local
worker processes, or Ray; ``tune-heights --workers N --ray ADDRESS``), which walks it over
every tuning episode; the same tuning set gives the same heights on every executor.

Ties (common: steps are integers and many heights never touch) go to the height found
first in grid order, i.e. the lowest toe, then the lowest arch. Output: a JSON file with
``kind = "hand_tuned_heights"`` that :func:`agents.policies.load_heights_json` reads.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from toe_env.executor import SerialExecutor

from .conditions import Condition, ConditionSet, tuning_set
from .evaluate import make_env, rollout
from .fileio import OutputPathError, check_writable_dir, name_too_long, write_json
from .policies.base import PolicyError, format_height, height_ranges
from .policies.fixed import FixedHeights


def _grid(lo: float, hi: float, n: int) -> np.ndarray:
    return np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])


@dataclass(frozen=True)
class HeightsJob:
    """One fixed (toe, arch) [m; None: retracted] walked over the tuning episodes
    ``conditions``, for an executor (picklable: plain values only)."""

    env_id: str
    env_kwargs: dict
    toe: float | None
    arch: float | None
    conditions: tuple[Condition, ...]


def _narrowed(ranges, search: dict) -> tuple:
    """The env's (toe, arch) height ranges [m] narrowed to ``search`` (tune_heights)."""
    unknown = set(search) - {"toe", "arch"}
    if unknown:
        raise ValueError(f"search_ranges: unknown pin(s) {sorted(unknown)}; known: toe, arch")
    out = []
    for name, full in zip(("toe", "arch"), ranges, strict=True):
        if name not in search:
            out.append(full)
            continue
        if full is None:
            raise ValueError(f"search_ranges: this env has no {name} pin to search")
        lo, hi = (float(v) for v in search[name])
        if not (full[0] - 1e-12 <= lo <= hi <= full[1] + 1e-12):
            raise ValueError(f"search_ranges: the {name} range ({lo}, {hi}) m is not inside "
                             f"the env's {name} heights ({full[0]}, {full[1]}) m with lo <= hi")
        out.append((lo, hi))
    return tuple(out)


def _range_text(r: tuple[float, float]) -> str:
    return f"{format_height(r[0])} to {format_height(r[1])}"


def score_heights(job: HeightsJob) -> np.ndarray:
    """Steps walked on each of ``job.conditions`` with the job's fixed heights (in
    whichever process the executor picked; one env for all of them)."""
    env = make_env(job.env_id, job.env_kwargs)
    try:
        pol = FixedHeights(job.toe, job.arch)
        return np.array([rollout(env, pol, c).steps for c in job.conditions], dtype=float)
    finally:
        env.close()


def tune_heights(env_id: str, n_coarse: int = 9, n_fine: int = 5, n_per_bin: int = 8,
                 progress: bool = True, out: str | Path | None = None,
                 out_flag: str = "out", executor=None,
                 n_validation_per_bin: int | None = None,
                 search_ranges: dict[str, tuple[float, float]] | None = None) -> dict:
    """Search fixed heights on ``n_per_bin`` fitting episodes per slope bin, then walk the
    global and per-slope heights found on ``n_validation_per_bin`` (default
    ``n_per_bin``) validation episodes per bin; returns (and writes to ``out``) the
    tune-heights document. ``out`` is checked before the search starts
    (:func:`check_output_file`; its error names ``out_flag``, e.g. ``"--out"``), and
    written atomically at the end. Each height tried is a :class:`HeightsJob` of
    ``executor`` (default: this process), and so is each height validated.

    ``search_ranges`` (``{"toe": (lo, hi), "arch": (lo, hi)}`` [m], either key optional)
    narrows the grids to part of a pin's range (default: the whole range of the env's
    heights): a ``ValueError`` naming the pin if a range is not inside the env's or has
    ``lo > hi``."""

    executor = executor if executor is not None else SerialExecutor()
    if out is not None:
        out = check_output_file(out, out_flag)
    t0 = time.time()
    cset = tuning_set(env_id, n_per_bin=n_per_bin)
    vset = tuning_set(env_id, n_per_bin=n_per_bin if n_validation_per_bin is None
                      else n_validation_per_bin, part="validation")
    env = make_env(env_id, cset.env_kwargs)
    env.reset(seed=0)
    toe_r, arch_r = _narrowed(height_ranges(env), search_ranges or {})
    has_arch = arch_r is not None
    scores: dict[tuple, np.ndarray] = {}

    env.close()
    conditions = tuple(cset.conditions)

    def evaluate(points, desc):
        """Steps walked on every tuning episode by each new (toe, arch) of ``points``
        (one executor job per height; the progress bar counts heights)."""
        todo = [p for p in points if p not in scores]
        steps = executor.map(score_heights, [HeightsJob(env_id, dict(cset.env_kwargs), toe, arch,
                                                        conditions) for toe, arch in todo],
                             desc=desc, progress=progress)
        scores.update(zip(todo, steps, strict=True))

    def coarse_points():
        toes = _grid(*toe_r, n_coarse)
        arches = _grid(*arch_r, max(n_coarse - 3, 2)) if has_arch else [None]
        return [(float(t), None if a is None else float(a)) for t in toes for a in arches]

    coarse = coarse_points()
    evaluate(coarse, f"tune {env_id}: coarse grid")
    toe_step = (toe_r[1] - toe_r[0]) / max(n_coarse - 1, 1)
    arch_step = ((arch_r[1] - arch_r[0]) / max(n_coarse - 4, 1)) if arch_r is not None else 0.0
    bins = cset.bins
    masks: dict[str | int, np.ndarray] = {"global": np.ones(len(cset), bool)}
    for b in bins:
        masks[b] = np.array([c.bin == b for c in cset.conditions])

    def best_of(mask, points):
        best, best_val = None, -np.inf
        for p in points:
            v = float(scores[p][mask].mean())
            if v > best_val + 1e-12:
                best, best_val = p, v
        return best, best_val

    results: dict[str | int, dict[str, Any]] = {}
    for key, mask in masks.items():
        p0, _ = best_of(mask, coarse)
        toes = np.clip(p0[0] + np.linspace(-0.5, 0.5, n_fine) * toe_step, *toe_r)
        if arch_r is not None:
            arches = np.clip(p0[1] + np.linspace(-0.5, 0.5, n_fine) * arch_step, *arch_r)
        else:
            arches = [None]
        fine = sorted({(float(t), None if a is None else float(a)) for t in toes for a in arches},
                      key=lambda p: (p[0], -1 if p[1] is None else p[1]))
        evaluate(fine, f"tune {env_id}: refine {'all slopes' if key == 'global' else f'bin {key}'}")
        p, v = best_of(mask, coarse + [q for q in fine if q not in coarse])
        results[key] = {"toe": p[0], "arch": p[1], "mean_steps": v,
                        "median_steps": float(np.median(scores[p][mask]))}
    validation = validate(env_id, results["global"], [results[b] for b in bins], vset,
                          executor, progress)
    doc = {
        "kind": "hand_tuned_heights",
        "env_id": env_id,
        "units": "m",
        "method": f"coarse grid {n_coarse} toe x {max(n_coarse - 3, 2) if has_arch else 1} arch, "
                  f"then a {n_fine}x{n_fine if has_arch else 1} grid around the best (half a "
                  "coarse cell each way); objective: mean steps walked on the tuning set's "
                  "fitting part (tuning_set); global against per-slope heights scored on "
                  "its validation part (validation)"
                  + ("" if not search_ranges else
                     f"; heights searched within toe {_range_text(toe_r)}"
                     + (f", arch {_range_text(arch_r)}" if has_arch else "")),
        "global": results["global"],
        "per_slope": [{"bin": b, "slope_lo": cset.bin_edges[b], "slope_hi": cset.bin_edges[b + 1],
                       **results[b]} for b in bins],
        "tuning_set": {"n_conditions": len(cset), "n_per_bin": n_per_bin,
                       "seeds": [c.seed for c in cset.conditions],
                       "slopes": [c.slope for c in cset.conditions],
                       "env_kwargs": cset.env_kwargs},
        "validation": validation,
        "n_heights_tried": len(scores),
        "seconds": time.time() - t0,
        "all_scores": [{"toe": p[0], "arch": p[1], "mean_steps": float(s.mean())}
                       for p, s in scores.items()],
    }
    if out is not None:
        write_json(out, doc)
    return doc


def validate(env_id: str, glob: dict, per_bin: list[dict], vset: ConditionSet, executor,
             progress: bool = True) -> dict:
    """The ``validation`` entry of the tune-heights document: the mean steps of the
    ``glob`` heights (``{"toe", "arch"}`` [m]) on the validation episodes ``vset``, those
    of each bin's heights ``per_bin[b]`` on that bin's validation episodes, their mean
    (every bin has as many episodes), and which did better
    (:func:`better_on_validation`). Each distinct height is one :class:`HeightsJob` of
    ``executor``, walked over every validation episode."""
    points = list(dict.fromkeys((h["toe"], h["arch"]) for h in [glob, *per_bin]))
    steps = executor.map(score_heights, [HeightsJob(env_id, dict(vset.env_kwargs), toe, arch,
                                                    tuple(vset.conditions))
                                         for toe, arch in points],
                         desc=f"tune {env_id}: validation", progress=progress)
    scores = dict(zip(points, steps, strict=True))
    bins = np.array([c.bin for c in vset.conditions])
    bin_means = [float(scores[(h["toe"], h["arch"])][bins == b].mean())
                 for b, h in zip(vset.bins, per_bin, strict=True)]
    doc: dict[str, Any] = {
        "n_conditions": len(vset), "n_per_bin": len(vset) // len(vset.bins),
        "seeds": [c.seed for c in vset.conditions],
        "slopes": [c.slope for c in vset.conditions],
        "global_mean_steps": float(scores[(glob["toe"], glob["arch"])].mean()),
        "per_slope_bin_mean_steps": bin_means,
        "per_slope_mean_steps": float(np.mean(bin_means)),
    }
    doc["better"] = better_on_validation({"validation": doc}, "the validation")
    return doc


def better_on_validation(doc: dict, source: str | Path) -> str:
    """Which heights of the tune-heights document ``doc`` walked further on the validation
    part of the tuning set: ``"per_slope"`` if the mean of the per-slope heights' bin means
    there exceeds the global heights' mean steps there, else ``"global"`` (a tie goes to
    the global heights). A :class:`agents.policies.PolicyError` naming ``source`` (the
    file) if ``doc`` has no validation scores (a file written before the tuning set had a
    validation part: tune again)."""
    try:
        v = doc["validation"]
        glob, per_slope = float(v["global_mean_steps"]), float(v["per_slope_mean_steps"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyError(f"tuned heights {source} have no validation scores ({exc!s}); "
                          "tune them again (toe-walker tune-heights, or compare's tune "
                          "stage) to choose between global and per-slope heights") from None
    return "per_slope" if per_slope > glob else "global"


def check_output_file(path: str | Path, flag: str) -> Path:
    """``path`` as a file that can be written: its folder passes
    :func:`agents.fileio.check_writable_dir` and no folder stands at ``path`` itself;
    else :class:`agents.fileio.OutputPathError` naming ``flag``."""
    path = Path(path)
    check_writable_dir(path.parent, flag)
    too_long = name_too_long(path)
    if too_long:
        raise OutputPathError(f"{flag} {path}: {too_long}")
    if path.is_dir():
        raise OutputPathError(f"{flag} {path}: is a folder; give a file name (e.g. "
                              f"{path / 'heights.json'})")
    return path


def summary_line(doc: dict) -> str:
    """One line on the tuned global heights and what they walked on the tuning set's fitting
    part, then the global and per-slope heights' mean steps on its validation part (left
    out for a file written before the tuning set had one)."""
    g = doc["global"]
    line = (f"hand-tuned {doc['env_id']}: toe {format_height(g['toe'])}, arch "
            f"{format_height(g['arch'])}: {g['mean_steps']:.1f} mean steps on the tuning set "
            f"({doc['n_heights_tried']} heights, {doc['seconds']:.0f} s)")
    v = doc.get("validation")
    if v is None:
        return line
    return (f"{line}; on its validation episodes {v['global_mean_steps']:.1f} mean steps, "
            f"the heights per slope {v['per_slope_mean_steps']:.1f}")
