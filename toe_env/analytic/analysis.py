"""Gait analysis over a grid of slopes and fixed toe and arch heights.

For every grid point (slope gamma [rad], toe height [m] or retracted, arch height [m] or
retracted) :func:`analyze_grid` looks for the period-one gaits of the analytic model
(planar: Garcia's limit with the toe; 3D: hip half-width ``k``), and records whether one
exists, the least unstable one's Floquet multipliers, speed [m/s], step length [m], step
time [s], energy lost per step [J], the contacts, the other distinct gaits, and a basin
estimate: the steps walked from seeded random perturbations of growing size (angles
[rad], rates in the time unit sqrt(l/g); see :func:`toe_env.analytic.control.perturbation`).

Gaits are found by one search, :func:`toe_env.analytic.gait.search_gaits`: Newton from the
gaits of the neighbouring grid points (continuation in slope, toe and arch, in both
directions) and from a seeded multi-start sample (docs/analysis.md gives its size and
ranges). :func:`k_continuation` (Garcia's gait at ``k = 0`` stepped up in k) is kept for
the LQR experiment's gait at k = 0.1 m.

:func:`controller_experiment` builds the LQR step-to-step controller of
:mod:`toe_env.analytic.control` on a laterally unstable 3D gait and measures the
perturbation size it tolerates against fixed heights.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import jsonio
from ..fileio import atomic_write, savefig_atomic, write_text_atomic
from .control import (
    ControlError,
    MidStanceLQR,
    StepToStepLQR,
    lqr_policy_factory,
    perturbation,
    push_tolerance,
    tolerated_perturbation,
    walk_policy,
)
from .gait import Gait, GaitNotFound, find_gait, merge_gaits, search_gaits
from .params import AnalyticWalkerParams, FootHeights, ParameterError
from .simulator import AnalyticWalker

DEFAULT_BASIN_SIZES = (1e-6, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1)
MODELS = ("planar", "3d")


@dataclass
class GridRow:
    """One grid point of :func:`analyze_grid` (NaN where no gait was found)."""

    model: str
    k: float
    """Half hip width [m]."""
    slope: float
    """[rad]"""
    toe: float | None
    """Toe height [m]; None = retracted."""
    arch: float | None
    """Arch height [m]; None = retracted."""
    found: bool
    max_multiplier: float = math.nan
    """Largest |Floquet multiplier| (< 1: stable)."""
    leading_multiplier_re: float = math.nan
    leading_multiplier_im: float = math.nan
    sagittal_max_multiplier: float = math.nan
    """Largest |multiplier| whose eigenvector is mostly sagittal (3D) or all (planar)."""
    speed: float = math.nan
    """[m/s]"""
    step_length: float = math.nan
    """[m]"""
    step_time: float = math.nan
    """[s]"""
    energy_lost: float = math.nan
    """[J] per step"""
    contacts: str = ""
    theta: float = math.nan
    """Fixed point's stance angle [rad]."""
    basin: float = math.nan
    """Largest perturbation size with every trial walking basin_steps steps."""
    basin_steps_smallest: float = math.nan
    """Mean steps walked from the smallest perturbation size."""
    multipliers: list = field(default_factory=list)
    """[[re, im], ...] largest first."""
    state: list = field(default_factory=list)
    basin_mean_steps: list = field(default_factory=list)
    n_gaits: int = 0
    """Distinct gaits found at this point (the row's numbers are the least unstable's)."""
    gaits: list = field(default_factory=list)
    """Each distinct gait: state, max_multiplier, step_length [m], step_time [s], pivots."""

    def csv_row(self) -> dict:
        d = asdict(self)
        d["toe"] = "none" if self.toe is None else self.toe
        d["arch"] = "none" if self.arch is None else self.arch
        d["multipliers"] = ";".join(f"{re:.6g}{im:+.6g}j" for re, im in self.multipliers)
        d["state"] = ";".join(f"{v:.9g}" for v in self.state)
        d["basin_mean_steps"] = ";".join(f"{v:.3g}" for v in self.basin_mean_steps)
        d["gaits"] = ";".join(f"{g['max_multiplier']:.4g}@{g['step_length']:.4g}m"
                              for g in self.gaits)  # the JSON has every field
        return d


def _sagittal_max(g: Gait) -> float:
    if g.planar:
        return g.max_multiplier
    ev, V = np.linalg.eig(g.jacobian)
    best = 0.0
    for lam, v in zip(ev, V.T, strict=True):
        a = np.abs(v)
        if a[[0, 1, 3, 4]].sum() > a[[2, 5]].sum():
            best = max(best, abs(lam))
    return float(best)


