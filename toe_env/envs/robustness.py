"""What a real walker gets wrong, for the analytic env: the settings of
``ToeWalkerRobust-v1`` (:class:`~toe_env.envs.toe_walker.ToeWalkerEnv`'s "Robustness").

Three parts, each off by default (then nothing is drawn, so the other ids' episodes are
unchanged), each checked here with a ``ValueError`` naming the argument:

- :class:`WalkerErrors` (``params_error``, ``slope_error``): per episode, the walker the
  physics runs is the nominal one with some lengths off by a uniform draw, on a slope off
  the nominal (the one the env observes and a controller assumes) by a uniform draw;
- :class:`Servo` (``servo_rate``, ``servo_error``): the height a pin reaches is not the
  height commanded (a Gaussian tracking error), and it moves at most ``servo_rate`` from
  the height that foot had, over the time from the decision to the landing;
- :class:`Sensors` (``sensor_noise``, ``sensor_delay``): Gaussian noise on the observed
  state entries at each decision, and the observation of ``sensor_delay`` decisions ago.

The draws use the env's ``np_random`` (the plant draws them in ``reset`` and ``step``).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from toe_env.analytic import AnalyticWalkerParams, FootHeights, ParameterError

#: The walker parameters ``params_error`` may draw (all lengths [m]), in draw order. The
#: hip mass ``m_h`` is not among them: with massless feet the motion does not depend on
#: it (it scales out of the equations; only the energies scale), so the point-mass model
#: has no mass distribution to get wrong.
ERROR_FIELDS: dict[str, str] = {
    "l": "leg length, heel to hip",
    "k": "half the hip width",
    "l_fx": "toe length, heel to toe tip (where the toe sits)",
    "w": "lateral offset of the arch pin",
}


def _nonneg(name: str, value, unit: str) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` unless finite and >= 0."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0 [{unit}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class WalkerErrors:
    """The walker's errors drawn per episode (module docstring).

    ``params``: field of :data:`ERROR_FIELDS` -> half-width [m] of the uniform draw of the
    true value around the nominal one. ``slope``: half-width [rad] of the uniform draw of
    the true slope minus the nominal one.
    """

    params: Mapping[str, float]
    slope: float

    def draw_params(self, nominal: AnalyticWalkerParams,
                    rng: np.random.Generator) -> AnalyticWalkerParams:
        """The episode's true walker: ``nominal`` with each field of ``params`` moved by
        a uniform draw in +-its half-width (``nominal`` itself, no draw, without any)."""
        if not self.params:
            return nominal
        return nominal.replace(**{f: getattr(nominal, f) + float(rng.uniform(-hw, hw))
                                  for f, hw in self.params.items()})

    def draw_slope_offset(self, rng: np.random.Generator) -> float:
        """The true slope minus the nominal one [rad] (0, no draw, without ``slope``)."""
        return float(rng.uniform(-self.slope, self.slope)) if self.slope > 0 else 0.0


def walker_errors(params_error, slope_error, nominal: AnalyticWalkerParams,
                  slope_range: tuple[float, float], slope_limit: float) -> WalkerErrors:
    """The checked :class:`WalkerErrors` of ``params_error`` (None or a dict of
    :data:`ERROR_FIELDS` to half-widths [m]; every draw must be a valid walker) and
    ``slope_error`` [rad] (the true slope must stay within +-``slope_limit``)."""
    widths: dict[str, float] = {}
    if params_error is not None:
        if not isinstance(params_error, Mapping):
            raise ValueError(f"params_error must be a dict of walker fields to half-widths "
                             f"[m] or None, got {params_error!r}")
        unknown = sorted(str(f) for f in params_error if f not in ERROR_FIELDS)
        if unknown:
            why = (" (m_h: the point-mass walker's motion does not depend on its mass)"
                   if "m_h" in unknown else "")
            raise ValueError(f"params_error: unknown fields {unknown}{why}; it draws "
                             f"{sorted(ERROR_FIELDS)}")
        for f in ERROR_FIELDS:  # (a fixed order, so a seed draws the same walker)
            if f in params_error:
                hw = _nonneg(f"params_error['{f}']", params_error[f], "m")
                for end in (-hw, hw):
                    try:
                        nominal.replace(**{f: getattr(nominal, f) + end})
                    except ParameterError as err:
                        raise ValueError(f"params_error['{f}'] = {hw!r} m draws walkers "
                                         f"outside the valid range: {err}") from None
                if hw > 0:
                    widths[f] = hw
    slope = _nonneg("slope_error", slope_error, "rad")
    if not (slope_range[0] - slope > -slope_limit and slope_range[1] + slope < slope_limit):
        raise ValueError(f"slope_error = {slope_error!r} rad takes the true slope of "
                         f"slope_range {slope_range} outside (-{slope_limit}, {slope_limit}) rad")
    return WalkerErrors(MappingProxyType(widths), slope)


@dataclass(frozen=True)
class Servo:
    """The pins' servo (module docstring). ``rate``: the fastest a pin's height changes
    [m/s], None for no bound; ``error``: standard deviation [m] of the height reached
    about the height commanded."""

    rate: float | None
    error: float

    def reach(self, previous: FootHeights, command: FootHeights, dt: float,
              ranges: tuple[tuple[float, float], tuple[float, float]],
              rng: np.random.Generator) -> FootHeights:
        """The heights [m] the landing foot's pins reach: per pin, the ``command`` plus a
        Gaussian error of std ``error`` (clipped to the pin's range in ``ranges``, (toe,
        arch) [m]), then moved from the foot's ``previous`` height by at most ``rate *
        dt`` (``dt`` [s] the time from the decision to the landing). A retracted pin
        (None) is left as commanded. Draws only where ``error`` > 0."""
        out = []
        for prev, cmd, (lo, hi) in zip(previous, command, ranges, strict=True):
            if cmd is None or prev is None:
                out.append(cmd)
                continue
            h = cmd
            if self.error > 0:
                h = min(max(h + self.error * float(rng.normal()), lo), hi)
            if self.rate is not None:
                step = self.rate * max(dt, 0.0)
                h = min(max(h, prev - step), prev + step)
            out.append(h)
        return FootHeights(*out)


def servo(servo_rate, servo_error) -> Servo:
    """The checked :class:`Servo`: ``servo_rate`` None or > 0 [m/s], ``servo_error`` >= 0
    [m]."""
    rate = None
    if servo_rate is not None:
        rate = _nonneg("servo_rate", servo_rate, "m/s")
        if not rate > 0:
            raise ValueError(f"servo_rate must be > 0 m/s or None (no bound), got "
                             f"{servo_rate!r}")
    return Servo(rate, _nonneg("servo_error", servo_error, "m"))


@dataclass(frozen=True, eq=False)
class Sensors:
    """The sensors (module docstring). ``noise`` (6,): standard deviation of each state
    entry's noise, in its unit (rad, rad/s; for ``observation="sensed"`` the sensors'
    readings); ``delay``: whole decisions between a reading and its observation."""

    noise: np.ndarray
    delay: int

    @property
    def has_noise(self) -> bool:
        return bool(np.any(self.noise > 0))

    def draw(self, rng: np.random.Generator) -> np.ndarray | None:
        """One reading's noise (6,) [rad, rad/s], None (no draw) without noise."""
        return rng.normal(0.0, 1.0, size=6) * self.noise if self.has_noise else None


