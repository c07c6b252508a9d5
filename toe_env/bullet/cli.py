"""Command-line pieces for ``toe-walker simulate --model bullet``.

:func:`add_bullet_arguments` adds the PyBullet-only flags to a parser that already has
the shared ones (``--slope-deg``, ``--steps``, ``--toe-height``, ``--arch-height``,
``--seed``, ``--json``); :func:`run_simulate` runs a passive walk with fixed pin heights,
prints each heel strike and, with ``--video FILE``, writes a short GIF (or MP4 when the
name ends in .mp4 and imageio-ffmpeg is installed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from toe_env.bullet.params import SimParams, BulletWalkerParams

# pybullet (behind toe_env.bullet.walk and .tuned) is imported only when a bullet walk
# runs: importing it prints a banner on stdout, which would spoil the analytic commands'
# --json output when the parser is built.


def _belt_speed(text: str) -> float | str:
    if text == "match":
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--belt-speed must be a number in m/s or 'match', got {text!r}") from None
    if not math.isfinite(v) or abs(v) > 5:
        raise argparse.ArgumentTypeError(f"--belt-speed {v} is outside [-5, 5] m/s")
    return v


def add_bullet_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the PyBullet-only flags to ``parser`` (the shared ones are not re-added)."""
    g = parser.add_argument_group("PyBullet walker")
    g.add_argument("--video", metavar="FILE", default=None,
                   help="write a video of the walk (.gif; .mp4 needs imageio-ffmpeg)")
    g.add_argument("--belt-speed", type=_belt_speed, default="match", metavar="M_PER_S",
                   help="belt speed in m/s, or 'match' (start at the tuned speed and follow the"
                        " walker, default)")
    g.add_argument("--video-fps", type=float, default=25.0, help="video frames per simulated second")
    g.add_argument("--video-size", type=int, nargs=2, default=(320, 240), metavar=("W", "H"),
                   help="video frame size in pixels")
    return parser


def _height(value, default: float, travel: float, name: str) -> float:
    """A pin height from the shared flags: None -> tuned default, 'none' -> retracted."""
    if value is None:
        return default
    if isinstance(value, str):
        if value.strip().lower() in ("none", "retracted"):
            return travel
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"--{name} must be a height in metres or 'none', got {value!r}") from None
    value = float(value)
    if not math.isfinite(value) or not 0.0 <= value <= travel:
        raise ValueError(f"--{name} = {value} m is outside the pin's travel [0, {travel}] m")
    return value


def run_simulate(args: argparse.Namespace, out=None) -> int:
    """Run a passive walk as ``args`` says; print every heel strike. Returns 0 (or 2 on
    bad input)."""
    out = out or sys.stdout
    from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
    from toe_env.bullet.walk import TreadmillWalk

    wp = BulletWalkerParams()
    try:
        toe = _height(getattr(args, "toe_height", None), TUNED_PINS[0], wp.toe_travel, "toe-height")
        arch = _height(getattr(args, "arch_height", None), TUNED_PINS[1], wp.arch_travel, "arch-height")
    except ValueError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    slope = float(getattr(args, "slope_deg", None) or 5.5)
    steps = int(getattr(args, "steps", None) or 20)
    as_json = bool(getattr(args, "json", False))
    belt = getattr(args, "belt_speed", "match")
    video = getattr(args, "video", None)
    fps = float(getattr(args, "video_fps", 25.0))
    size = tuple(getattr(args, "video_size", (320, 240)))
    try:
        sim = SimParams(slope_deg=slope)
    except ValueError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    mode = "match" if belt == "match" else "fixed"
    speed = TUNED_BELT_SPEED if belt == "match" else float(belt)
    walk = TreadmillWalk(wp, sim=sim, belt_mode=mode)
    frames = []
    try:
        walk.reset(TUNED_LAUNCH, belt_speed=speed, stance_pins=(toe, arch), swing_pins=(toe, arch))
        observer, every = None, 0
        if video:
            every = max(1, int(round(1.0 / (fps * walk.dt))))

            def observer():
                pos = walk.hip_state()[0]
                frames.append(walk.sim.render([pos[0], pos[1], 0.12], size[0], size[1]))

            observer()
        if not as_json:
            out.write(f"passive walk: slope {slope:g} deg, toe pin {toe * 1000:.2f} mm,"
                      f" arch pin {arch * 1000:.2f} mm, belt {belt}\n")
        made = 0
        for k in range(steps):
            walk.command_swing_pins(toe, arch)
            r = walk.step(observer, every)
            rec = {"step": k + 1, "time": round(r.time, 4), "event": r.event, "stance": r.stance,
                   "step_time": round(r.step_time, 4), "step_length": round(r.step_length, 4),
                   "speed": round(r.speed, 4), "contacts": list(r.contacts),
                   "belt_speed": round(walk.treadmill.speed, 4), "fall_reason": r.fall_reason}
            if as_json:
                out.write(json.dumps(rec) + "\n")
            elif r.event == "heel_strike":
                made += 1
                out.write(f"step {k + 1:3d}  t={r.time:7.3f} s  stance={r.stance:5s}"
                          f"  length={r.step_length * 1000:6.1f} mm  speed={r.speed:5.3f} m/s"
                          f"  pins={','.join(r.contacts) or '-'}\n")
            if r.event == "fall":
                if not as_json:
                    out.write(f"fell after {made} steps at t={r.time:.3f} s: {r.fall_reason}\n")
                break
        else:
            if not as_json:
                out.write(f"walked {made} steps, no fall\n")
    finally:
        walk.close()
    if video and frames:
        _write_video(video, frames, fps)
        if not as_json:
            out.write(f"wrote {video} ({len(frames)} frames)\n")
    return 0


def _write_video(path: str, frames, fps: float) -> None:
    import imageio.v2 as imageio

    if path.lower().endswith(".mp4"):
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as exc:
            raise RuntimeError("MP4 output needs imageio-ffmpeg: pip install imageio-ffmpeg"
                               " (or write a .gif)") from exc
        imageio.mimsave(path, frames, fps=fps, macro_block_size=1)
    else:
        imageio.mimsave(path, frames, duration=1.0 / fps, loop=0)
