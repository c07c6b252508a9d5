"""Soak: every registered id driven for a long run in one process, looking for what a
short test cannot see (issue 27, "Soak").

Each id of ``toe_env.ENV_IDS`` (or ``--ids``) is made with ``gym.make`` (the registered
kwargs and step limit, Gymnasium's checker wrappers included) and driven for ``--steps``
env steps (default 10^6; the PyBullet treadmill ids ``--treadmill-steps``, default 10^5)
with uniform random actions from the seeded action space, and random resets: after every
episode end (a fall or the step limit) and, unprompted, with probability
``--reset-prob`` per step (default 0.002) in the middle of an episode, each reset with a
seed drawn from the run's generator. It checks at every step:

- no exception from ``reset`` or ``step`` (the first few are printed; the run goes on
  with a reset);
- every observation finite and inside ``observation_space``, every reward finite;
- resident memory flat: VmRSS (``/proc/self/status``; ``resource``'s peak where there is
  no /proc) sampled ``--samples`` times over the run. "Start" is the
  sample after the first tenth of the run (caches such as the gait families and
  Python's free lists are made by then); the growth is ``end - start``.

Per id it prints the steps, episodes, wall time, steps/s, RSS at the beginning, start,
end and max [MiB] and the verdict: ``ok`` when there was no exception, no non-finite or
out-of-bounds value and the RSS grew by less than ``--rss-tol`` MiB (default 20) from
start to end; else ``FAIL`` and why. The exit status is 1 if any id failed.

Usage::

    nice -n 10 python benchmarks/soak.py [--ids ID ...] [--steps 1000000]
        [--treadmill-steps 100000] [--seed 0] [--max-seconds S] [--json PATH]

Figures of a run: docs/env.md, "Soak".
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
import traceback
from dataclasses import asdict, dataclass, field

import gymnasium as gym
import numpy as np

import toe_env

MIB = 1024.0 * 1024.0


def _status_mib(key: str) -> float | None:
    """The ``key`` line (e.g. ``"VmRSS"``) of /proc/self/status [MiB], None where there is
    none (not Linux)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def rss_mib() -> float:
    """This process's resident memory [MiB] now (VmRSS), else its peak so far."""
    now = _status_mib("VmRSS")
    return peak_rss_mib() if now is None else now


def peak_rss_mib() -> float:
    """This process's peak resident memory [MiB] (VmHWM, else ``ru_maxrss``: KiB on
    Linux, bytes on macOS)."""
    peak_hwm = _status_mib("VmHWM")
    if peak_hwm is not None:
        return peak_hwm
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / MIB if sys.platform == "darwin" else peak / 1024.0


@dataclass
class SoakResult:
    """One id's run (module docstring)."""

    env_id: str
    steps: int = 0
    episodes: int = 0
    unprompted_resets: int = 0
    seconds: float = 0.0
    exceptions: int = 0
    non_finite_obs: int = 0
    non_finite_reward: int = 0
    out_of_bounds_obs: int = 0
    rss_begin: float = 0.0
    rss_start: float = 0.0
    rss_end: float = 0.0
    rss_max: float = 0.0
    rss_samples: list[float] = field(default_factory=list)
    first_errors: list[str] = field(default_factory=list)
    verdict: str = ""

    @property
    def rate(self) -> float:
        return self.steps / self.seconds if self.seconds > 0 else math.nan


class _Run:
    """The checks and counts of one id's run (:func:`soak`)."""

    def __init__(self, env_id: str, seed: int):
        self.out = SoakResult(env_id)
        self.rng = np.random.default_rng(seed)
        self.out.rss_begin = rss_mib()
        self.env = gym.make(env_id)
        self.env.action_space.seed(int(self.rng.integers(2**31)))

    def fault(self, what: str) -> None:
        if len(self.out.first_errors) < 5:
            self.out.first_errors.append(f"step {self.out.steps}: {what}")

    def check(self, obs, reward: float | None = None) -> None:
        out = self.out
        if not np.all(np.isfinite(obs)):
            out.non_finite_obs += 1
            self.fault(f"non-finite observation {obs!r}")
        elif not self.env.observation_space.contains(obs):
            out.out_of_bounds_obs += 1
            self.fault(f"observation outside observation_space {obs!r}")
        if reward is not None and not math.isfinite(reward):
            out.non_finite_reward += 1
            self.fault(f"non-finite reward {reward!r}")

    def _error(self, where: str, err: Exception) -> None:
        self.out.exceptions += 1
        self.fault(f"{where}: " + "".join(traceback.format_exception_only(err)).strip())

    def reset(self) -> None:
        try:
            obs, _ = self.env.reset(seed=int(self.rng.integers(2**31)))
            self.check(obs)
        except Exception as err:  # noqa: BLE001  (counted and shown: the soak's finding)
            self._error("reset", err)
        self.out.episodes += 1

    def step(self, reset_prob: float) -> None:
        """One env step, then a reset if the episode ended (or, unprompted, at random)."""
        try:
            obs, reward, terminated, truncated, _ = self.env.step(self.env.action_space.sample())
            self.check(obs, float(reward))
            done = terminated or truncated
        except Exception as err:  # noqa: BLE001  (as above)
            self._error("step", err)
            done = True
        self.out.steps += 1
        if not done and self.rng.random() < reset_prob:
            self.out.unprompted_resets += 1
            done = True
        if done:
            self.reset()

    def finish(self, seconds: float, rss_tol: float) -> SoakResult:
        """Close the env; the RSS figures and the verdict."""
        out = self.out
        out.seconds = seconds
        self.env.close()
        out.rss_end = out.rss_samples[-1]
        out.rss_max = max(max(out.rss_samples), out.rss_begin)
        out.rss_start = out.rss_start or out.rss_samples[0]
        why = [f"{out.exceptions} exceptions"] if out.exceptions else []
        for name in ("non_finite_obs", "non_finite_reward", "out_of_bounds_obs"):
            if getattr(out, name):
                why.append(f"{getattr(out, name)} {name.replace('_', ' ')}")
        growth = out.rss_end - out.rss_start
        if growth >= rss_tol:
            why.append(f"RSS grew {growth:.1f} MiB (tolerance {rss_tol:g})")
        out.verdict = "ok" if not why else "FAIL: " + "; ".join(why)
        return out