def k_continuation(params: AnalyticWalkerParams, slope: float, heights: FootHeights,
                   dk: float = 0.01, guess=None) -> Gait:
    """The 3D gait at ``params.k`` by continuation in k from k = 0 (Garcia's gait with
    alpha = 0), Newton from the previous k's fixed point at each step of ``dk`` [m]."""
    if params.planar:
        raise ParameterError("k continuation is for the 3D model (planar=False)")
    if not (0 < dk <= 0.1):
        raise ParameterError(f"dk = {dk!r} m must lie in (0, 0.1]")
    x = guess
    if x is None:
        planar = AnalyticWalker(AnalyticWalkerParams.planar_garcia(l=params.l, l_fx=params.l_fx, g=params.g,
                                                   m_h=params.m_h), slope)
        x = find_gait(planar, FootHeights(toe=None, arch=None)).state
    ks = list(np.arange(0.0, params.k, dk)) + [params.k]
    g = None
    for kk in ks:
        g = find_gait(AnalyticWalker(params.replace(k=float(kk)), slope), heights, guess=x)
        x = g.state
    assert g is not None  # ks ends with params.k: the loop ran at least once
    return g


def arch_continuation(walker: AnalyticWalker, toe: float | None, arch: float, base: Gait,
                      frac: float = 0.83, step: float = 0.0002) -> Gait | None:
    """Gait with the arch at ``arch`` [m] by continuation from the arch-retracted gait
    ``base``: Newton from ``base`` at ``frac`` of the arch's reach (``w tan`` of the largest
    roll in the stance: there the arch touches late), then down in steps of ``step`` [m].
    None if it fails."""
    res = walker.step(base.state, FootHeights(toe=toe, arch=None), record=True)
    if res.fell or res.trajectory is None:
        return None
    reach = walker.params.w * math.tan(max(0.0, float(np.max(res.trajectory.y[:, 2]))))
    start = frac * reach
    if arch >= start:
        return _try(walker, FootHeights(toe=toe, arch=arch), [base.state])
    x = base.state
    g = None
    for a in list(np.arange(start, arch, -step)) + [arch]:
        gg = _try(walker, FootHeights(toe=toe, arch=float(a)), [x])
        if gg is not None:
            x, g = gg.state, gg
        else:
            g = None
    return g


def _heights(toe, arch, planar) -> FootHeights:
    return FootHeights(toe=toe, arch=None if planar else arch)


def _try(walker: AnalyticWalker, heights: FootHeights, guesses: Iterable) -> Gait | None:
    for guess in guesses:
        if guess is None:
            continue
        try:
            return find_gait(walker, heights, guess=guess)
        except (GaitNotFound, ParameterError, np.linalg.LinAlgError):
            continue
    return None


def parse_heights(text: str) -> list[float | None]:
    """'none,0.03,0.05' -> [None, 0.03, 0.05] (metres)."""
    out: list[float | None] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if part.lower() in ("none", "off", "retracted"):
            out.append(None)
            continue
        try:
            v = float(part)
        except ValueError:
            raise ValueError(f"height {part!r} is neither metres nor 'none'") from None
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"height {part!r} must be finite and >= 0 m")
        out.append(v)
    if not out:
        raise ValueError(f"no heights in {text!r}")
    return out


def _neighbours(key: tuple[int, int, int], shape: tuple[int, int, int], side: int):
    """Grid indices next to ``key`` along slope, toe and arch, on one ``side`` (-1: the
    ones visited before it in the forward pass, +1: after)."""
    for axis in range(3):
        nb = list(key)
        nb[axis] += side
        if 0 <= nb[axis] < shape[axis]:
            yield tuple(nb)


