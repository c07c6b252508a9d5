"""Command-line pieces for ``toe-walker simulate --model bullet``.

:func:`add_bullet_arguments` adds the PyBullet-only flags to a parser that already has
the shared ones (``--slope-deg``/``--slope-rad``, ``--steps``, ``--toe-height``,
``--arch-height``, ``--seed``, ``--json``); :func:`run_simulate` runs either one passive
walk from the tuned launch with fixed pin heights (printing each heel strike; with
``--video FILE`` also a GIF, or an MP4 when imageio-ffmpeg is installed, of side and
front views), or, with ``--launches N``, N noisy hand launches
(:class:`~toe_env.bullet.walker.LaunchNoise`, drawn with ``--seed``) walked once with the
pins and once with them retracted. ``--json`` prints one JSON document.

Flags of the analytic model (``--param``, ``--planar``, ``--state``, ``--plot``) are
refused for the bullet model, and :func:`bullet_flags_given` names the bullet flags an
analytic run was given, so that its command can refuse them too.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from toe_env.bullet.params import BulletWalkerParams, ParameterError, SimParams
from toe_env.cli_types import output_file
from toe_env.fileio import atomic_write, write_failure

# pybullet (behind toe_env.bullet.walk and .tuned) is imported only when a bullet walk
# runs: importing it prints a banner on stdout, which would spoil the analytic commands'
# --json output when the parser is built.

VIDEO_EXTENSIONS = (".gif", ".mp4")
DEFAULT_VIDEO_FPS = 25.0
DEFAULT_VIDEO_SIZE = (320, 240)
BULLET_FLAGS = {"video": "--video", "belt_speed": "--belt-speed", "video_fps": "--video-fps",
                "video_size": "--video-size", "launches": "--launches"}
"""Destination -> flag of the bullet-only options (all default to None: not given)."""
ANALYTIC_FLAGS = {"param": ("--param", []), "planar": ("--planar", False),
                  "state": ("--state", None), "plot": ("--plot", None)}
"""Destination -> (flag, value when not given) of the analytic-only options."""


class _Checked(argparse.Action):
    """Store ``convert(values)``; a bad value ends the parse with one line on stderr
    (``prog: error: --flag: message``) and exit status 2."""

    convert = staticmethod(lambda values: values)

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            setattr(namespace, self.dest, self.convert(values))
        except (ValueError, TypeError) as exc:
            parser.exit(2, f"{parser.prog}: error: {option_string}: {exc}\n")


def _belt_speed(text: str) -> float | str:
    if text == "match":
        return text
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"a speed in m/s or 'match', got {text!r}") from None
    if not math.isfinite(v) or abs(v) > 5:
        raise ValueError(f"{v} is outside [-5, 5] m/s")
    return v


_video_file = output_file(VIDEO_EXTENSIONS)


def _video(text: str) -> str:
    """A writable .gif or .mp4 path: the checks of ``--plot`` (its directory exists, ...)."""
    try:
        return str(_video_file(text))
    except argparse.ArgumentTypeError as exc:
        raise ValueError(str(exc)) from None


def _fps(text: str) -> float:
    v = float(text)
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"frames per second must be a positive number, got {text!r}")
    return v


def _size(values: list[str]) -> tuple[int, int]:
    w, h = (int(v) for v in values)
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"width and height must be whole numbers of pixels in [16, 4096], got {w} {h}")
    return w, h


def _launches(text: str) -> int:
    n = int(text)
    if n < 1:
        raise ValueError(f"the number of launches must be at least 1, got {text!r}")
    return n


def _action(convert):
    return type("Checked", (_Checked,), {"convert": staticmethod(convert)})


def add_bullet_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the PyBullet-only flags to ``parser`` (the shared ones are not re-added)."""
    g = parser.add_argument_group("PyBullet walker")
    g.add_argument("--video", metavar="FILE.gif", default=None, action=_action(_video),
                   help="write a video of the walk, side and front views (.gif; .mp4 needs"
                        " imageio-ffmpeg)")
    g.add_argument("--belt-speed", default=None, metavar="M_PER_S", action=_action(_belt_speed),
                   help="belt speed in m/s, or 'match' (default: start at the tuned speed and"
                        " follow the walker's position with the belt-speed law)")
    g.add_argument("--video-fps", default=None, metavar="FPS", action=_action(_fps),
                   help=f"video frames per simulated second, played in real time (default"
                        f" {DEFAULT_VIDEO_FPS:g})")
    g.add_argument("--video-size", nargs=2, default=None, metavar=("W", "H"), action=_action(_size),
                   help="size of each view in pixels (default 320 240)")
    g.add_argument("--launches", default=None, metavar="N", action=_action(_launches),
                   help="walk N noisy hand launches (drawn with --seed) with the pins and the"
                        " same N with the pins retracted; report each walk's steps and end")
    return parser


