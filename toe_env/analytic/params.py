"""Parameters and named state of the analytic walker (``docs/model.md``).

Every quantity is in SI units: metres, kilograms, seconds, radians.

Frame (slope frame): x down the slope (the walking direction), y lateral, z normal to
the slope; gravity is ``g * (sin(gamma), 0, -cos(gamma))``.

State ``(theta, phi, alpha, theta_dot, phi_dot, alpha_dot)``:

- ``theta`` [rad]: stance-leg angle from the slope normal; positive with the hip uphill
  (behind) the stance foot, so a forward step runs with ``theta_dot < 0``.
- ``phi`` [rad]: angle between stance and swing leg; the swing leg's own angle is
  ``theta - phi``.
- ``alpha`` [rad]: roll of the stance leg-and-foot (and with it the hip axle) about the
  x axis through the stance foot; positive rolls the hip outward over the stance foot.

Coordinates are mirrored (y -> -y) at every heel strike, so the stance foot is always on
the +y side of the hip and the same equations serve every step.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from toe_env.errors import ParameterError

STATE_NAMES = ("theta", "phi", "alpha", "theta_dot", "phi_dot", "alpha_dot")
STATE_UNITS = ("rad", "rad", "rad", "rad/s", "rad/s", "rad/s")

#: The seed paper's initial state (section IV): a heel-strike configuration with
#: theta = pi/6, phi = pi/3 and the velocities the paper chose for flat ground.
PAPER_INITIAL_STATE = (math.pi / 6.0, math.pi / 3.0, 0.0, -1.79, -1.79, 1.1)

#: The paper's slope for Fig. 8-9 [rad] (1.5 degrees).
PAPER_SLOPE = math.radians(1.5)


def toe_height_from_lsx(l: float, l_fx: float, l_sx: float) -> float:
    """Toe height that gives the paper's hip-to-toe-tip length ``l_sx``.

    The toe tip sits at ``(sqrt(l_fx**2 - h**2), 0, h)`` in the foot frame, so
    ``l_sx**2 = l**2 + l_fx**2 - 2*l*h``. The paper's ``l_sx = 1.011`` m gives
    ``h = 0.008939...`` m for ``l = 1``, ``l_fx = 0.2``.
    """
    return (l * l + l_fx * l_fx - l_sx * l_sx) / (2.0 * l)


#: The paper's toe: l_sx = 1.011 m with l = 1 m, l_fx = 0.2 m.
PAPER_TOE_HEIGHT = toe_height_from_lsx(1.0, 0.2, 1.011)


_HALF_PI = 0.5 * math.pi


def _check_range(name: str, value: float, low: float, high: float, unit: str,
                 low_open: bool = False) -> None:
    if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool):
        raise ParameterError(f"{name} must be a real number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    bad_low = value <= low if low_open else value < low
    if bad_low or value > high:
        bracket = "(" if low_open else "["
        raise ParameterError(
            f"{name} = {value!r} {unit} is outside its valid range {bracket}{low}, {high}] {unit}"
        )


@dataclass(frozen=True)
class AnalyticWalkerParams:
    """Physical parameters of the 3D point-mass walker with toe and lateral arch.

    Defaults are the seed paper's (section IV) and ``docs/model.md``'s. Every field is
    checked by :meth:`validate` (called on construction): NaN, infinities and values
    outside the documented range raise :class:`ParameterError`.
    """

    l: float = 1.0
    """Leg length, heel to hip [m]; valid (0, 10]."""
    k: float = 0.5
    """Half the hip width [m]; valid [0, 5]. ``k = 0`` with ``planar=True`` is Garcia's model."""
    l_fx: float = 0.2
    """Toe length, heel to toe tip [m]; valid (0, 1]."""
    w: float = 0.1
    """Lateral offset of the arch pin from the foot point, on the outer side [m]; valid (0, 1].
    The paper leaves the arch for future work; 0.1 l is this project's documented assumption."""
    m_h: float = 1.0
    """Hip point mass [kg]; valid (0, 1000]. The swing-foot masses are taken to zero."""
    g: float = 9.8
    """Gravitational acceleration [m/s^2]; valid (0, 100]."""
    planar: bool = False
    """Sagittal limit: roll held at zero (alpha = alpha_dot = 0)."""

    # Event and fall settings (part of the model, so they live here too).
    hip_height_min_frac: float = 0.5
    """Fall when the hip height drops below this fraction of l [-]; valid (0, 1)."""
    theta_margin: float = 0.1
    """Fall when |theta| exceeds pi/2 - theta_margin [rad]; valid (0, pi/2)."""
    alpha_max: float = math.radians(45.0)
    """Fall when |alpha| exceeds this roll [rad]; valid (0, pi/2)."""
    max_step_time: float = 4.0
    """Fall when no heel strike comes within this time of the last one [s]; valid (0, 60]."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`ParameterError` naming the first bad field."""
        _check_range("l", self.l, 0.0, 10.0, "m", low_open=True)
        _check_range("k", self.k, 0.0, 5.0, "m")
        _check_range("l_fx", self.l_fx, 0.0, 1.0, "m", low_open=True)
        _check_range("w", self.w, 0.0, 1.0, "m", low_open=True)
        _check_range("m_h", self.m_h, 0.0, 1000.0, "kg", low_open=True)
        _check_range("g", self.g, 0.0, 100.0, "m/s^2", low_open=True)
        _check_range("hip_height_min_frac", self.hip_height_min_frac, 0.0, 0.999, "-", low_open=True)
        _check_range("theta_margin", self.theta_margin, 0.0, math.pi / 2, "rad", low_open=True)
        _check_range("alpha_max", self.alpha_max, 0.0, math.pi / 2, "rad", low_open=True)
        _check_range("max_step_time", self.max_step_time, 0.0, 60.0, "s", low_open=True)
        if not isinstance(self.planar, (bool, np.bool_)):
            raise ParameterError(f"planar must be a bool, got {self.planar!r}")

    def replace(self, **changes) -> AnalyticWalkerParams:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def planar_garcia(cls, **changes) -> AnalyticWalkerParams:
        """Garcia et al. 1998's simplest walker: k = 0, no roll."""
        return cls(**{"k": 0.0, "planar": True, **changes})

    def toe_height_range(self) -> tuple[float, float]:
        """Physical range of the toe height the action maps to [m]: 0 to 0.3 l_fx, so the
        toe touches from mid-stance up to a forward pitch of asin(0.3) = 17.5 deg, beyond
        the stance angles of the usual gaits (higher toes act as retracted)."""
        return (0.0, 0.3 * self.l_fx)

    def arch_height_range(self) -> tuple[float, float]:
        """Physical range of the arch height the action maps to [m]."""
        return (0.0, 0.5 * self.w)