def analyze_grid(model: str, slopes: Sequence[float], toes: Sequence[float | None],
                 arches: Sequence[float | None] = (None,), k: float = 0.5,
                 params: AnalyticWalkerParams | None = None,
                 basin_sizes: Sequence[float] = DEFAULT_BASIN_SIZES, basin_trials: int = 4,
                 basin_steps: int = 50, seed: int = 0, progress: bool = True,
                 n_starts: int = 64, executor=None) -> list[GridRow]:
    """Gaits and their stability over slopes x toe heights x arch heights.

    At every grid point :func:`~toe_env.analytic.gait.search_gaits` runs Newton from
    ``n_starts`` seeded multi-start guesses and, in 3D, from Garcia's gait continued in k
    from k = 0 (:func:`k_continuation`, with the point's toe); then a pass over the grid
    runs Newton from the gaits found at the neighbouring points (continuation in slope, toe
    and arch), with the arch also from the arch-free gait of its slope and toe
    (:func:`arch_continuation`); a second pass, in reverse order, runs Newton from the
    neighbours found later (continuation the other way). A row reports the least unstable
    of the distinct gaits found there (``n_gaits`` counts them; ``gaits`` lists each one's
    state, largest multiplier, step length and pivots).

    The multi-start searches (one job per slope and toe) and the basin estimates (one job
    per row with a gait) are independent jobs of ``executor`` (:mod:`toe_env.executor`;
    default: one after the other in this process); the two continuation passes, where each
    point starts from its neighbours, run in this process. The same arguments give the
    same rows on every executor.

    Args:
        model: "planar" (Garcia's limit, k = 0, no arch) or "3d".
        slopes: slopes [rad], each in (0, 0.5).
        toes, arches: heights [m] or None (retracted); arches ignored in the planar model.
            Toe neighbours are taken in the order given, arches retracted first and then
            from the highest down.
        k: hip half-width of the 3D model [m] (default the paper's 0.5 m).
        params: base parameters (default: the paper's; planar: ``planar_garcia()``).
        basin_sizes, basin_trials, basin_steps: the basin estimate of the row's gait
            (sizes increasing; ``basin_trials`` seeded draws per size; a trial succeeds if
            it walks ``basin_steps`` steps). ``basin_trials = 0`` skips it.
        seed: seed of the multi-start sample and of the perturbations (the same draws at
            every grid point).
        progress: tqdm bars over the jobs and the grid points.
        n_starts: multi-start guesses per grid point (``sample_guesses``).
        executor: a :mod:`toe_env.executor` executor (``SerialExecutor``,
            ``LocalExecutor``, ``RayExecutor``) for the independent jobs.
    """
    from ..executor import SerialExecutor

    executor = executor if executor is not None else SerialExecutor()
    planar, params, slope_list, toe_list, arch_list = _grid_axes(model, slopes, toes, arches, k,
                                                                 params, n_starts)
    order = [(i, j, m) for i in range(len(slope_list)) for j in range(len(toe_list))
             for m in range(len(arch_list))]
    what = f"analyze {model} (k = {params.k:g} m)"
    starts = executor.map(_start_gaits, [
        StartJob(params, planar, slope_list[i], toe_list[j], tuple(arch_list), n_starts, seed)
        for i in range(len(slope_list)) for j in range(len(toe_list))],
        desc=f"{what}: multi-start", progress=progress)
    start_of = {(i, j): s for (i, j), s in zip(
        itertools.product(range(len(slope_list)), range(len(toe_list))), starts, strict=True)}
    walker = AnalyticWalker(params, slope_list[0])  # moved to each slope in turn
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=2 * len(order), desc=f"{what}: continuation", unit="point",
                   leave=False)
    found = _search_grid(walker, planar, slope_list, toe_list, arch_list, order, start_of, bar)
    if bar is not None:
        bar.close()

    basin_keys = [key for key in order if found[key]] if basin_trials > 0 else []
    basins = executor.map(_basin, [
        BasinJob(params, slope_list[i], found[i, j, m][0].state,
                 _heights(toe_list[j], arch_list[m], planar), tuple(basin_sizes),
                 basin_trials, basin_steps, seed)
        for i, j, m in basin_keys], desc=f"{what}: basins", progress=progress)
    basin_of = dict(zip(basin_keys, basins, strict=True))
    rows: list[GridRow] = []
    for key in order:
        i, j, m = key
        row = GridRow(model=model, k=params.k, slope=slope_list[i], toe=toe_list[j],
                      arch=None if planar else arch_list[m], found=bool(found[key]))
        if found[key]:
            _fill(row, found[key], basin_of.get(key))
        rows.append(row)
    return rows


@dataclass(frozen=True)
class StartJob:
    """The independent searches of one slope [rad] and toe [m or None], for an executor:
    the multi-start search at each arch [m or None] and, in 3D, Garcia's gait followed in
    k (picklable: plain values only)."""

    params: AnalyticWalkerParams
    planar: bool
    slope: float
    toe: float | None
    arches: tuple[float | None, ...]
    n_starts: int
    seed: int


@dataclass
class StartGaits:
    """What one :class:`StartJob` found: the gaits of each arch's multi-start search (in
    the job's arch order) and the state of the k-continued gait ([] if it folds, or
    planar)."""

    by_arch: list[list[Gait]]
    from_k0: list[np.ndarray]


