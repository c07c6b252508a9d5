"""Agents with and without the slope observed, on the planar slope course.

PPO (the shipped planar hyperparameters, agents/hyperparams/ppo.yml) is trained on
``ToeWalkerPlanarCourse-v1`` (the planar walker on a slope course) with the sensed
observation (``observation="sensed"``, docs/env.md "What a
robot senses"), once with ``observe_slope=True`` and once with ``False``, on the same
training seeds; every run is then evaluated on the held-out course
(``evaluation_set(..., course=True)``). Run it from the repository::

    python -m agents.sensing_experiment --seeds 0,1,2 --n-timesteps 50000 \\
        --n-per-bin 20 --out runs/sensing

It writes ``results.json`` (per run: mean steps with a bootstrap 95 % CI over the
held-out episodes; per setting: the mean over seeds) in ``--out`` and prints a table.
Runs already trained in ``--out`` are reused (their config.yml marks them).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from .conditions import course_id, evaluation_set
from .evaluate import bootstrap_ci, run_policy
from .policies.sb3 import SB3Policy
from .train import train

ENV = "ToeWalkerPlanar-v1"


def run(seeds: list[int], n_timesteps: int, n_per_bin: int, out: Path,
        progress: bool = False) -> dict:
    sensed = {"observation": "sensed"}
    course = course_id(ENV)
    rows: list[dict[str, Any]] = []
    for observe in (True, False):
        for seed in seeds:
            rd = out / f"ppo_slope{'_observed' if observe else '_hidden'}_seed{seed}"
            t0 = time.perf_counter()
            if not (rd / "model.zip").exists():
                train(course, "ppo", run_dir=rd, n_timesteps=n_timesteps, seed=seed,
                      progress=progress,
                      extra_env_kwargs={**sensed, "observe_slope": observe})
            t_train = time.perf_counter() - t0
            pol = SB3Policy(rd, name=f"PPO, slope {'observed' if observe else 'hidden'}, "
                                     f"seed {seed}")
            # the held-out course; the evaluator applies the run's trained observation
            cset = evaluation_set(ENV, n_per_bin=n_per_bin, course=True)
            eps = run_policy(ENV, pol, cset)
            steps = np.array([e.steps for e in eps], dtype=float)
            lo, hi = bootstrap_ci(steps)
            rows.append({"observe_slope": observe, "seed": seed, "run_dir": str(rd),
                         "n_timesteps": n_timesteps, "train_seconds": round(t_train, 1),
                         "episodes": len(eps), "mean_steps": float(steps.mean()),
                         "ci95": [float(lo), float(hi)],
                         "share_limit": float(np.mean([e.reached_limit for e in eps]))})
            print(f"slope {'observed' if observe else 'hidden  '} seed {seed}: "
                  f"{steps.mean():.1f} steps [{lo:.1f}, {hi:.1f}] ({t_train:.0f} s training)",
                  flush=True)
    summary = {}
    for observe in (True, False):
        means = [r["mean_steps"] for r in rows if r["observe_slope"] == observe]
        summary["observed" if observe else "hidden"] = {
            "mean_over_seeds": float(np.mean(means)), "per_seed": means}
    doc = {"env_id": ENV, "condition_set": "course", "env_kwargs": cset.env_kwargs,
           "observation": "sensed", "seeds": seeds, "runs": rows, "summary": summary}
    (out / "results.json").write_text(json.dumps(doc, indent=1) + "\n")
    return doc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.sensing_experiment",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0,1,2", help="training seeds (default %(default)s)")
    ap.add_argument("--n-timesteps", type=int, default=50_000,
                    help="PPO timesteps per run (default %(default)s)")
    ap.add_argument("--n-per-bin", type=int, default=20,
                    help="held-out course episodes per slope bin (default %(default)s)")
    ap.add_argument("--out", required=True, help="folder for the runs and results.json")
    args = ap.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        ap.error(f"--seeds must be whole numbers separated by commas, got {args.seeds!r}")
    if args.n_timesteps <= 0 or not 1 <= args.n_per_bin <= 1000:
        ap.error("--n-timesteps must be > 0 and --n-per-bin in [1, 1000]")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run(seeds, args.n_timesteps, args.n_per_bin, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
