"""``toe-walker analyze``: gait maps over slope and fixed heights, and the LQR experiment.

Examples::

    toe-walker analyze --model planar --slopes 0.002:0.02:37 --toe-heights none,0.04,0.03
    toe-walker analyze --model 3d                 # the paper's walker, k = 0.5 m
    toe-walker analyze --model 3d --k 0.3333333333 --slopes 0.0262,0.0785 \\
        --toe-heights none,0.00894,0.02 --arch-heights none,0.001
    toe-walker analyze --model none --lqr         # only the controller experiment

Writes ``<out>/gaits_<model>.csv`` / ``.json`` and ``<out>/analysis_<model>_*.png`` (3D:
``<model>`` is ``3d_k<k>``); with
``--lqr`` also ``<out>/lqr.json`` and ``<out>/analysis_lqr.png``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np


def _slopes(text: str) -> list[float]:
    """'a:b:n' (n evenly spaced slopes from a to b) or 'a,b,c' [rad]."""
    try:
        if ":" in text:
            a, b, n = text.split(":")
            n = int(n)
            if n < 1:
                raise ValueError
            vals = list(np.linspace(float(a), float(b), n))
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
        raise argparse.ArgumentTypeError(f"sizes must be a comma list of numbers, got {text!r}")
    if not vals or vals != sorted(vals) or any(not (math.isfinite(v) and v > 0) for v in vals):
        raise argparse.ArgumentTypeError(f"sizes must be positive and increasing, got {text!r}")
    return vals


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze", help="gait maps over slope and fixed toe/arch heights; LQR experiment",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", choices=("planar", "3d", "both", "none"), default="planar",
                   help="which grid to run (default planar; 'none' with --lqr only)")
    p.add_argument("--slopes", type=_slopes, default=None,
                   help="slopes [rad]: START:STOP:N or a comma list (default planar "
                        "0.002:0.02:37, 3d 0.5-6 deg at 9 slopes)")
    p.add_argument("--toe-heights", type=_heights, default=None, metavar="LIST",
                   help="toe heights [m] or 'none', comma separated (default planar "
                        "none,0.1,0.05,0.04,0.035,0.03; 3d none and 3-40 mm)")
    p.add_argument("--arch-heights", type=_heights, default=None, metavar="LIST",
                   help="arch heights [m] or 'none' (3d only; default none,0.0005,0.001,"
                        "0.002,0.005)")
    p.add_argument("--k", type=float, default=0.5,
                   help="hip half-width of the 3D model [m] (default the paper's 0.5)")
    p.add_argument("--starts", type=int, default=64, metavar="N",
                   help="multi-start Newton guesses per grid point (default 64)")
    p.add_argument("--basin-sizes", type=_sizes, default=None, metavar="LIST",
                   help="perturbation sizes of the basin estimate (rad, rad per sqrt(l/g))")
    p.add_argument("--basin-trials", type=int, default=4,
                   help="seeded trials per size (0 skips the basin estimate)")
    p.add_argument("--basin-steps", type=int, default=50,
                   help="steps a trial must walk to count as inside the basin")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbations")
    p.add_argument("--lqr", action="store_true",
                   help="also run the LQR controller experiment (lqr.json, analysis_lqr.png)")
    p.add_argument("--lqr-trials", type=int, default=5, help="trials per size for --lqr")
    p.add_argument("--out", type=Path, default=Path("runs/analysis"),
                   help="output directory (default runs/analysis)")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


DEFAULTS = {
    "planar": {"slopes": list(np.linspace(0.002, 0.02, 37)),
               "toes": [None, 0.1, 0.05, 0.04, 0.035, 0.03], "arches": [None]},
    # slopes 0.5-6 deg (the registered 1.25-1.75 deg inside), toes up to 40 mm (the
    # paper's 8.94 mm among them), arches that touch at the small rolls of these gaits
    "3d": {"slopes": list(np.radians([0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 3.0, 4.5, 6.0])),
           "toes": [None, 0.003, 0.006, 0.00894, 0.012, 0.016, 0.02, 0.025, 0.03, 0.04],
           "arches": [None, 0.0005, 0.001, 0.002, 0.005]},
}


def run(args) -> int:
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
    from toe_env.analytic.params import ParameterError

    if args.starts < 0:
        print(f"error: --starts must be >= 0, got {args.starts}", file=sys.stderr)
        return 2
    if args.basin_trials < 0 or args.basin_steps < 1:
        print("error: --basin-trials must be >= 0 and --basin-steps >= 1", file=sys.stderr)
        return 2
    if not (math.isfinite(args.k) and 0.0 <= args.k <= 5.0):
        print(f"error: --k {args.k} m must lie in [0, 5]", file=sys.stderr)
        return 2
    if args.model == "none" and not args.lqr:
        print("error: --model none does nothing without --lqr", file=sys.stderr)
        return 2
    models = {"both": ["planar", "3d"], "none": []}.get(args.model, [args.model])
    out: Path = args.out
    sizes = args.basin_sizes or list(DEFAULT_BASIN_SIZES)
    for model in models:
        d = DEFAULTS[model]
        try:
            rows = analyze_grid(model, args.slopes or d["slopes"], args.toe_heights or d["toes"],
                                args.arch_heights or d["arches"], k=args.k,
                                basin_sizes=sizes, basin_trials=args.basin_trials,
                                basin_steps=args.basin_steps, seed=args.seed,
                                progress=not args.no_progress, n_starts=args.starts)
        except (ValueError, ParameterError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        # 3D file names carry k, so the maps of two walkers sit side by side
        tag = model if model == "planar" else f"3d_k{args.k:g}"
        csv_p, json_p = write_tables(rows, out, f"gaits_{tag}", extra={"settings": {
            "model": model, "k": 0.0 if model == "planar" else args.k,
            "n_starts": args.starts, "guess_ranges": GUESS_RANGES,
            "basin_sizes": sizes, "basin_trials": args.basin_trials,
            "basin_steps": args.basin_steps, "seed": args.seed}})
        print(f"{model}: {sum(r.found for r in rows)}/{len(rows)} gaits found; "
              f"wrote {csv_p} and {json_p}")
        for b in summary(rows)["stability_boundary"]:
            lab = f"toe {b['toe']}" + ("" if model == "planar" else f", arch {b['arch']}")
            s = b["slope"]
            print(f"  {lab}: multiplier crosses 1 at slope "
                  f"{'(none in the grid)' if s is None else f'{s:.5f} rad'}")
        if not args.no_plots:
            for p in plot_maps(rows, out, f"analysis_{tag}"):
                print(f"  wrote {p}")
    if args.lqr:
        setup = ControllerSetup(n_trials=args.lqr_trials, seed=args.seed)
        try:
            res = controller_experiment(setup, progress=not args.no_progress)
        except Exception as exc:  # a clear message rather than a traceback
            print(f"error: LQR experiment failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
        out.mkdir(parents=True, exist_ok=True)
        (out / "lqr.json").write_text(json.dumps(res, indent=1) + "\n")
        c = res["controller"]
        print(f"lqr: gait max multiplier {res['gait']['max_multiplier']:.3f}, closed loop "
              f"{c['closed_loop_max']:.3f}, transient growth {c['transient_growth_30']:.3g}; "
              f"tolerated perturbation {res['lqr']['tolerated']:.3g} (fixed nominal "
              f"{res['fixed_nominal']['tolerated']:.3g}; best fixed heights on the grid "
              f"walk {res['fixed_grid_best']['steps_max']} steps)")
        d = res["decision_delay"]
        print("decision delay (a push at every heel strike): pushes "
              + ", ".join(f"{p:.0e}" for p in d["lqr_strike"]["pushes"]))
        for key in ("lqr_strike", "lqr_mid_stance", "fixed"):
            print(f"  {key:<15} mean steps " + ", ".join(f"{m:5.1f}" for m in d[key]["mean_steps"])
                  + f"; tolerated {d[key]['tolerated']:.3g}")
        if not args.no_plots:
            print(f"  wrote {plot_controller(res, out, 'analysis_lqr')}")
    return 0