def _start_gaits(job: StartJob) -> StartGaits:
    """Run one :class:`StartJob` (in whichever process the executor picked)."""
    walker = AnalyticWalker(job.params, job.slope)
    by_arch = [search_gaits(walker, _heights(job.toe, arch, job.planar), n_starts=job.n_starts,
                            seed=job.seed).gaits for arch in job.arches]
    from_k0: list[np.ndarray] = []
    if not job.planar:
        try:
            from_k0 = [k_continuation(job.params, job.slope,
                                      FootHeights(toe=job.toe, arch=None)).state]
        except (GaitNotFound, ParameterError, np.linalg.LinAlgError):
            pass
    return StartGaits(by_arch, from_k0)


@dataclass(frozen=True)
class BasinJob:
    """The basin estimate of one gait (state, slope [rad], heights [m]), for an executor
    (:func:`toe_env.analytic.control.tolerated_perturbation` with fixed heights)."""

    params: AnalyticWalkerParams
    slope: float
    state: np.ndarray
    heights: FootHeights
    sizes: tuple[float, ...]
    n_trials: int
    n_steps: int
    seed: int


def _basin(job: BasinJob):
    """Run one :class:`BasinJob`; its ``ToleranceResult``."""
    walker = AnalyticWalker(job.params, job.slope)
    return tolerated_perturbation(walker, job.state, job.heights, None, job.sizes,
                                  n_trials=job.n_trials, n_steps=job.n_steps, seed=job.seed)


