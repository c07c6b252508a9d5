"""``toe-walker analyze``: gait maps over slope and fixed heights, and the LQR experiment.

Examples::

    toe-walker analyze --walker planar --slopes 0.002:0.02:37 --toe-heights none,0.04,0.03
    toe-walker analyze --walker 3d                # the paper's walker, k = 0.5 m
    toe-walker analyze --walker 3d --k 0.3333333333 --slopes 0.0262,0.0785 \\
        --toe-heights none,0.00894,0.02 --arch-heights none,0.001
    toe-walker analyze --walker none --lqr        # only the controller experiment

Writes ``<out>/gaits_<walker>.csv`` / ``.json`` and ``<out>/analysis_<walker>_*.png`` (3D:
``<walker>`` is ``3d_k<k>``); with ``--lqr`` also ``<out>/lqr.json`` and
``<out>/analysis_lqr.png``. The JSON files are standard JSON (a quantity that does not
exist, such as the multiplier where no gait was found, is ``null``); ``--json`` prints one
JSON document that lists them with their summaries.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from toe_env import jsonio
from toe_env.analytic.params import AnalyticWalkerParams
from toe_env.cli_types import RenamedFlag, format_height, int_in, output_dir, params_field
from toe_env.executor import ExecutorError, add_executor_flags, make_executor
from toe_env.fileio import write_failure, write_text_atomic


def _slopes(text: str) -> list[float]:
    """'a:b:n' (n evenly spaced slopes from a to b) or 'a,b,c' [rad]."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            count = int(n)
            if count < 1:
                raise ValueError
            vals = [float(v) for v in np.linspace(float(a), float(b), count)]
        else:
            vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"slopes must be START:STOP:N or a comma list of radians, got {text!r}") from None
    if not vals or any(not (math.isfinite(v) and 0 < v < 0.5) for v in vals):
        raise argparse.ArgumentTypeError(f"slopes must lie in (0, 0.5) rad, got {text!r}")
    return vals


