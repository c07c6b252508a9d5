"""A GIF of one policy's walk in ``TreadmillWalker-v1``, in the views of the tuned walk's GIF.

The env runs as in the evaluation (one env step = one walking step, the policy sets the
swing foot's pins before each); frames are grabbed inside each step through the env's
:attr:`~toe_env.envs.treadmill_plant.TreadmillPlant.frame_observer` of its plant, side view
beside front view (:func:`toe_env.bullet.cli.frame`), at ``--fps`` frames per simulated
second, played in real time (GIF delay 1000 / fps ms).

Run (a developer tool; the policy spec is any of ``toe-walker evaluate --policy``)::

    python -m agents.bullet_video --policy RUN_DIR --seed 1000000 --out agent.gif
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import toe_env  # noqa: F401  (registers the ids)
from toe_env.bullet.cli import frame, write_video

from .evaluate import policy_env_kwargs
from .policies.base import plant_of
from .policies.registry import load_policy


def record(env, policy, seed: int, max_steps: int, fps: float,
           size: tuple[int, int]) -> tuple[list[np.ndarray], int, str]:
    """Frames of one episode of ``env`` (a ``TreadmillWalker-v1``) under ``policy`` (an
    ``agents.policies.Policy``: ``reset(env)`` after the env's reset, then ``act(obs,
    info)`` every step) from ``reset(seed=seed)``: (frames, walking steps made, end)."""
    plant = plant_of(env)
    frames: list[np.ndarray] = []
    obs, info = env.reset(seed=seed)
    policy.reset(env)
    plant.frame_every = max(1, round(1.0 / (fps * plant.walk.dt)))
    plant.frame_observer = lambda: frames.append(frame(plant.walk, size))
    frames.append(frame(plant.walk, size))
    end, steps = "step_limit", 0
    for _ in range(max_steps):
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        if terminated:
            end = str(info.get("fall_reason"))
            break
        steps += 1
        if truncated:
            break
    plant.frame_observer = None
    return frames, steps, end


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m agents.bullet_video", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", required=True, help="a policy spec (as toe-walker evaluate --policy)")
    ap.add_argument("--env", default="TreadmillWalker-v1")
    ap.add_argument("--seed", type=int, default=0, help="reset seed of the episode")
    ap.add_argument("--steps", type=int, default=30, help="walking steps at most")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per simulated second")
    ap.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"))
    ap.add_argument("--out", required=True, help="the GIF file")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.fps <= 0 or min(args.size) < 16:
        ap.error("--steps must be >= 1, --fps > 0 and --size at least 16 16")
    policy = load_policy(args.policy, args.env)
    # the id's own task, as in the evaluation (a no-toe baseline: its own walker)
    env = gym.make(args.env, **policy_env_kwargs(policy, args.env))
    try:
        frames, steps, end = record(env, policy, args.seed, args.steps, args.fps,
                                    tuple(args.size))
    finally:
        env.close()
    write_video(args.out, frames, args.fps)
    sys.stdout.write(f"wrote {args.out}: {steps} steps, end {end}, {len(frames)} frames,"
                     f" {1000.0 / args.fps:g} ms each\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