def bullet_flags_given(args: argparse.Namespace) -> list[str]:
    """The bullet-only flags set in ``args`` (for a model that does not take them)."""
    return [flag for dest, flag in BULLET_FLAGS.items() if getattr(args, dest, None) is not None]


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


def _settings(args: argparse.Namespace) -> dict:
    """Everything a bullet run needs from ``args``; ValueError names a bad flag."""
    wrong = [flag for dest, (flag, unset) in ANALYTIC_FLAGS.items()
             if getattr(args, dest, unset) not in (unset, None)]
    if wrong:
        raise ValueError(f"{', '.join(wrong)} applies to the analytic model only, not to --model bullet")
    from toe_env.bullet.tuned import TUNED_PINS

    wp = BulletWalkerParams()
    slope_deg, slope_rad = getattr(args, "slope_deg", None), getattr(args, "slope_rad", None)
    if slope_deg is not None and slope_rad is not None:
        raise ValueError("give --slope-deg or --slope-rad, not both")
    if slope_deg is not None:
        slope = float(slope_deg)
    elif slope_rad is not None:
        slope = math.degrees(slope_rad)
    else:
        slope = 5.5
    steps = getattr(args, "steps", None)
    steps = 20 if steps is None else int(steps)
    if steps < 0:
        raise ValueError(f"--steps must be >= 0, got {steps}")
    belt = getattr(args, "belt_speed", None)
    launches = getattr(args, "launches", None)
    video = getattr(args, "video", None)
    if launches is not None and video is not None:
        raise ValueError("--video records one walk; it does not go with --launches")
    try:
        sim = SimParams(slope_deg=slope)
    except ParameterError as exc:
        raise ValueError(f"--slope-deg/--slope-rad: {exc}") from None
    return {
        "toe": _height(getattr(args, "toe_height", None), TUNED_PINS[0], wp.toe_travel, "toe-height"),
        "arch": _height(getattr(args, "arch_height", None), TUNED_PINS[1], wp.arch_travel, "arch-height"),
        "slope": slope, "sim": sim, "steps": steps, "belt": "match" if belt is None else belt,
        "launches": launches, "video": video, "seed": int(getattr(args, "seed", None) or 0),
        "fps": getattr(args, "video_fps", None) or DEFAULT_VIDEO_FPS,
        "size": getattr(args, "video_size", None) or DEFAULT_VIDEO_SIZE,
        "json": bool(getattr(args, "json", False)), "walker": wp,
    }


def _walk(s: dict):
    from toe_env.bullet.tuned import TUNED_BELT_SPEED
    from toe_env.bullet.walk import TreadmillWalk

    fixed = s["belt"] != "match"
    walk = TreadmillWalk(s["walker"], sim=s["sim"], belt_mode="fixed" if fixed else "match")
    return walk, float(s["belt"]) if fixed else TUNED_BELT_SPEED


def run_simulate(args: argparse.Namespace, out=None) -> int:
    """Run what ``args`` asks for and print it. Returns 0, or 2 on bad input (one line on
    stderr naming the flag)."""
    out = out or sys.stdout
    try:
        s = _settings(args)
    except ValueError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    if s["launches"] is not None:
        return _run_launches(s, out)
    return _run_one(s, out)


def _run_launches(s: dict, out) -> int:
    from toe_env.bullet.trials import summary, walk_trials
    from toe_env.bullet.tuned import TUNED_LAUNCH
    from toe_env.bullet.walker import LaunchNoise

    noise = LaunchNoise()
    launches = noise.launches(TUNED_LAUNCH, s["launches"], s["seed"])
    pins = (s["toe"], s["arch"])
    walk, speed = _walk(s)
    try:
        doc = {"pins": summary(walk_trials(walk, launches, pins, s["steps"], speed)),
               "retracted": summary(walk_trials(walk, launches, None, s["steps"], speed))}
        slope = walk.sim.slope_deg  # as simulated
    finally:
        walk.close()
    doc["settings"] = {"slope_deg": slope, "max_steps": s["steps"], "seed": s["seed"],
                       "launches": s["launches"], "belt": s["belt"], "pin_heights": list(pins),
                       "launch_noise": {k: getattr(noise, k)
                                        for k in ("angle", "knee", "rate", "swing_rate")}}
    if s["json"]:
        out.write(json.dumps(doc) + "\n")
        return 0
    out.write(f"{s['launches']} noisy launches (seed {s['seed']}), slope {s['slope']:g} deg,"
              f" at most {s['steps']} steps, belt {s['belt']}\n")
    for name in ("pins", "retracted"):
        walks = doc[name]["walks"]
        out.write(f"{name:9s}: median {doc[name]['median_steps']:g} steps;"
                  f" {' '.join(str(w['steps']) for w in walks)}\n")
        ends: dict[str, int] = {}
        for w in walks:
            ends[w["end"]] = ends.get(w["end"], 0) + 1
        out.write("           ends: " + ", ".join(f"{k} x{v}" for k, v in sorted(ends.items())) + "\n")
    return 0


