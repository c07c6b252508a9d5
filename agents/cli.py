"""``toe-walker train | tune-heights | evaluate | compare`` (registered by toe_env.cli).

Every subcommand takes the shared flags of :func:`common_flags` (``--env``,
``--runs-root``, ``--no-progress``). Names are checked by argparse ``choices=``, numbers
by the ``type=`` helpers of :mod:`agents.argtypes`, so bad input ends in argparse's
one-line usage error (exit 2) before anything runs. The agents' own modules are imported
inside the functions here, lazily, for start-up time (each such import says so): no cycle
hides behind them (tests/test_import_graph.py). Everything a subcommand writes goes
under ``--runs-root`` (default ``runs/``, ignored by git) unless ``--out`` says otherwise.
Every subcommand takes ``--json``: one JSON document on stdout, everything else on stderr.
:data:`TOOLS` names the agents tools that run as ``python -m`` instead (``toe-walker
--help`` lists them).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from toe_env.executor import add_executor_flags

from .argtypes import comma_list, int_in, positive_int, training_seed

#: The agents layer's tools that are not ``toe-walker`` subcommands: module -> one line of
#: what it does. Each runs as ``python -m MODULE`` (``--help`` gives its flags); ``toe-walker
#: --help`` lists them (:func:`toe_env.cli.build_parser` reads this table).
TOOLS: dict[str, str] = {
    "agents.headroom": "held-out falls by steps since the last push",
    "agents.bullet_video": "a GIF of one policy's walk on the treadmill",
    "agents.sensing_experiment": "PPO with and without the slope observed, slope course",
    "agents.hyperparams.zoo_search": "rl-zoo3's train with PPO samplers fitted to the walkers",
    "agents.sim_planner": "the simulator as the planner's model: the pins' headroom",
}


def _guard(fn):
    """Run a subcommand; errors found past the parser (a missing file, a run dir that is
    not one, an optional dependency not installed) end in one line on stderr and exit
    code 2. A result that no file could take (an :class:`agents.fileio.OutputPathError`
    with ``unsaved`` text: its file and the copy of it both failed, as on a full disk) is
    printed on stdout, and the line says so."""
    def run(args) -> int:
        # (lazy: start-up time of the CLI, as in each subcommand below)
        from .fileio import OutputPathError
        from .policies.base import PolicyError
        from .rundir import RunDirError

        try:
            return int(fn(args) or 0)
        except (ValueError, KeyError, FileNotFoundError, ImportError, PolicyError,
                RunDirError) as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            if isinstance(exc, OutputPathError) and exc.unsaved is not None:
                sys.stdout.write(exc.unsaved)
                sys.stdout.flush()
                msg = f"{msg}; what was computed is printed on stdout instead"
            print(f"toe-walker {args.command}: error: {msg}", file=sys.stderr)
            return 2
    return run


@contextlib.contextmanager
def _stdout_for_json(json_out: bool):
    """With ``--json`` everything but the JSON document goes to stderr."""
    if not json_out:
        yield
        return
    with contextlib.redirect_stdout(sys.stderr):
        yield


def _train(args) -> int:
    # (lazy: start-up time; each subcommand imports only what it runs)
    from .curriculum import DisturbanceCurriculum
    from .fileio import to_json
    from .rundir import training_seconds
    from .train import parse_env_kwargs, resume, train

    with _stdout_for_json(args.json):
        if args.resume:
            res = resume(args.resume, progress=not args.no_progress,
                         n_timesteps=args.n_timesteps, extend=args.extend)
        else:
            res = train(args.env, args.algo, run_dir=args.run_dir, log_dir=args.runs_root,
                        n_timesteps=args.n_timesteps, seed=args.seed, n_envs=args.n_envs,
                        conf_file=args.conf_file, checkpoint_freq=args.checkpoint_freq,
                        progress=not args.no_progress, vec_env=args.vec_env,
                        extra_env_kwargs=parse_env_kwargs(args.env_kwargs),
                        residual=args.residual, residual_scale=args.residual_scale,
                        curriculum=DisturbanceCurriculum() if args.curriculum else None)
    if args.json:
        print(to_json({"run_dir": str(res.run_dir), "num_timesteps": res.num_timesteps,
                       "seconds": res.seconds, "train_seconds": training_seconds(res.run_dir)}))
        return 0
    print(f"run dir {res.run_dir}: {res.num_timesteps} timesteps ({res.seconds:.0f} s)")
    return 0


def _tune(args) -> int:
    # (lazy: start-up time; each subcommand imports only what it runs)
    from toe_env.executor import make_executor

    from .fileio import to_json
    from .hand_tuning import summary_line, tune_heights
    from .policies.fixed import default_hand_tuned_path

    out = Path(args.out) if args.out else default_hand_tuned_path(args.env, args.runs_root)
    with _stdout_for_json(args.json), make_executor(args.ray, args.workers) as executor:
        doc = tune_heights(args.env, n_coarse=args.n_coarse, n_fine=args.n_fine,
                           n_per_bin=args.n_per_bin, progress=not args.no_progress, out=out,
                           out_flag="--out" if args.out else "--runs-root", executor=executor)
    if args.json:
        print(to_json({"out": str(out), **doc}))
        return 0
    print(summary_line(doc))
    print(f"written {out}")
    return 0


def _evaluate(args) -> int:
    # (lazy: start-up time; each subcommand imports only what it runs)
    from .conditions import evaluation_set
    from .evaluate import format_table, policy_env_kwargs, run_policy, write_results
    from .fileio import check_writable_dir, to_json
    from .policies.registry import load_policy

    out = Path(args.out) if args.out else Path(args.runs_root) / "eval" / args.env
    check_writable_dir(out, "--out" if args.out else "--runs-root")  # before the work
    with _stdout_for_json(args.json):
        cset = evaluation_set(args.env, n_per_bin=args.n_per_bin, course=args.course)
        policies = [load_policy(spec, args.env, runs_root=args.runs_root)
                    for spec in args.policy]
        episodes = [e for pol in policies
                    for e in run_policy(args.env, pol, cset, progress=not args.no_progress)]
        # what each policy's env was made with beyond gym.make(id): the id's own task gets
        # none (a baseline on a physically different walker, or a run's trained interface,
        # is named here)
        make_kwargs = {p.name: policy_env_kwargs(p, cset.env_id) for p in policies}
        doc = write_results(out, episodes, cset, [p.as_dict() for p in policies],
                            extra={"make_kwargs": make_kwargs})
    if args.json:
        print(to_json({"out": str(out), **doc, "episodes": [e.record() for e in episodes]}))
        return 0
    print(format_table(doc["summary"], "all"))
    print(f"written {out}/summary.csv, summary.json, episodes.csv")
    return 0


def _compare(args) -> int:
    # (lazy: start-up time; each subcommand imports only what it runs)
    from toe_env.executor import make_executor

    from .compare import compare
    from .fileio import to_json

    with _stdout_for_json(args.json), make_executor(args.ray, args.workers) as executor:
        res = compare(args.env, args.budget, args.algos, out=args.out, seed=args.seed,
                      progress=not args.no_progress, runs_root=args.runs_root,
                      fresh=args.fresh, n_seeds=args.seeds, executor=executor,
                      course=args.course)
    if args.json:
        print(to_json({k: v for k, v in res.items() if k not in ("table", "aggregate_table")}))
        return 0
    print()
    print(f"{args.env}, {args.budget} budget, all slopes (each seed its own row):")
    print(res["table"])
    print("Across training seeds:")
    print(res["aggregate_table"])
    print(res["verdict"])
    print(f"report: {res['out']}/README.md")
    return 0


def common_flags() -> argparse.ArgumentParser:
    """The parent parser of the flags every agents subcommand shares."""
    # (lazy: start-up time; the parser is built only when the CLI runs)
    import toe_env

    from .conditions import DEFAULT_ENV

    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--env", default=DEFAULT_ENV, choices=toe_env.ENV_IDS, metavar="ENV_ID",
                   help=f"env id, one of {', '.join(toe_env.ENV_IDS)} (default %(default)s)")
    p.add_argument("--runs-root", default="runs", metavar="DIR",
                   help="folder for everything the command writes unless --out is given: "
                        "training runs, tuned heights, evaluations, reports "
                        "(default %(default)s, ignored by git)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars (default: progress bars on stderr)")
    return p


def _json_flag(p, what: str = "the summary", instead: str = "the table") -> None:
    """``--json``: one JSON document of ``what`` on stdout instead of ``instead``."""
    p.add_argument("--json", action="store_true",
                   help=f"print one JSON document ({what}; NaN as null) on stdout "
                        f"instead of {instead}; all other output goes to stderr "
                        f"(default: {instead})")


def register(subparsers) -> None:
    # (lazy: start-up time, as in the subcommands above)
    from .compare import BUDGETS
    from .conditions import MAX_PER_BIN
    from .policies.registry import NAMED_POLICIES
    from .rundir import ALGO_NAMES, ALGO_SPECS

    common = [common_flags()]
    per_bin = int_in(1, MAX_PER_BIN)

    p = subparsers.add_parser(
        "train", parents=common, help=f"train an SB3 agent ({'/'.join(ALGO_NAMES)})",
        description="Train a Stable-Baselines3 agent from the shipped rl-zoo3-style YAML "
                    "hyperparameters (agents/hyperparams) into a resumable run directory.")
    algos = "; ".join(f"{s.name}: {s.summary}" for s in ALGO_SPECS.values())
    p.add_argument("--algo", default="ppo", choices=ALGO_NAMES,
                   help=f"learning algorithm, {algos} (default %(default)s)")
    p.add_argument("--n-timesteps", type=positive_int, default=None, metavar="N",
                   help="env steps (= walking steps) to train for (default: the YAML's "
                        "n_timesteps)")
    p.add_argument("--n-envs", type=positive_int, default=None, metavar="N",
                   help="parallel envs (default: the YAML's n_envs)")
    p.add_argument("--seed", type=training_seed, default=0,
                   help="seed of the vector env and the agent, an integer >= 0 outside "
                        "the held-out and tuning seed ranges (default %(default)s)")
    p.add_argument("--run-dir", default=None, metavar="DIR",
                   help="run directory (default RUNS/ALGO/ENV_k with the next free k)")
    p.add_argument("--conf-file", default=None, metavar="YAML",
                   help="hyperparameter YAML (default agents/hyperparams/ALGO.yml)")
    p.add_argument("--checkpoint-freq", type=positive_int, default=None, metavar="N",
                   help="env steps between checkpoints (default n_timesteps / 10)")
    p.add_argument("--vec-env", default="dummy", choices=("dummy", "subproc"),
                   help="vector env: all envs in this process (dummy) or one process "
                        "each (subproc) (default %(default)s)")
    p.add_argument("--env-kwargs", nargs="+", default=None, metavar="KEY=VALUE",
                   help="env arguments on top of the id's own, KEY=VALUE or rl_zoo3's "
                        "KEY:VALUE, values read as YAML, e.g. decision=strike to act at "
                        "the heel strike: another task than the id's (default: none)")
    p.add_argument("--residual", default=None, choices=tuple(NAMED_POLICIES), metavar="BASE",
                   help="learn a correction added to this policy's action (residual "
                        f"policy learning), one of {', '.join(NAMED_POLICIES)} (default: "
                        "none)")
    p.add_argument("--residual-scale", type=float, default=None, metavar="S",
                   help="with --residual: largest correction in action units, in (0, 2] "
                        "(default 0.2)")
    p.add_argument("--curriculum", action="store_true",
                   help="grow the disturbances (init_noise, push_std) from a tenth of the "
                        "held-out sizes to them over the first half of training "
                        "(agents/curriculum.py) (default: the held-out sizes throughout)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="continue a cut-off run from its latest checkpoint (default: "
                        "start a new run)")
    p.add_argument("--extend", action="store_true",
                   help="with --resume and a larger --n-timesteps: train the run on to it "
                        "(default: refuse to change a run's length)")
    _json_flag(p, "the run dir, its timesteps, this run's and the run's whole training "
                  "time [s]", "the line naming them")
    p.set_defaults(func=_guard(_train))

    p = subparsers.add_parser(
        "tune-heights", parents=common, help="hand-tuned baseline: search fixed toe "
                                             "and arch heights",
        description="Search fixed toe and arch heights on the tuning set as a person "
                    "would (a coarse grid, then a finer one around the best), over all "
                    "slopes and per slope bin.")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="JSON file (default RUNS/tune/ENV/heights.json)")
    p.add_argument("--n-coarse", type=positive_int, default=9, metavar="N",
                   help="toe heights on the coarse grid, an integer >= 1 (the arch gets "
                        "N - 3, at least 2) (default %(default)s)")
    p.add_argument("--n-fine", type=positive_int, default=5, metavar="N",
                   help="heights per pin on the fine grid around the best, an integer "
                        ">= 1 (default %(default)s)")
    p.add_argument("--n-per-bin", type=per_bin, default=8, metavar="N",
                   help=f"tuning episodes per slope bin, 1 to {MAX_PER_BIN} "
                        "(default %(default)s)")
    add_executor_flags(p, "the heights tried (one job each)")
    _json_flag(p, "the heights file's content and its path", "its summary line")
    p.set_defaults(func=_guard(_tune))

    names = ", ".join(NAMED_POLICIES)
    p = subparsers.add_parser(
        "evaluate", parents=common, help="evaluate policies on the held-out set",
        description="Run policies on the held-out evaluation set and write per-episode "
                    "and per-slope-bin statistics (mean steps with bootstrap CIs).")
    p.add_argument("--policy", action="append", required=True, metavar="SPEC",
                   help=f"a policy: {names}; a tune-heights JSON file (FILE or "
                        "FILE:per-slope); an SB3 run dir; or pretrained:NAME, a trained "
                        "agent shipped with the package (pretrained:ppo, pretrained:ars, "
                        "pretrained:ppo-residual on some ids: agents/pretrained/README.md); "
                        "repeatable (required)")
    p.add_argument("--n-per-bin", type=per_bin, default=20, metavar="N",
                   help=f"held-out episodes per slope bin, 1 to {MAX_PER_BIN} "
                        "(default %(default)s)")
    p.add_argument("--course", action="store_true",
                   help="the held-out course instead: the same episodes with the slope "
                        "changing along each one (the id's course variant; planar id "
                        "only; default: one slope per episode)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output folder (default RUNS/eval/ENV)")
    _json_flag(p)
    p.set_defaults(func=_guard(_evaluate))

    p = subparsers.add_parser(
        "compare", parents=common, help="tune, train, evaluate every policy, report",
        description="The main job: tune fixed heights, train the agents, evaluate every "
                    "policy on the same held-out episodes, write a report folder, and "
                    "print the table and who won.")
    p.add_argument("--budget", default="quick", choices=tuple(BUDGETS),
                   help="tiny (seconds, for tests), quick (a few minutes) or long "
                        "(default %(default)s)")
    p.add_argument("--algos", type=comma_list(ALGO_NAMES), default="ppo", metavar="LIST",
                   help=f"comma-separated algos to train, from {','.join(ALGO_NAMES)} "
                        "(default ppo)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="report folder (default RUNS/compare/ENV-BUDGET/report; the "
                        "committed reports use --out docs/compare/ENV-BUDGET)")
    p.add_argument("--fresh", action="store_true",
                   help="retrain even when a complete run of the same budget is in "
                        "RUNS/compare/ENV-BUDGET (default: reuse it, and resume a "
                        "cut-off one)")
    p.add_argument("--seed", type=training_seed, default=0,
                   help="first training seed, an integer >= 0 outside the held-out and "
                        "tuning seed ranges; the seeds are SEED, SEED+1, ... "
                        "(default %(default)s)")
    p.add_argument("--seeds", type=positive_int, default=None, metavar="N",
                   help="training seeds per algorithm (default: the budget's: "
                        + ", ".join(f"{k} {v['seeds']}" for k, v in BUDGETS.items()) + ")")
    p.add_argument("--course", action="store_true",
                   help="evaluate every policy on the held-out course instead (as "
                        "evaluate --course; planar id only; default report folder "
                        "RUNS/compare/ENV-BUDGET/report-course)")
    add_executor_flags(p, "the tuning, training and evaluation jobs")
    _json_flag(p)
    p.set_defaults(func=_guard(_compare))