def soak(env_id: str, steps: int, seed: int, reset_prob: float, samples: int,
         rss_tol: float, progress: bool = False, max_seconds: float = math.inf) -> SoakResult:
    """Drive ``env_id`` for ``steps`` env steps (module docstring), or until
    ``max_seconds`` of wall time have passed (the result then says so)."""
    run = _Run(env_id, seed)
    out = run.out
    every = max(1, steps // max(1, samples))
    start_at = max(1, steps // 10)
    t0 = time.perf_counter()
    run.reset()
    while out.steps < steps:
        run.step(reset_prob)
        late = time.perf_counter() - t0 > max_seconds
        if out.steps % every == 0 or out.steps == steps or late:
            rss = rss_mib()
            out.rss_samples.append(round(rss, 2))
            if out.steps >= start_at and not out.rss_start:
                out.rss_start = rss
            if progress:
                rate = out.steps / (time.perf_counter() - t0)
                print(f"  {env_id}: {out.steps} steps, {rate:.0f} steps/s, RSS {rss:.1f} MiB",
                      file=sys.stderr, flush=True)
        if late:
            break
    result = run.finish(time.perf_counter() - t0, rss_tol)
    if out.steps < steps:
        result.verdict += f" (stopped by --max-seconds after {out.steps} of {steps} steps)"
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ids", nargs="+", default=list(toe_env.ENV_IDS), choices=toe_env.ENV_IDS,
                    metavar="ID", help="ids to soak (default: every registered id)")
    ap.add_argument("--steps", type=int, default=10**6, help="env steps per analytic id")
    ap.add_argument("--treadmill-steps", type=int, default=10**5,
                    help="env steps per PyBullet id")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reset-prob", type=float, default=0.002,
                    help="probability per step of an unprompted reset mid-episode")
    ap.add_argument("--samples", type=int, default=100, help="RSS samples per id")
    ap.add_argument("--rss-tol", type=float, default=20.0,
                    help="largest RSS growth [MiB] from start to end that counts as flat")
    ap.add_argument("--max-seconds", type=float, default=math.inf,
                    help="stop each id's run after this many seconds of wall time")
    ap.add_argument("--progress", action="store_true", help="a line per RSS sample on stderr")
    ap.add_argument("--json", help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.treadmill_steps < 1:
        ap.error("--steps and --treadmill-steps must be >= 1")
    print(f"soak: seed {args.seed}, unprompted reset probability {args.reset_prob:g}/step, "
          f"pid {os.getpid()}", flush=True)
    header = (f"{'id':<26} {'steps':>9} {'episodes':>9} {'s':>8} {'steps/s':>8} "
              f"{'RSS begin':>9} {'start':>7} {'end':>7} {'max':>7}  verdict")
    print(header, flush=True)
    results = []
    for env_id in args.ids:
        n = args.treadmill_steps if env_id in toe_env.BULLET_ENV_IDS else args.steps
        r = soak(env_id, n, args.seed, args.reset_prob, args.samples, args.rss_tol,
                 args.progress, args.max_seconds)
        results.append(r)
        print(f"{env_id:<26} {r.steps:>9} {r.episodes:>9} {r.seconds:>8.1f} {r.rate:>8.0f} "
              f"{r.rss_begin:>9.1f} {r.rss_start:>7.1f} {r.rss_end:>7.1f} {r.rss_max:>7.1f}  "
              f"{r.verdict}", flush=True)
        for line in r.first_errors:
            print(f"    {line}", flush=True)
    print(f"(RSS in MiB; peak of the process {peak_rss_mib():.1f} MiB)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump([{**asdict(r), "rate": r.rate} for r in results], f, indent=1)
    return 0 if all(r.verdict.startswith("ok") for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
