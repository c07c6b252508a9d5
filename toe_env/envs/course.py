"""Slope courses: the slope changing along an episode of the analytic env, as on a real ramp.

A :class:`SlopeCourse` is the spec (``ToeWalkerEnv(slope_course=...)``); at each reset the
env asks it for a :class:`CoursePlan`, which gives the slope [rad] of every stance of the
episode (stance 0 is the first) and draws what it needs from the env's own ``np_random``
(deterministic under a reset seed). Two kinds, both within the env's ``slope_range``:

- ``"piecewise"``: constant segments of ``segment_steps`` stances; the first segment is at
  the episode's start slope (drawn, or ``options["slope"]``), each later one at a slope
  drawn uniformly from ``slope_range`` when the segment starts.
- ``"sinusoid"``: ``slope(k) = c + amplitude * sin(2 pi k / period + phase)``, ``k`` the
  stance index; ``amplitude`` [rad] (default: half the width of ``slope_range``),
  ``period`` [stances]. The curve passes through the start slope at ``k = 0``, rising or
  falling (drawn with equal odds); its centre ``c`` is the start slope moved inward just
  enough to keep the whole curve within ``slope_range`` (with the default amplitude, the
  middle of the range).

What happens to the walker at a slope change is the env's business (docs/env.md, "Slope
courses"). Specs are given as a :class:`SlopeCourse`, a dict of its fields or a string
``"piecewise:N"``, ``"sinusoid:PERIOD"`` or ``"sinusoid:PERIOD:AMPLITUDE"``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields

import numpy as np

COURSE_KINDS = ("piecewise", "sinusoid")


@dataclass(frozen=True)
class SlopeCourse:
    """How the slope changes along an episode.

    Attributes:
        kind: ``"piecewise"`` or ``"sinusoid"``.
        segment_steps: stances per constant segment (piecewise), a whole number >= 1.
        period: stances per period (sinusoid), a number >= 2.
        amplitude: [rad] of the sinusoid, > 0 and at most half the width of the env's
            ``slope_range``; None = that half-width.
    """

    kind: str = "piecewise"
    segment_steps: int = 20
    period: float = 40.0
    amplitude: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in COURSE_KINDS:
            raise ValueError(f"slope_course kind must be one of {COURSE_KINDS}, got {self.kind!r}")
        seg = self.segment_steps
        if isinstance(seg, bool) or not isinstance(seg, numbers.Integral) or seg < 1:
            raise ValueError(f"slope_course segment_steps must be a whole number of stances "
                             f">= 1, got {seg!r}")
        per = self.period
        if isinstance(per, bool) or not isinstance(per, numbers.Real) \
                or not (math.isfinite(per) and per >= 2):
            raise ValueError(f"slope_course period must be a finite number of stances >= 2, "
                             f"got {per!r}")
        amp = self.amplitude
        if amp is not None and (isinstance(amp, bool) or not isinstance(amp, numbers.Real)
                                or not (math.isfinite(amp) and amp > 0)):
            raise ValueError(f"slope_course amplitude must be None or a finite number > 0 "
                             f"[rad], got {amp!r}")

    @classmethod
    def parse(cls, spec) -> SlopeCourse | None:
        """A course from a spec: None (no course), a :class:`SlopeCourse`, a dict of its
        fields, or ``"piecewise:N"`` / ``"sinusoid:PERIOD[:AMPLITUDE]"`` (AMPLITUDE [rad]).
        ``ValueError`` naming ``slope_course`` for anything else."""
        if spec is None or isinstance(spec, SlopeCourse):
            return spec
        if isinstance(spec, dict):
            known = {f.name for f in fields(cls)}
            unknown = sorted(str(k) for k in spec if k not in known)
            if unknown:
                raise ValueError(f"slope_course: unknown keys {unknown} (use {sorted(known)})")
            return cls(**spec)
        if isinstance(spec, str):
            kind, *rest = spec.split(":")
            try:
                nums = [float(x) for x in rest]
            except ValueError:
                nums = None
            if kind == "piecewise" and nums is not None and len(nums) == 1 \
                    and nums[0].is_integer():
                return cls("piecewise", segment_steps=int(nums[0]))
            if kind == "sinusoid" and nums is not None and len(nums) in (1, 2):
                return cls("sinusoid", period=nums[0],
                           amplitude=nums[1] if len(nums) == 2 else None)
        raise ValueError(f"slope_course must be None, a SlopeCourse, a dict of its fields or "
                         f"'piecewise:N' / 'sinusoid:PERIOD[:AMPLITUDE]', got {spec!r}")

    def as_dict(self) -> dict:
        return asdict(self)

    def check_range(self, slope_range: tuple[float, float]) -> None:
        """``ValueError`` unless the course fits ``slope_range`` [rad] (a sinusoid's
        amplitude at most half its width)."""
        half = 0.5 * (slope_range[1] - slope_range[0])
        if self.kind == "sinusoid" and self.amplitude is not None \
                and self.amplitude > half * (1 + 1e-12):
            raise ValueError(f"slope_course amplitude {self.amplitude!r} rad exceeds half the "
                             f"width of slope_range {tuple(slope_range)} ({half!r} rad)")

    def plan(self, start: float, slope_range: tuple[float, float],
             rng: np.random.Generator) -> CoursePlan:
        """The course of one episode starting at slope ``start`` [rad] (within
        ``slope_range``); draws from ``rng`` (the env's ``np_random``)."""
        lo, hi = slope_range
        if self.kind == "piecewise":
            return CoursePlan(self, slope_range, rng, start, 0.0, 0.0, 0.0)
        amp = 0.5 * (hi - lo) if self.amplitude is None else float(self.amplitude)
        centre = min(max(start, lo + amp), hi - amp)
        phase = math.asin(min(max((start - centre) / amp, -1.0), 1.0)) if amp > 0 else 0.0
        if rng.random() < 0.5:  # falling through the start instead of rising
            phase = math.pi - phase
        return CoursePlan(self, slope_range, rng, start, centre, amp, phase)


class CoursePlan:
    """One episode's course: ``slope(k)`` [rad] for stances ``k = 0, 1, 2, ...``, asked in
    order (a piecewise plan draws each segment's slope when it is first asked for)."""

    def __init__(self, course: SlopeCourse, slope_range: tuple[float, float],
                 rng: np.random.Generator, start: float, centre: float, amplitude: float,
                 phase: float):
        self.course = course
        self._lo, self._hi = slope_range
        self._rng = rng
        self._current = float(start)
        self._centre, self._amp, self._phase = centre, amplitude, phase

    def slope(self, k: int) -> float:
        """The slope [rad] of stance ``k`` (``k`` >= 1 asked once each, in order, after
        stance 0, which is the start slope)."""
        c = self.course
        if k == 0:
            return self._current
        if c.kind == "piecewise":
            if k % c.segment_steps == 0:
                self._current = float(self._rng.uniform(self._lo, self._hi))
            return self._current
        s = self._centre + self._amp * math.sin(2.0 * math.pi * k / c.period + self._phase)
        return min(max(s, self._lo), self._hi)  # (rounding at the range's ends)