def _grid_axes(model: str, slopes: Sequence[float], toes: Sequence[float | None],
               arches: Sequence[float | None], k: float, params: AnalyticWalkerParams | None,
               n_starts: int) -> tuple[bool, AnalyticWalkerParams, list[float],
                                       list[float | None], list[float | None]]:
    """:func:`analyze_grid`'s checked inputs: ``(planar, params, slopes, toes, arches)``
    with the slopes [rad] sorted and the arches [m] in search order."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    slope_list = sorted(float(s) for s in slopes)
    if not slope_list or any(not (0.0 < s < 0.5) for s in slope_list):
        raise ValueError(f"slopes must be non-empty and in (0, 0.5) rad, got {slope_list}")
    if int(n_starts) != n_starts or n_starts < 0:
        raise ValueError(f"n_starts must be an integer >= 0, got {n_starts!r}")
    planar = model == "planar"
    if params is None:
        params = AnalyticWalkerParams.planar_garcia() if planar else AnalyticWalkerParams(k=float(k))
    elif planar:
        params = params.replace(k=0.0, planar=True)
    else:
        params = params.replace(k=float(k), planar=False)
    toe_list = list(toes)
    # arches: retracted first, then from the highest down (each continues from the last)
    arch_list: list[float | None] = (
        [None] if planar else sorted(arches, key=lambda a: -math.inf if a is None else -a))
    for h in toe_list:
        if h is not None:
            FootHeights(toe=h).validate(params)
    for h in arch_list:
        if h is not None:
            FootHeights(toe=None, arch=h).validate(params)
    return planar, params, slope_list, toe_list, arch_list


def _search_grid(walker: AnalyticWalker, planar: bool, slopes: list[float],
                 toes: list[float | None], arches: list[float | None],
                 order: list[tuple[int, int, int]], start_of: dict[tuple[int, int], StartGaits],
                 bar) -> dict[tuple[int, int, int], list[Gait]]:
    """:func:`analyze_grid`'s two continuation passes over the grid points ``order``,
    starting from the independent searches ``start_of[slope index, toe index]``: the
    distinct gaits found at each point, least unstable first (``bar`` is updated once per
    point and pass)."""
    shape = (len(slopes), len(toes), len(arches))
    found: dict[tuple[int, int, int], list[Gait]] = {
        key: merge_gaits(start_of[key[:2]].by_arch[key[2]]) for key in order}
    for side, keys in ((-1, order), (+1, order[::-1])):
        for key in keys:
            i, j, m = key
            walker.set_slope(slopes[i])
            heights = _heights(toes[j], arches[m], planar)
            guesses = [g.state for nb in _neighbours(key, shape, side) for g in found.get(nb, ())]
            if side < 0:
                guesses += start_of[i, j].from_k0
                arch = arches[m]
                if arch is not None and None in arches:  # arch lowered onto the gait
                    for base in found.get((i, j, arches.index(None)), ()):
                        g = arch_continuation(walker, toes[j], arch, base)
                        if g is not None:
                            guesses.append(g.state)
            res = search_gaits(walker, heights, n_starts=0, guesses=guesses)
            found[key] = merge_gaits(found[key] + res.gaits)
            if bar is not None:
                bar.update(1)
    return found


def _fill(row: GridRow, gaits: Sequence[Gait], tol) -> None:
    """Fill ``row`` from the distinct gaits of its point (least unstable first) and the
    basin estimate ``tol`` of the first (None: skipped)."""
    g = gaits[0]
    if tol is not None:
        row.basin = tol.tolerated
        row.basin_mean_steps = tol.mean_steps()
        row.basin_steps_smallest = tol.mean_steps()[0]
    m = g.multipliers
    row.n_gaits = len(gaits)
    row.gaits = [{"state": h.state.tolist(), "max_multiplier": h.max_multiplier,
                  "step_length": h.step_length, "step_time": h.period,
                  "pivots": list(h.pivots)} for h in gaits]
    row.max_multiplier = g.max_multiplier
    row.leading_multiplier_re = float(m[0].real)
    row.leading_multiplier_im = float(m[0].imag)
    row.sagittal_max_multiplier = _sagittal_max(g)
    row.speed = g.speed
    row.step_length = g.step_length
    row.step_time = g.period
    row.energy_lost = g.energy_lost
    row.contacts = "+".join(g.contacts)
    row.theta = float(g.state[0])
    row.multipliers = [[float(z.real), float(z.imag)] for z in m]
    row.state = g.state.tolist()


# --------------------------------------------------------------------------------------
# Summaries.

def stability_boundary(rows: Sequence[GridRow], toe, arch=None) -> float | None:
    """First slope [rad] (increasing) where the largest multiplier crosses 1 from below
    for the given heights, linearly interpolated between grid slopes; None if none."""
    pts = [(r.slope, r.max_multiplier) for r in rows
           if r.toe == toe and r.arch == arch and r.found]
    pts.sort()
    for (s0, m0), (s1, m1) in itertools.pairwise(pts):
        if m0 < 1.0 <= m1:
            return s0 + (1.0 - m0) * (s1 - s0) / (m1 - m0)
    return None


def most_stable(rows: Sequence[GridRow]) -> list[dict]:
    """Per slope, the heights with the smallest largest multiplier among found gaits."""
    out: list[dict] = []
    for s in sorted({r.slope for r in rows}):
        cand = [r for r in rows if r.slope == s and r.found]
        if not cand:
            out.append({"slope": s, "toe": None, "arch": None, "max_multiplier": None})
            continue
        b = min(cand, key=lambda r: r.max_multiplier)
        out.append({"slope": s, "toe": b.toe, "arch": b.arch,
                    "max_multiplier": b.max_multiplier, "contacts": b.contacts})
    return out


def summary(rows: Sequence[GridRow]) -> dict:
    combos = sorted({(r.toe, r.arch) for r in rows},
                    key=lambda c: tuple(math.inf if v is None else v for v in c))
    return {
        "n_points": len(rows), "n_found": sum(r.found for r in rows),
        "n_stable": sum(r.found and r.max_multiplier < 1 for r in rows),
        "stability_boundary": [{"toe": t, "arch": a, "slope": stability_boundary(rows, t, a)}
                               for t, a in combos],
        "most_stable": most_stable(rows),
    }


def write_tables(rows: Sequence[GridRow], out_dir: str | Path, stem: str,
                 extra: dict | None = None) -> tuple[Path, Path]:
    """``<stem>.csv`` and ``<stem>.json`` (rows, summary, settings) in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out / f"{stem}.csv", out / f"{stem}.json"
    dicts = [r.csv_row() for r in rows]
    with atomic_write(csv_path) as tmp, open(tmp, "w", newline="") as f:
        fields = list(dicts[0].keys()) if dicts else list(GridRow.__dataclass_fields__)
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(dicts)
    data = {"summary": summary(rows), "rows": [asdict(r) for r in rows], **(extra or {})}
    write_text_atomic(json_path, jsonio.dumps(data, indent=1) + "\n")
    return csv_path, json_path


def _label(h) -> str:
    return "none" if h is None else f"{h * 1000:.1f} mm"