def _heights(text: str):
    from toe_env.analytic.analysis import parse_heights

    try:
        return parse_heights(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _sizes(text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"sizes must be a comma list of numbers, got {text!r}") from None
    if not vals or vals != sorted(vals) or any(not (math.isfinite(v) and v > 0) for v in vals):
        raise argparse.ArgumentTypeError(f"sizes must be positive and increasing, got {text!r}")
    return vals


DEFAULTS: dict[str, dict[str, Any]] = {
    "planar": {"slopes": [float(v) for v in np.linspace(0.002, 0.02, 37)],
               "toes": [None, 0.1, 0.05, 0.04, 0.035, 0.03], "arches": [None]},
    # slopes 0.5-6 deg (the registered 1.25-1.75 deg inside), toes up to 40 mm (the
    # paper's 8.94 mm among them), arches that touch at the small rolls of these gaits
    "3d": {"slopes": [float(v) for v in np.radians([0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0, 4.5, 6.0])],
           "toes": [None, 0.003, 0.006, 0.00894, 0.012, 0.016, 0.02, 0.025, 0.03, 0.04],
           "arches": [None, 0.0005, 0.001, 0.002, 0.005]},
}
"""The grids of each walker: slopes [rad], heights [m] (None: retracted)."""

#: ``--walker``: a walker of :data:`DEFAULTS`, both, or none (the LQR experiment only).
WALKERS = (*DEFAULTS, "both", "none")


def _listed(heights) -> str:
    return ",".join("none" if h is None else f"{h:g}" for h in heights)


def _default_slopes(model: str) -> list[float]:
    return list(DEFAULTS[model]["slopes"])


def register(subparsers) -> None:
    from toe_env.analytic.analysis import DEFAULT_BASIN_SIZES

    p = subparsers.add_parser(
        "analyze", help="gait maps over slope and fixed toe/arch heights; LQR experiment",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--walker", choices=WALKERS, default="planar",
                   help="which walker's grid to run: the planar (k = 0) or 3D walker, both, "
                        "or none (with --lqr only) (default: %(default)s)")
    # (--model was this flag's name; it names the simulator on simulate, so it is refused)
    p.add_argument("--model", action=RenamedFlag,
                   now=f"--walker ({', '.join(WALKERS)}); --model is simulate's simulator")
    p.add_argument("--slopes", type=_slopes, default=None, metavar="RAD",
                   help="slopes [rad] in (0, 0.5): START:STOP:N or a comma list (default: "
                        "planar 0.002:0.02:37; 3d 0.5, 1, 1.25, 1.5, 1.75, 2, 3, 4.5 and 6 deg)")
    p.add_argument("--toe-heights", type=_heights, default=None, metavar="LIST",
                   help="toe heights [m] or 'none', comma separated (default: "
                        + "; ".join(f"{m} {_listed(d['toes'])}" for m, d in DEFAULTS.items())
                        + ")")
    p.add_argument("--arch-heights", type=_heights, default=None, metavar="LIST",
                   help="arch heights [m] or 'none', comma separated; 3d only (default: "
                        + _listed(DEFAULTS["3d"]["arches"]) + ")")
    p.add_argument("--k", type=params_field(AnalyticWalkerParams, "k"), default=0.5, metavar="M",
                   help="hip half-width of the 3D model [m], valid [0, 5] (default: %(default)s, "
                        "the paper's)")
    p.add_argument("--starts", type=int_in(0), default=64, metavar="N",
                   help="multi-start Newton guesses per grid point (integer >= 0, default: "
                        "%(default)s)")
    p.add_argument("--basin-sizes", type=_sizes, default=None, metavar="LIST",
                   help="perturbation sizes of the basin estimate, positive and increasing "
                        "[rad, and rad per sqrt(l/g) for rates] (default: "
                        + ",".join(f"{v:g}" for v in DEFAULT_BASIN_SIZES) + ")")
    p.add_argument("--basin-trials", type=int_in(0), default=4, metavar="N",
                   help="seeded trials per size; 0 skips the basin estimate (integer >= 0, "
                        "default: %(default)s)")
    p.add_argument("--basin-steps", type=int_in(1), default=50, metavar="N",
                   help="steps a trial must walk to count as inside the basin (integer >= 1, "
                        "default: %(default)s)")
    p.add_argument("--seed", type=int_in(0), default=0,
                   help="seed of the perturbations (integer >= 0, default: %(default)s)")
    p.add_argument("--lqr", action="store_true",
                   help="also run the LQR controller experiment, writing lqr.json and "
                        "analysis_lqr.png (default: off)")
    p.add_argument("--lqr-trials", type=int_in(1), default=5, metavar="N",
                   help="trials per perturbation size for --lqr (integer >= 1, "
                        "default: %(default)s)")
    p.add_argument("--out", type=output_dir, default=Path("runs/analysis"), metavar="DIR",
                   help="output directory, created if missing (default: %(default)s)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON document (files written, summaries) instead of text "
                        "(default: text)")
    p.add_argument("--no-plots", action="store_true", help="tables only (default: plots too)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars on stderr (default: progress bars)")
    add_executor_flags(p, "the grid's independent jobs (multi-start searches, basin "
                          "estimates)")
    p.set_defaults(func=run)


def run(args) -> int:
    try:  # a bad --workers or --ray, or Ray missing: before any work
        executor = make_executor(args.ray, args.workers)
    except (ExecutorError, ImportError, ValueError, ConnectionError) as exc:
        where = "" if args.ray is None else f"--ray {args.ray}: "
        print(f"error: {where}{exc}", file=sys.stderr)
        return 2
    with executor:
        return _run(args, executor)


def _run(args, executor) -> int:
    """:func:`run` with the executor of the grids' independent jobs."""
    from toe_env.analytic.analysis import (
        DEFAULT_BASIN_SIZES,
        ControllerSetup,
        analyze_grid,
        controller_experiment,
        plot_controller,
        plot_maps,
        summary,
        write_tables,
    )
    from toe_env.analytic.gait import GUESS_RANGES
    from toe_env.errors import ParameterError

    if args.walker == "none" and not args.lqr:
        print("error: --walker none does nothing without --lqr", file=sys.stderr)
        return 2
    models = {"both": ["planar", "3d"], "none": []}.get(args.walker, [args.walker])
    out: Path = args.out
    sizes = args.basin_sizes or list(DEFAULT_BASIN_SIZES)
    doc: dict = {"out": str(out), "grids": {}, "lqr": None}  # the --json report

    def say(*lines: str) -> None:  # the text report, as the work goes, unless --json
        if lines and not args.json:
            print(*lines, sep="\n", flush=True)

    for model in models:
        d = DEFAULTS[model]
        try:
            rows = analyze_grid(model, args.slopes or _default_slopes(model),
                                args.toe_heights or d["toes"],
                                args.arch_heights or d["arches"], k=args.k,
                                basin_sizes=sizes, basin_trials=args.basin_trials,
                                basin_steps=args.basin_steps, seed=args.seed,
                                progress=not args.no_progress, n_starts=args.starts,
                                executor=executor)
        except (ValueError, ParameterError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        # 3D file names carry k, so the maps of two walkers sit side by side
        tag = model if model == "planar" else f"3d_k{args.k:g}"
        try:
            csv_p, json_p = write_tables(rows, out, f"gaits_{tag}", extra={"settings": {
                "model": model, "k": 0.0 if model == "planar" else args.k,
                "n_starts": args.starts, "guess_ranges": GUESS_RANGES,
                "basin_sizes": sizes, "basin_trials": args.basin_trials,
                "basin_steps": args.basin_steps, "seed": args.seed}})
        except OSError as exc:
            return _write_error(out, exc)
        grid_summary = summary(rows)
        say(f"{model}: {sum(r.found for r in rows)}/{len(rows)} gaits found; "
            f"wrote {csv_p} and {json_p}")
        for b in grid_summary["stability_boundary"]:
            lab = f"toe {format_height(b['toe'])}" + (
                "" if model == "planar" else f", arch {format_height(b['arch'])}")
            sl = b["slope"]
            say(f"  {lab}: multiplier crosses 1 at slope "
                f"{'(none in the grid)' if sl is None else f'{sl:.5f} rad'}")
        try:
            plots = [] if args.no_plots else [str(p) for p in
                                              plot_maps(rows, out, f"analysis_{tag}")]
        except OSError as exc:
            return _write_error(out, exc)
        say(*(f"  wrote {p}" for p in plots))
        doc["grids"][tag] = {"csv": str(csv_p), "json": str(json_p), "plots": plots,
                               "summary": grid_summary}
    if args.lqr:
        setup = ControllerSetup(n_trials=args.lqr_trials, seed=args.seed)
        try:
            res = controller_experiment(setup, progress=not args.no_progress)
        except Exception as exc:  # a clear message rather than a traceback
            print(f"error: LQR experiment failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
        try:
            out.mkdir(parents=True, exist_ok=True)
            write_text_atomic(out / "lqr.json", jsonio.dumps(res, indent=1) + "\n")
            say(*_lqr_lines(res))
            plots = [] if args.no_plots else [str(plot_controller(res, out, "analysis_lqr"))]
        except OSError as exc:
            return _write_error(out, exc)
        say(*(f"  wrote {p}" for p in plots))
        doc["lqr"] = {"json": str(out / "lqr.json"), "plots": plots, "result": res}
    if args.json:
        print(jsonio.dumps(doc, indent=1))
    return 0


def _write_error(out: Path, exc: OSError) -> int:
    """Print the one-line error of an output of ``--out`` that could not be written
    (``exc``, naming the file: :func:`toe_env.fileio.atomic_write`); returns the exit code,
    2."""
    print(f"error: --out {out}: could not write {exc.filename or out} ({write_failure(exc)})",
          file=sys.stderr)
    return 2


def _lqr_lines(res: dict) -> list[str]:
    """The text report of the controller experiment."""
    c = res["controller"]
    lines = [f"lqr: gait max multiplier {res['gait']['max_multiplier']:.3f}, closed loop "
             f"{c['closed_loop_max']:.3f}, transient growth {c['transient_growth_30']:.3g}; "
             f"tolerated perturbation {res['lqr']['tolerated']:.3g} (fixed nominal "
             f"{res['fixed_nominal']['tolerated']:.3g}; best fixed heights on the grid "
             f"walk {res['fixed_grid_best']['steps_max']} steps)"]
    d = res["decision_delay"]
    lines.append("decision delay (a push at every heel strike): pushes "
                 + ", ".join(f"{p:.0e}" for p in d["lqr_strike"]["pushes"]))
    for key in ("lqr_strike", "lqr_mid_stance", "fixed"):
        lines.append(f"  {key:<15} mean steps " + ", ".join(f"{m:5.1f}" for m in d[key]["mean_steps"])
                     + f"; tolerated {d[key]['tolerated']:.3g}")
    return lines
