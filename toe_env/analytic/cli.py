"""``toe-walker simulate`` and ``toe-walker gait`` (analytic model; ``--model bullet`` hands
``simulate`` to :mod:`toe_env.bullet.cli`)."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from toe_env import jsonio
from toe_env.cli_types import (
    finite_float,
    format_height,
    int_in,
    matplotlib_formats,
    output_file,
    params_field,
)
from toe_env.fileio import write_failure

from .params import (
    PAPER_INITIAL_STATE,
    PAPER_SLOPE,
    PAPER_TOE_HEIGHT,
    STATE_NAMES,
    AnalyticWalkerParams,
    FootHeights,
    ParameterError,
)

RETRACTED = "none"

#: ``simulate --dynamics``: the project's derivation (AnalyticWalker) or the paper's
#: printed equations (paper_equations.PaperWalker, imported on use).
DYNAMICS = ("derived", "paper")


def _height(text: str) -> float | str:
    """A height in metres, or the string 'none' for retracted. An omitted flag stays None,
    which means "the model's default" (the paper's toe here; the tuned pins in PyBullet).
    The height's valid range depends on the walker (the toe's on l_fx), so the model checks
    it before the walk starts."""
    if text.strip().lower() in ("none", "off", "retracted"):
        return RETRACTED
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"height must be metres or 'none', got {text!r}") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(
            f"height must be a finite, non-negative number of metres, got {text!r}")
    return value


_PARAM_FIELDS = sorted(f for f in AnalyticWalkerParams.__dataclass_fields__ if f != "planar")


def _param(text: str) -> tuple[str, float]:
    """NAME=VALUE for one AnalyticWalkerParams field, its value checked by the dataclass."""
    name, sep, value = text.partition("=")
    if not sep or name not in _PARAM_FIELDS:
        raise argparse.ArgumentTypeError(
            f"--param takes NAME=VALUE with NAME one of {_PARAM_FIELDS}, got {text!r}")
    try:
        return name, params_field(AnalyticWalkerParams, name)(value)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{name}: {exc}") from None


def _add_common(p: argparse.ArgumentParser, simulate: bool) -> None:
    """The flags ``simulate`` and ``gait`` share; ``simulate`` also runs the PyBullet walker,
    ``gait`` only the analytic one."""
    slope = p.add_mutually_exclusive_group(required=not simulate)
    if simulate:
        deg_help = (f"slope angle [deg] (default: analytic {math.degrees(PAPER_SLOPE):g} deg, "
                    "the paper's Fig. 8-9; bullet 5.5 deg, the tuned treadmill); the model "
                    "checks its range (analytic |slope| < 0.5 rad, bullet [-5, 15] deg)")
        rad_help = "slope angle [rad], analytic only (default: 1.5 deg = 0.02618 rad)"
        toe_help = (f"toe height [m] on both feet, or 'none' (default: analytic the paper's "
                    f"{PAPER_TOE_HEIGHT * 1000:.4f} mm, i.e. l_sx = 1.011 m; bullet the tuned "
                    "pin); valid [0, 0.999 l_fx] analytic, the pin's travel in bullet")
        arch_help = ("lateral-arch pin height [m] on both feet, or 'none' (default: analytic "
                     "none; bullet the tuned pin); ignored with --planar")
    else:
        deg_help = "slope angle [deg], |slope| < 0.5 rad (no default: this or --slope-rad is required)"
        rad_help = "slope angle [rad], |slope| < 0.5 rad (no default: this or --slope-deg is required)"
        toe_help = ("toe height [m] on both feet, or 'none' (default: none); "
                    "valid [0, 0.999 l_fx]")
        arch_help = ("lateral-arch pin height [m] on both feet, or 'none' (default: none); "
                     "ignored with --planar. Analytic walker only: gait has no PyBullet "
                     "counterpart")
    slope.add_argument("--slope-deg", type=finite_float, default=None, metavar="DEG", help=deg_help)
    slope.add_argument("--slope-rad", type=finite_float, default=None, metavar="RAD", help=rad_help)
    p.add_argument("--toe-height", type=_height, default=None, metavar="M|none", help=toe_help)
    p.add_argument("--arch-height", type=_height, default=None, metavar="M|none", help=arch_help)
    p.set_defaults(toe_default=PAPER_TOE_HEIGHT if simulate else None)
    p.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="override an AnalyticWalkerParams field, its value in SI units [m, kg, s, rad], "
                        "e.g. --param k=0.3; repeatable; analytic only (default: the paper's "
                        "parameters, docs/model.md)")
    p.add_argument("--planar", action="store_true",
                   help="sagittal limit: k = 0 m, no roll (Garcia et al. 1998); analytic only "
                        "(default: off, the 3D walker)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON document instead of text (default: text)")


def _params(args) -> AnalyticWalkerParams:
    changes = dict(args.param)
    if args.planar:
        return AnalyticWalkerParams.planar_garcia(**changes)
    return AnalyticWalkerParams(**changes)


def _slope(args, default_rad: float) -> float:
    if args.slope_rad is not None:
        return args.slope_rad
    if args.slope_deg is not None:
        return math.radians(args.slope_deg)
    return default_rad


def register(sub) -> None:
    sim = sub.add_parser(
        "simulate", help="simulate a passive walk and print its events",
        description="Simulate a passive walk with fixed toe and arch heights and print its "
                    "events (toe and arch contacts, heel strikes, the fall). Default: the "
                    "paper's Fig. 8-9 experiment on the analytic walker (its initial state, "
                    "1.5 deg slope, its toe, two steps); --model bullet walks the PyBullet "
                    "treadmill walker instead.")
    sim.add_argument("--model", choices=("analytic", "bullet"), default="analytic",
                     help="analytic point-mass walker or the PyBullet treadmill walker "
                          "(default: %(default)s)")
    sim.add_argument("--dynamics", choices=DYNAMICS, default="derived",
                     help="analytic physics: 'derived' the project's derivation; 'paper' the "
                          "paper's Appendix and transition rules as printed (docs/model.md "
                          "compares them; no lateral arch) (default: %(default)s)")
    _add_common(sim, simulate=True)
    sim.add_argument("--steps", type=int_in(0), default=None, metavar="N",
                     help="walking steps to simulate, at most; the walk ends earlier at a fall; "
                          "0 simulates none (integer >= 0; default: 2 on the analytic walker, "
                          "the paper's figures; 20 with --model bullet)")
    sim.add_argument("--state", type=finite_float, nargs=6, default=None, metavar=STATE_NAMES,
                     help="initial post-strike state [rad, rad, rad, rad/s, rad/s, rad/s]; "
                          "analytic only (default: the paper's, docs/model.md)")
    sim.add_argument("--plot", type=output_file(matplotlib_formats), metavar="FILE.png",
                     default=None,
                     help="also draw Fig. 9-style traces and a Fig. 8-style 3D stick diagram "
                          "into FILE (.png, .pdf, .svg, ...); analytic only (default: no plot)")
    sim.add_argument("--seed", type=int_in(0), default=0,
                     help="random seed (integer >= 0, default: %(default)s): with --model bullet "
                          "--launches N it draws the N noisy hand launches; a single walk of "
                          "either model is deterministic and draws no random numbers")
    try:
        from toe_env.bullet.cli import add_bullet_arguments
    except ImportError:
        pass
    else:
        add_bullet_arguments(sim)
    sim.set_defaults(func=cmd_simulate)

    gait = sub.add_parser(
        "gait", help="find the periodic gaits and their Floquet multipliers",
        description="Multi-start Newton on the step-to-step map of the analytic walker: every "
                    "distinct period-one gait reached from a seeded Sobol sample of starts "
                    "(docs/analysis.md has the ranges), least unstable first, each with its "
                    "Floquet multipliers (stable when all lie inside the unit circle). Rates "
                    "are in rad/s; 'state_scaled' gives them in Garcia's unit sqrt(l/g). Exit "
                    "code 1 when no gait is found.")
    _add_common(gait, simulate=False)
    gait.add_argument("--guess", type=finite_float, nargs=6, default=None, metavar=STATE_NAMES,
                      help="start Newton here [rad, rad/s] (then only here, unless --starts "
                           "is given) (default: no extra start)")
    gait.add_argument("--starts", type=int_in(0), default=None, metavar="N",
                      help="Newton starts of the multi-start sample (integer >= 0; default: 64, "
                           "or 0 with --guess)")
    gait.add_argument("--seed", type=int_in(0), default=0,
                      help="seed of the multi-start sample (integer >= 0, default: %(default)s)")
    gait.set_defaults(func=cmd_gait)


def _heights(args) -> FootHeights:
    """Analytic heights from the flags: omitted -> default, 'none' -> retracted."""
    def pick(value, default):
        if value is None:
            return default
        return None if value == RETRACTED else value
    return FootHeights(toe=pick(args.toe_height, args.toe_default),
                       arch=pick(args.arch_height, None))


def _setup(args):
    """(params, walker, heights) from the shared flags; raises on bad values."""
    from .simulator import AnalyticWalker
    params = _params(args)
    return params, AnalyticWalker(params, _slope(args, PAPER_SLOPE)), _heights(args)


def cmd_simulate(args) -> int:
    if args.model == "bullet":
        if args.dynamics != "derived":
            print("error: --dynamics applies to the analytic model only", file=sys.stderr)
            return 2
        from toe_env.bullet.cli import run_simulate
        return run_simulate(args)
    try:
        from toe_env.bullet.cli import bullet_flags_given
    except ImportError:
        given = []
    else:
        given = bullet_flags_given(args)
    if given:
        print(f"error: {', '.join(given)} applies to --model bullet only", file=sys.stderr)
        return 2
    try:
        params, walker, heights = _setup(args)
        if args.dynamics == "paper":
            from .paper_equations import PaperWalker
            walker = PaperWalker(params, walker.slope)
        state = np.array(args.state if args.state is not None else PAPER_INITIAL_STATE)
        if params.planar:
            state[2] = state[5] = 0.0
        steps = 2 if args.steps is None else args.steps  # (the paper's two steps)
        walk = walker.walk(state, heights, steps, record=args.plot is not None)
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t0 = 0.0
    rows = []
    for i, step in enumerate(walk.steps):
        for ev in step.events:
            rows.append({"step": i, "kind": ev.kind, "time": t0 + ev.time,
                         "state": ev.state.tolist(), "state_after": ev.state_after.tolist()})
        t0 += step.duration
    summary = {"model": "analytic", "dynamics": args.dynamics, "slope_rad": walker.slope,
               "heights": {"toe": heights.toe, "arch": heights.arch},
               "initial_state": state.tolist(), "steps_completed": walk.n_steps,
               "fell": walk.fell, "fall_reason": walk.fall_reason,
               "energy_lost_J": [s.energy_lost for s in walk.steps],
               "step_length_m": [s.step_length for s in walk.steps if not s.fell],
               "events": rows}
    if args.json:
        print(jsonio.dumps(summary, indent=2))
    else:
        print(f"{args.dynamics} dynamics, slope {math.degrees(walker.slope):.3f} deg, "
              f"toe {format_height(heights.toe)}, arch {format_height(heights.arch)}")
        print(f"{'step':>4} {'event':<14} {'t [s]':>9}  " + " ".join(f"{n:>10}" for n in STATE_NAMES))
        for r in rows:
            print(f"{r['step']:>4} {r['kind']:<14} {r['time']:9.5f}  "
                  + " ".join(f"{v:10.5f}" for v in r["state"]))
        end = f"fell ({walk.fall_reason})" if walk.fell else "still walking"
        print(f"{walk.n_steps} step(s) completed; {end}")
    if args.plot:
        from .plotting import plot_walk
        try:
            plot_walk(walker, walk, args.plot)
        except OSError as exc:  # (the folder check passed: /proc for root, a full disk)
            print(f"error: --plot {args.plot}: could not write it ({write_failure(exc)})",
                  file=sys.stderr)
            return 2
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def cmd_gait(args) -> int:
    from .gait import search_gaits
    n_starts = args.starts if args.starts is not None else (0 if args.guess else 64)
    if n_starts == 0 and args.guess is None:
        print("error: --starts 0 needs a --guess (no Newton start at all)", file=sys.stderr)
        return 2
    try:
        params, walker, heights = _setup(args)
        guesses = [] if args.guess is None else [np.asarray(args.guess, dtype=float)]
        search = search_gaits(walker, heights, n_starts=n_starts, seed=args.seed,
                              guesses=guesses)
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    where = {"slope_rad": walker.slope, "planar": bool(params.planar), "k": params.k,
             "heights": {"toe": heights.toe, "arch": heights.arch}}
    if not search.found:
        reason = (f"Newton converged from none of {search.n_starts} starts "
                  f"(seed {search.seed})")
        if args.json:
            print(jsonio.dumps({"found": False, "reason": reason, **where,
                                "search": search.as_dict()}, indent=2))
        else:
            print(f"no periodic gait found: {reason}")
        return 1
    gaits = [g.as_dict(params) for g in search.gaits]
    if args.json:
        # the least unstable gait's fields at the top level, every gait under "gaits"
        print(jsonio.dumps({"found": True, **where, **gaits[0], "n_gaits": len(gaits),
                            "gaits": gaits, "search": search.as_dict()}, indent=2))
        return 0
    print(f"{len(gaits)} periodic gait(s) at slope {walker.slope:.6g} rad "
          f"({'planar' if params.planar else f'3D, k = {params.k:g} m'}), "
          f"toe {format_height(heights.toe)}, arch {format_height(heights.arch)}; "
          f"Newton converged from {search.n_starts} starts {search.n_converged} times "
          f"(seed {search.seed}); least unstable first")
    for i, gait in enumerate(search.gaits, 1):
        print(f"gait {i}: pivots {' -> '.join(gait.pivots)}")
        for n, v, s in zip(STATE_NAMES, gait.state, gait.scaled_state(params), strict=True):
            print(f"  {n:<10} {v: .6f}   (scaled by sqrt(l/g): {s: .6f})")
        print(f"  period {gait.period:.5f} s, step length {gait.step_length:.5f} m, "
              f"speed {gait.speed:.5f} m/s, energy lost {gait.energy_lost:.6g} J")
        print("  multipliers: " + ", ".join(f"{m.real:.5f}{m.imag:+.5f}j" for m in gait.multipliers))
        print(f"  largest |multiplier| {gait.max_multiplier:.5f}: "
              f"{'stable' if gait.stable else 'unstable'}")
    return 0