def plot_maps(rows: Sequence[GridRow], out_dir: str | Path, stem: str) -> list[Path]:
    """Maps over slope and heights of the least unstable gait's largest multiplier, step
    length [m] and basin estimate (mean steps walked from the smallest perturbation); the
    multiplier against slope per height, and the most stable heights against slope."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    slopes = sorted({r.slope for r in rows})
    combos = []
    for r in rows:
        if (r.toe, r.arch) not in combos:
            combos.append((r.toe, r.arch))
    labels = [f"toe {_label(t)}" + ("" if rows[0].model == "planar" else f", arch {_label(a)}")
              for t, a in combos]

    def grid_of(attr):
        g = np.full((len(combos), len(slopes)), np.nan)
        for r in rows:
            if r.found:
                g[combos.index((r.toe, r.arch)), slopes.index(r.slope)] = getattr(r, attr)
        return g

    # the slopes as equal columns (the grid need not be evenly spaced), labelled by value
    panels = [("max_multiplier", "largest |Floquet multiplier|", "coolwarm", True),
              ("step_length", "step length [m]", "viridis", False),
              ("basin_steps_smallest", "mean steps walked from the smallest perturbation",
               "magma", False)]
    fig, axes = plt.subplots(1, 3, figsize=(17, 1.2 + 0.22 * len(combos) + 1.5), sharey=True)
    for ax, (attr, title, cmap, log) in zip(axes, panels, strict=True):
        grid = grid_of(attr)
        finite = grid[np.isfinite(grid)]
        norm = None
        if log:
            vmin = max(1e-2, float(finite.min())) if finite.size else 0.1
            vmax = max(vmin * 10, float(finite.max())) if finite.size else 10
            norm = LogNorm(vmin=min(vmin, 0.99), vmax=max(vmax, 1.01))
        im = ax.imshow(np.ma.masked_invalid(grid), aspect="auto", origin="lower", cmap=cmap,
                       norm=norm, interpolation="nearest")
        if log and finite.size and np.nanmin(grid) < 1 < np.nanmax(grid):
            ax.contour(np.nan_to_num(grid, nan=np.inf), levels=[1.0], colors="k",
                       linewidths=1.5)
        ax.set_xticks(range(len(slopes)))
        ax.set_xticklabels([f"{s:.4g} ({math.degrees(s):.3g} deg)" for s in slopes],
                           rotation=60, fontsize=7)
        ax.set_xlabel("slope [rad]")
        fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02)
        ax.set_title(title + " (white: no gait)", fontsize=9)
    axes[0].set_yticks(range(len(combos)))
    axes[0].set_yticklabels(labels, fontsize=6)
    fig.suptitle(f"{rows[0].model}" + ("" if rows[0].model == "planar" else f", k = {rows[0].k:g} m")
                 + ": the least unstable gait found at each point (black contour: multiplier 1)")
    fig.tight_layout()
    p = out / f"{stem}_map.png"
    savefig_atomic(fig, p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    toes = list(dict.fromkeys(t for t, _ in combos))
    for t in toes:  # per toe height, the best arch height at each slope
        best = {sl: math.inf for sl in slopes}  # a gap in the line where there is no gait
        for r in rows:
            if r.toe == t and r.found:
                best[r.slope] = min(best[r.slope], r.max_multiplier)
        if any(math.isfinite(v) for v in best.values()):
            m = [v if math.isfinite(v) else np.nan for v in best.values()]
            axes[0].semilogy(slopes, m, ".-", label=f"toe {_label(t)}", ms=3)
    axes[0].axhline(1.0, color="k", lw=0.8)
    axes[0].set_xlabel("slope [rad]")
    axes[0].set_ylabel("largest |multiplier|" + ("" if rows[0].model == "planar"
                                                 else " (best arch height)"))
    axes[0].legend(fontsize=6)
    ms = most_stable(rows)
    s = [d["slope"] for d in ms if d["max_multiplier"] is not None]
    toe_v = [np.nan if d["toe"] is None else d["toe"] * 1000 for d in ms
             if d["max_multiplier"] is not None]
    arch_v = [np.nan if d["arch"] is None else d["arch"] * 1000 for d in ms
              if d["max_multiplier"] is not None]
    mm = [d["max_multiplier"] for d in ms if d["max_multiplier"] is not None]
    axes[1].plot(s, toe_v, "o-", label="toe height [mm] (gap: retracted)")
    if rows[0].model != "planar":
        axes[1].plot(s, arch_v, "s-", label="arch height [mm] (gap: retracted)")
    axes[1].set_xlabel("slope [rad]")
    axes[1].set_ylabel("most stable height [mm]")
    ax2 = axes[1].twinx()
    ax2.semilogy(s, mm, "k:", label="its largest multiplier")
    ax2.set_ylabel("largest |multiplier| there")
    axes[1].legend(fontsize=7, loc="upper left")
    axes[1].set_title("heights that make the gait most stable")
    fig.tight_layout()
    p = out / f"{stem}_vs_slope.png"
    savefig_atomic(fig, p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


# --------------------------------------------------------------------------------------
# The LQR experiment.

@dataclass
class ControllerSetup:
    """Where the controller experiment runs (defaults: a laterally unstable 3D gait on
    which toe and arch both touch every step)."""

    k: float = 0.1
    """Half hip width [m]."""
    slope: float = 0.009
    """[rad]"""
    toe: float = 0.03
    """Nominal toe height [m]."""
    arch: float = 0.0021
    """Nominal arch height [m]."""
    arch_start: float = 0.0063
    """Continuation in the arch height starts here [m] (Newton from the arch-retracted
    gait; the arch then touches late in the stance)..."""
    arch_step: float = 0.0002
    """...and steps down to ``arch`` by this much [m]."""
    inputs: tuple = ("toe", "arch")
    n_steps: int = 100
    sizes: tuple = (1e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3)
    pushes: tuple = (1e-7, 1e-6, 3e-6, 1e-5, 3e-5)
    """Push sizes of the decision-delay experiment (a push at every heel strike)."""
    n_trials: int = 5
    seed: int = 0


def setup_gait(setup: ControllerSetup) -> tuple[AnalyticWalker, Gait, FootHeights]:
    """The nominal gait: k continuation with the toe, then Newton with the arch from the
    arch-retracted gait."""
    params = AnalyticWalkerParams(k=setup.k)
    walker = AnalyticWalker(params, setup.slope)
    g0 = k_continuation(params, setup.slope, FootHeights(toe=setup.toe, arch=None))
    heights = FootHeights(toe=setup.toe, arch=setup.arch)
    g = _try(walker, heights, [g0.state])
    if g is None:
        # continuation in the arch height from just below the arch's reach
        x = g0.state
        for a in np.arange(setup.arch_start, setup.arch, -setup.arch_step):
            gg = _try(walker, FootHeights(toe=setup.toe, arch=float(a)), [x])
            if gg is not None:
                x = gg.state
        g = _try(walker, heights, [x])
    if g is None:
        raise GaitNotFound(f"no gait for {setup}")
    return walker, g, heights


def controller_experiment(setup: ControllerSetup | None = None, Q=None, R=None,
                          fixed_toes: Sequence[float | None] = (None, 0.0, 0.01, 0.02, 0.03,
                                                                0.04, 0.06, 0.1),
                          fixed_arches: Sequence[float | None] = (None, 0.0, 0.001, 0.0021,
                                                                  0.003, 0.005, 0.01, 0.05),
                          progress: bool = True) -> dict:
    """LQR vs fixed heights from the same seeded perturbations of the nominal gait.

    Returns a dict: the gait (multipliers), the controller (gain, open and closed-loop
    multipliers, the linear closed loop's worst transient growth over 30 steps), the LQR's
    steps per perturbation size and tolerated size, the nominal fixed heights' steps, and
    the best steps walked by any fixed heights on the ``fixed_toes x fixed_arches`` grid at
    the smallest size."""
    setup = setup or ControllerSetup()
    walker, g, heights = setup_gait(setup)
    ctrl = StepToStepLQR(walker, g.state, heights, setup.inputs, Q=Q, R=R)
    Acl = ctrl.closed_loop_matrix()
    transient = max(np.linalg.norm(np.linalg.matrix_power(Acl, i), 2) for i in range(1, 31))
    lqr = tolerated_perturbation(walker, g.state, heights, lqr_policy_factory(ctrl),
                                 setup.sizes, setup.n_trials, setup.n_steps, setup.seed)
    fixed = tolerated_perturbation(walker, g.state, heights, None, setup.sizes,
                                   setup.n_trials, setup.n_steps, setup.seed,
                                   stop_after_fail=False)
    # every fixed height on a grid, from the smallest perturbations
    rng_sizes = [setup.sizes[0]]
    best: dict = {"steps_max": -1}
    combos = [(t, a) for t in fixed_toes for a in fixed_arches]
    it = combos
    if progress:
        from tqdm import tqdm

        it = tqdm(combos, desc="fixed heights", unit="pair")
    fixed_grid = []
    for t, a in it:
        h = FootHeights(toe=t, arch=a)
        res = tolerated_perturbation(walker, g.state, h, None, rng_sizes, setup.n_trials,
                                     setup.n_steps, setup.seed)
        st = res.steps[0]
        fixed_grid.append({"toe": t, "arch": a, "steps": st})
        if max(st) > best["steps_max"]:
            best = {"toe": t, "arch": a, "steps_max": max(st), "steps": st}
    # the cost of the decision delay: a push at every heel strike, seen by the mid-stance
    # controller before it decides and by the strike controller only one step later
    mid = MidStanceLQR(walker, g.state, heights, setup.inputs, Q=Q, R=R)
    delay = push_tolerance(walker, g.state, heights,
                           {"lqr_strike": (ctrl, "strike"), "lqr_mid_stance": (mid, "mid_stance"),
                            "fixed": (None, "strike")},
                           setup.pushes, setup.n_trials, setup.n_steps, setup.seed)
    delay["mid_stance_closed_loop_max"] = float(np.max(np.abs(mid.closed_loop_multipliers())))
    # one closed-loop trajectory for the plot
    rng = np.random.default_rng([setup.seed, 99])
    y0 = g.state + perturbation(walker, setup.sizes[2], rng)
    traj = closed_loop_trace(walker, ctrl, g, heights, y0, setup.n_steps)
    traj_fixed = closed_loop_trace(walker, None, g, heights, y0, setup.n_steps)
    return {
        "setup": asdict(setup),
        "gait": {"state": g.state.tolist(), "max_multiplier": g.max_multiplier,
                 "multipliers_abs": np.abs(g.multipliers).tolist(),
                 "contacts": list(g.contacts), "speed_m_per_s": g.speed,
                 "step_time_s": g.period},
        "controller": ctrl.as_dict() | {
            "closed_loop_multipliers_abs": np.abs(ctrl.closed_loop_multipliers()).tolist(),
            "transient_growth_30": float(transient)},
        "lqr": lqr.as_dict(),
        "fixed_nominal": fixed.as_dict(),
        "fixed_grid_best": best,
        "fixed_grid": fixed_grid,
        "decision_delay": delay,
        "trace_lqr": traj,
        "trace_fixed": traj_fixed,
    }


def closed_loop_trace(walker: AnalyticWalker, ctrl: StepToStepLQR | None, g: Gait,
                      heights: FootHeights, y0, n_steps: int) -> dict:
    """Deviation norm from the gait and the heights chosen at each heel strike."""
    y = np.asarray(y0, float)
    h = heights
    dev, toes, arches = [float(np.linalg.norm(y - g.state))], [], []
    if ctrl is not None:
        ctrl.reset()
    for _ in range(n_steps):
        nxt = ctrl.act(y, h) if ctrl is not None else h
        res = walker.step(y, h)
        if res.fell:
            break
        toes.append(h.toe)
        arches.append(h.arch)
        y, h = res.state, nxt
        dev.append(float(np.linalg.norm(y - g.state)))
    return {"deviation": dev, "toe": toes, "arch": arches}


def plot_controller(result: dict, out_dir: str | Path, stem: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    sizes = result["lqr"]["sizes"]
    axes[0].semilogx(sizes, result["lqr"]["mean_steps"], "o-", label="LQR (toe + arch)")
    axes[0].semilogx(sizes, result["fixed_nominal"]["mean_steps"], "s-",
                     label="fixed nominal heights")
    b = result["fixed_grid_best"]
    axes[0].axhline(b["steps_max"], color="gray", ls=":",
                    label=f"best fixed heights on the grid at {sizes[0]:.0e} "
                          f"(max {b['steps_max']} steps)")
    axes[0].set_xlabel("perturbation size (rad, rad per sqrt(l/g))")
    axes[0].set_ylabel(f"mean steps walked (of {result['setup']['n_steps']})")
    axes[0].legend(fontsize=7)
    axes[0].set_title("steps from seeded perturbations")
    for key, lab in (("trace_lqr", "LQR"), ("trace_fixed", "fixed")):
        axes[1].semilogy(result[key]["deviation"], ".-", label=lab)
    axes[1].set_xlabel("step")
    axes[1].set_ylabel("|x_k - x*|")
    axes[1].legend()
    s = result["setup"]
    axes[1].set_title(f"one trial at {sizes[2]:.0e}: k = {s['k']} m, slope {s['slope']} rad, "
                      f"toe {s['toe'] * 1e3:.1f} mm, arch {s['arch'] * 1e3:.1f} mm", fontsize=8)
    fig.tight_layout()
    p = Path(out_dir) / f"{stem}.png"
    p.parent.mkdir(parents=True, exist_ok=True)
    savefig_atomic(fig, p, dpi=110)
    plt.close(fig)
    return p


__all__ = [
    "ControlError",
    "ControllerSetup",
    "GridRow",
    "analyze_grid",
    "controller_experiment",
    "k_continuation",
    "most_stable",
    "parse_heights",
    "plot_controller",
    "plot_maps",
    "setup_gait",
    "stability_boundary",
    "summary",
    "walk_policy",
    "write_tables",
]