def sensors(sensor_noise, sensor_delay, idx: np.ndarray, planar: bool) -> Sensors:
    """The checked :class:`Sensors`: ``sensor_noise`` a scalar or one value per observed
    state entry (6, or 4 planar ones), each >= 0 [rad, rad/s]; ``sensor_delay`` a whole
    number of decisions >= 0."""
    try:
        noise = np.asarray(sensor_noise, dtype=float)
    except (TypeError, ValueError):
        noise = np.full(1, np.nan)  # (refused just below)
    if noise.ndim == 0:
        noise = np.full(6, float(noise))
    elif planar and noise.shape == (len(idx),):
        full = np.zeros(6)
        full[idx] = noise
        noise = full
    if isinstance(sensor_noise, (bool, np.bool_)) or noise.shape != (6,) \
            or not np.all(np.isfinite(noise)) or np.any(noise < 0):
        raise ValueError(f"sensor_noise must be a scalar >= 0 or {len(idx)} values >= 0 "
                         f"(rad, rad/s; one per observed state entry), got {sensor_noise!r}")
    if planar:
        noise[[2, 5]] = 0.0
    if isinstance(sensor_delay, (bool, np.bool_)) or not isinstance(sensor_delay, numbers.Integral) \
            or sensor_delay < 0:
        raise ValueError(f"sensor_delay must be a whole number of decisions >= 0, got "
                         f"{sensor_delay!r}")
    return Sensors(noise, int(sensor_delay))