class FootHeights(NamedTuple):
    """Toe and arch heights of one foot [m]; ``None`` means retracted (never touches).

    ``toe``: height of the toe tip above the sole's contact plane with the leg upright;
    valid [0, l_fx). ``arch``: height of the arch pin tip above the contact plane with
    the foot upright; valid [0, 1] m. Immutable; an env makes one per step, hence a named
    tuple (about half the construction cost of a frozen dataclass). Validated against
    the walker's parameters by :meth:`validate` when a step uses it.
    """

    toe: float | None = PAPER_TOE_HEIGHT
    arch: float | None = None

    def validate(self, params: AnalyticWalkerParams) -> None:
        if self.toe is not None:
            _check_range("toe height", self.toe, 0.0, 0.999 * params.l_fx, "m")
        if self.arch is not None:
            _check_range("arch height", self.arch, 0.0, 1.0, "m")


NO_TOE = FootHeights(toe=None, arch=None)
PAPER_TOE = FootHeights(toe=PAPER_TOE_HEIGHT, arch=None)


def validate_state(state, params: AnalyticWalkerParams | None = None) -> np.ndarray:
    """Return ``state`` as a float64 array of shape (6,), or raise naming the problem."""
    arr = np.asarray(state, dtype=float)
    # Fast path for the usual valid state (this runs at every step; plain floats are
    # cheaper here than numpy reductions).
    if arr.shape == (6,):
        th, _, al, _, _, ald = v = arr.tolist()
        if (abs(th) < _HALF_PI and abs(al) < _HALF_PI and all(map(math.isfinite, v))
                and (params is None or not params.planar or (al == 0.0 and ald == 0.0))):
            return arr
    if arr.shape != (6,):
        raise ParameterError(
            f"state must have shape (6,) = {STATE_NAMES}, got shape {arr.shape}"
        )
    bad = [STATE_NAMES[i] for i in range(6) if not math.isfinite(arr[i])]
    if bad:
        raise ParameterError(f"state has non-finite entries: {', '.join(bad)} = "
                                    f"{[float(arr[STATE_NAMES.index(b)]) for b in bad]}")
    if abs(arr[0]) >= math.pi / 2:
        raise ParameterError(f"theta = {arr[0]!r} rad must lie in (-pi/2, pi/2)")
    if abs(arr[2]) >= math.pi / 2:
        raise ParameterError(f"alpha = {arr[2]!r} rad must lie in (-pi/2, pi/2)")
    if params is not None and params.planar and (arr[2] != 0.0 or arr[5] != 0.0):
        raise ParameterError(
            "the planar model holds alpha = alpha_dot = 0; got "
            f"alpha = {arr[2]!r}, alpha_dot = {arr[5]!r}"
        )
    return arr
