"""``toe-walker train | tune-heights | evaluate | compare`` (registered by toe_env.cli)."""

from __future__ import annotations

import sys
from pathlib import Path


def _env_arg(p, default="ToeWalker-v0"):
    p.add_argument("--env", default=default, help=f"env id (default {default})")


def _check_env(env_id: str) -> None:
    import toe_env

    if env_id not in toe_env.ENV_IDS:
        raise ValueError(f"unknown env id {env_id!r}; known ids: {', '.join(toe_env.ENV_IDS)}")


def _guard(fn):
    def run(args) -> int:
        from .policies import PolicyError
        from .train import RunDirError

        try:
            return int(fn(args) or 0)
        except (ValueError, KeyError, FileNotFoundError, PolicyError, RunDirError) as exc:
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            print(f"toe-walker {args.command}: error: {msg}", file=sys.stderr)
            return 2
    return run


def _train(args) -> int:
    from .train import ALGO_NAMES, resume, train

    if args.resume:
        res = resume(args.resume, progress=not args.no_progress, n_timesteps=args.n_timesteps,
                     extend=args.extend)
    else:
        _check_env(args.env)
        if args.algo not in ALGO_NAMES:
            raise ValueError(f"unknown algo {args.algo!r}; known: {', '.join(ALGO_NAMES)}")
        res = train(args.env, args.algo, run_dir=args.run_dir, log_dir=args.log_dir,
                    n_timesteps=args.n_timesteps, seed=args.seed, n_envs=args.n_envs,
                    conf_file=args.conf_file, checkpoint_freq=args.checkpoint_freq,
                    progress=not args.no_progress, vec_env=args.vec_env)
    print(f"run dir {res.run_dir}: {res.num_timesteps} timesteps ({res.seconds:.0f} s)")
    return 0


def _tune(args) -> int:
    from .policies import default_hand_tuned_path
    from .hand_tuning import summary_line, tune_heights

    _check_env(args.env)
    out = Path(args.out) if args.out else default_hand_tuned_path(args.env, args.runs_root)
    doc = tune_heights(args.env, n_coarse=args.n_coarse, n_fine=args.n_fine,
                       n_per_bin=args.n_per_bin, progress=not args.no_progress, out=out)
    print(summary_line(doc))
    print(f"written {out}")
    return 0


def _evaluate(args) -> int:
    from .conditions import evaluation_set
    from .evaluate import format_table, run_policy, write_results
    from .policies import describe, load_policy

    _check_env(args.env)
    cset = evaluation_set(args.env, n_per_bin=args.n_per_bin)
    episodes, meta = [], []
    for spec in args.policy:
        pol = load_policy(spec, args.env, runs_root=args.runs_root)
        episodes += run_policy(args.env, pol, cset, progress=not args.no_progress)
        meta.append(describe(pol))
    out = Path(args.out) if args.out else Path(args.runs_root) / "eval" / args.env
    doc = write_results(out, episodes, cset, meta)
    print(format_table(doc["summary"], "all"))
    print(f"written {out}/summary.csv, summary.json, episodes.csv")
    return 0


def _compare(args) -> int:
    from .compare import compare
    from .train import ALGO_NAMES

    _check_env(args.env)
    algos = [a.strip() for a in args.algos.split(",") if a.strip()]
    for a in algos:
        if a not in ALGO_NAMES:
            raise ValueError(f"unknown algo {a!r}; known: {', '.join(ALGO_NAMES)}")
    out = args.out or f"docs/compare/{args.env}-{args.budget}"
    compare(args.env, args.budget, algos, out=out, seed=args.seed,
            progress=not args.no_progress, runs_root=args.runs_root, fresh=args.fresh)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train an SB3 agent (PPO/SAC/TD3) from the YAML "
                                            "hyperparameters")
    _env_arg(p)
    p.add_argument("--algo", default="ppo", help="ppo, sac or td3 (default ppo)")
    p.add_argument("--n-timesteps", type=int, default=None, help="override n_timesteps")
    p.add_argument("--n-envs", type=int, default=None, help="override n_envs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--run-dir", default=None, help="run directory (default LOG_DIR/ALGO/ENV_k)")
    p.add_argument("--log-dir", default="runs", help="root of run directories (default runs)")
    p.add_argument("--conf-file", default=None, help="hyperparameter YAML (default the shipped one)")
    p.add_argument("--checkpoint-freq", type=int, default=None,
                   help="timesteps between checkpoints (default n_timesteps/10)")
    p.add_argument("--vec-env", default="dummy", choices=("dummy", "subproc"))
    p.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="continue a cut-off run from its latest checkpoint")
    p.add_argument("--extend", action="store_true",
                   help="with --resume and a larger --n-timesteps: train the run on to it")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_guard(_train))

    p = subparsers.add_parser("tune-heights", help="hand-tuned baseline: search fixed toe "
                                                   "and arch heights on the tuning set")
    _env_arg(p)
    p.add_argument("--out", default=None, help="JSON file (default RUNS/tune/ENV/heights.json)")
    p.add_argument("--runs-root", default="runs")
    p.add_argument("--n-coarse", type=int, default=9)
    p.add_argument("--n-fine", type=int, default=5)
    p.add_argument("--n-per-bin", type=int, default=8, help="tuning episodes per slope bin")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_guard(_tune))

    p = subparsers.add_parser("evaluate", help="evaluate policies on the held-out set")
    _env_arg(p)
    p.add_argument("--policy", action="append", required=True,
                   help="none, paper, hand-tuned, hand-tuned-per-slope, a heights JSON "
                        "(FILE[:per-slope]) or a run dir; repeatable")
    p.add_argument("--n-per-bin", type=int, default=20, help="held-out episodes per slope bin")
    p.add_argument("--out", default=None, help="output dir (default RUNS/eval/ENV)")
    p.add_argument("--runs-root", default="runs")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_guard(_evaluate))

    p = subparsers.add_parser("compare", help="tune, train, evaluate every policy, report")
    from .conditions import DEFAULT_ENV
    _env_arg(p, default=DEFAULT_ENV)
    p.add_argument("--budget", default="quick", help="tiny, quick (default) or long")
    p.add_argument("--algos", default="ppo", help="comma-separated, e.g. ppo,sac,td3")
    p.add_argument("--out", default=None, help="report dir (default docs/compare/ENV-BUDGET)")
    p.add_argument("--runs-root", default=None, help="run dirs (default runs/compare/<OUT name>)")
    p.add_argument("--fresh", action="store_true",
                   help="retrain even when a complete run of the same budget is in the run dir "
                        "(default: reuse it, and resume a cut-off one)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_guard(_compare))