def _run_one(s: dict, out) -> int:
    from toe_env.bullet.trials import STEP_LIMIT
    from toe_env.bullet.tuned import TUNED_LAUNCH

    toe, arch, fps, size = s["toe"], s["arch"], s["fps"], s["size"]
    walk, speed = _walk(s)
    frames = []
    records = []
    end = STEP_LIMIT
    try:
        walk.reset(TUNED_LAUNCH, belt_speed=speed, stance_pins=(toe, arch), swing_pins=(toe, arch))
        observer, every = None, 0
        if s["video"]:
            every = max(1, round(1.0 / (fps * walk.dt)))

            def observer():
                frames.append(frame(walk, size))

            observer()
        if not s["json"]:
            out.write(f"passive walk: slope {s['slope']:g} deg, toe pin {toe * 1000:.2f} mm,"
                      f" arch pin {arch * 1000:.2f} mm, belt {s['belt']}\n")
        for k in range(s["steps"]):
            r = walk.step(observer, every)
            rec = {"step": k + 1, "time": round(r.time, 4), "event": r.event, "stance": r.stance,
                   "step_time": round(r.step_time, 4), "step_length": round(r.step_length, 4),
                   "speed": round(r.speed, 4), "contacts": list(r.contacts),
                   "belt_speed": round(walk.treadmill.speed, 4), "fall_reason": r.fall_reason}
            records.append(rec)
            if r.event == "fall":
                end = r.fall_reason
            if not s["json"]:
                if r.event == "heel_strike":
                    out.write(f"step {k + 1:3d}  t={r.time:7.3f} s  stance={r.stance:5s}"
                              f"  length={r.step_length * 1000:6.1f} mm  speed={r.speed:5.3f} m/s"
                              f"  belt={walk.treadmill.speed:5.3f} m/s  pins={','.join(r.contacts) or '-'}\n")
                else:
                    out.write(f"fell after {k} steps at t={r.time:.3f} s: {r.fall_reason}\n")
            if r.event == "fall":
                break
        else:
            if not s["json"]:
                out.write(f"walked {s['steps']} steps, no fall\n")
        slope = walk.sim.slope_deg  # as simulated
    finally:
        walk.close()
    if s["video"] and frames:
        try:
            write_video(s["video"], frames, fps)
        except OSError as exc:  # (the folder check passed: a full disk, a folder gone)
            sys.stderr.write(f"error: --video {s['video']}: could not write it "
                             f"({write_failure(exc)})\n")
            return 2
        if not s["json"]:
            out.write(f"wrote {s['video']} ({len(frames)} frames, {1000.0 / fps:g} ms each)\n")
    if s["json"]:
        made = sum(r["event"] == "heel_strike" for r in records)
        out.write(json.dumps({"slope_deg": slope, "pin_heights": [toe, arch], "belt": s["belt"],
                              "max_steps": s["steps"], "steps": made, "end": end,
                              "records": records}) + "\n")
    return 0


def frame(walk, size: tuple[int, int]):
    """Side view (from the walker's right) beside a front view, looking at the hip."""
    import numpy as np

    pos = walk.hip_state()[0]
    target = [pos[0], pos[1], 0.12]
    side = walk.sim.render(target, size[0], size[1], distance=0.7, yaw=90.0, pitch=-8.0)
    front = walk.sim.render(target, size[0], size[1], distance=0.7, yaw=180.0, pitch=-8.0)
    return np.concatenate([side, front], axis=1)


def write_video(path: str, frames, fps: float) -> None:
    """Write ``frames`` (uint8 H x W x 3) to ``path`` at ``fps`` frames per second: a GIF
    (frame delay 1000 / fps ms, looping), or an MP4 when imageio-ffmpeg is installed;
    atomically (:func:`toe_env.fileio.atomic_write`: the temporary file keeps the
    extension, which picks the format), so a failed write leaves the old file."""
    import imageio.v3 as iio

    mp4 = path.lower().endswith(".mp4")
    if mp4:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as exc:
            raise RuntimeError("MP4 output needs imageio-ffmpeg: pip install imageio-ffmpeg"
                               " (or write a .gif)") from exc
    with atomic_write(path) as tmp:
        if mp4:
            iio.imwrite(tmp, frames, fps=fps, macro_block_size=1)
        else:
            # The pillow plugin of imageio v3 takes the GIF frame duration in milliseconds.
            iio.imwrite(tmp, frames, duration=1000.0 / fps, loop=0)
