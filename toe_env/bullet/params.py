"""Parameters of the PyBullet treadmill walker: one dataclass per part, SI units.

Every field carries its unit, its valid range and, where the paper (section V of the
seed paper) is silent, why the default was chosen. :meth:`validate` rejects NaN and
out-of-range values with a message naming the field and its range, before anything is
built. The URDF files in ``urdf/`` (installed as ``toe_env/urdf/``) are generated from
:class:`BulletWalkerParams` and :class:`TreadmillParams` by :mod:`toe_env.bullet.urdf_gen`.

Frames. The walker is described standing upright on a flat belt: x forward (walking
direction, downhill), y to the walker's left, z up along the slope normal. The slope is
applied by tilting gravity, so the belt frame *is* the world frame of the simulation.

What the paper fixes: about 300 mm tall, 200 mm wide, knees, added weights of 0.45 kg
each, feet made of slightly rounded arch soles along both side edges, a toe pin at the
front and a lateral-arch pin at the outer side edge, a 5.5 deg treadmill. Everything else
here is a documented choice (see ``docs/bullet.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar

from toe_env.errors import ParameterError


def _p(default: Any, unit: str, lo: float | None, hi: float | None, doc: str) -> Any:
    """A dataclass field with unit, valid range [lo, hi] and a description."""
    return field(default=default, metadata={"unit": unit, "range": (lo, hi), "doc": doc})


_V = TypeVar("_V", bound="_Validated")


class _Validated:
    """Mixin: range checks from the field metadata, plus :meth:`describe`."""

    def validate(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            lo, hi = f.metadata.get("range", (None, None))
            if lo is None and hi is None:
                continue
            unit = f.metadata.get("unit", "")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} must be a number in [{lo}, {hi}] {unit},"
                    f" got {value!r}"
                )
            if f.type in (int, "int") and not float(value).is_integer():
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} must be a whole number in [{lo}, {hi}],"
                    f" got {value!r}"
                )
            if not math.isfinite(value) or value < lo or value > hi:
                raise ParameterError(
                    f"{type(self).__name__}.{f.name} = {value!r} is outside its valid range"
                    f" [{lo}, {hi}] {unit}"
                )
        self._check_relations()

    def _check_relations(self) -> None:  # pragma: no cover - overridden
        pass

    def __post_init__(self) -> None:
        self.validate()

    def replace(self: _V, **changes: Any) -> _V:
        """A copy with some fields changed (validated)."""
        this: Any = self  # a dataclass subclass; this base class is not one itself
        return dataclasses.replace(this, **changes)

    @classmethod
    def describe(cls) -> str:
        """A Markdown table of the fields: name, default, unit, range, meaning."""
        rows = ["| name | default | unit | range | meaning |", "|---|---|---|---|---|"]
        for f in fields(cls):  # type: ignore[arg-type]
            lo, hi = f.metadata.get("range", (None, None))
            rows.append(
                f"| `{f.name}` | {f.default} | {f.metadata.get('unit', '')} | [{lo}, {hi}] |"
                f" {f.metadata.get('doc', '')} |"
            )
        return "\n".join(rows)


@dataclass(frozen=True)
class BulletWalkerParams(_Validated):
    """Geometry and masses of the kneed walker (one leg described; the other mirrors it).

    Each leg is thigh -> knee -> shank -> foot. The foot carries two sole runners (the
    paper's "slightly rounded arch soles attached at both side edges"), modelled as
    sphere caps of radius ``sole_radius`` whose lowest points sit ``foot_width`` apart
    laterally, and two pins on prismatic joints along the foot's z axis: the toe pin in
    front, the lateral-arch pin outside the outer runner.
    """

    # --- legs -----------------------------------------------------------------------
    hip_half_width: float = _p(
        0.0643296069325479, "m", 0.02, 0.095,
        "lateral distance from the walker's midline to each leg's axis (the paper gives"
        " 200 mm overall width; the feet and pins take the rest)")
    thigh_length: float = _p(0.13, "m", 0.05, 0.25, "hip axis to knee axis")
    shank_length: float = _p(0.12, "m", 0.05, 0.25, "knee axis to ankle (the foot frame)")
    foot_height: float = _p(
        0.02, "m", 0.005, 0.06, "ankle to the lowest point of the sole runners, leg upright")
    hip_radius: float = _p(0.012, "m", 0.005, 0.03, "radius of the hip axle")
    leg_radius: float = _p(0.01, "m", 0.004, 0.025, "radius of thigh and shank (collision)")
    thigh_mass: float = _p(0.010974154777570294, "kg", 0.01, 1.0, "thigh mass, centre at mid-thigh")
    shank_mass: float = _p(0.015523980541135827, "kg", 0.01, 1.0, "shank mass, centre at mid-shank")
    foot_mass: float = _p(0.05, "kg", 0.005, 0.5, "foot mass, centre at the ankle")
    hip_mass: float = _p(0.10, "kg", 0.01, 2.0, "mass of the hip axle without added weights")
    # --- the paper's added weights (0.45 kg each) ------------------------------------
    weight_mass: float = _p(0.45, "kg", 0.0, 1.0, "mass of each added weight (paper: 0.45 kg)")
    weight_count: int = _p(
        2, "-", 0, 4,
        "number of added weights; the paper does not say. 2 = one per side on the hip"
        " axle (1 = one at the middle, 4 = two per side)")
    weight_on: str = field(
        default="hip",
        metadata={"doc": "where the weights sit: 'hip' (on the axle) or 'thigh' (one per"
                  " thigh, weight_count must be 2)"})
    weight_lateral: float = _p(
        0.1169499384887204, "m", 0.0, 0.15,
        "lateral distance of each weight from the midline (on the hip axle; the paper"
        " does not say where the pink parts sit)")
    weight_drop: float = _p(
        0.06764991398136797, "m", -0.05, 0.15,
        "how far below the hip axis each weight hangs (positive down); it hangs on a"
        " rod fixed to the axle, so it raises roll inertia without a pendulum of its own")
    weight_forward: float = _p(
        0.0, "m", -0.05, 0.05, "forward offset of the weights from the hip axis")
    weight_radius: float = _p(0.02, "m", 0.005, 0.05, "radius of each weight (a sphere)")
    # --- feet ---------------------------------------------------------------------------
    sole_radius: float = _p(
        0.4437151701880832, "m", 0.02, 1.0,
        "radius of the rounded arch soles (sphere caps); 'slightly rounded' in the paper")
    foot_width: float = _p(
        0.014135022964903071, "m", 0.0, 0.12, "lateral distance between the two sole runners of one foot")
    foot_inset: float = _p(
        0.0013235524788714577, "m", -0.05, 0.08,
        "lateral offset of the foot's centre from the leg axis towards the midline")
    foot_forward: float = _p(
        0.00028894725336625106, "m", -0.05, 0.08,
        "forward offset of the runners' lowest point from the leg axis (McGeer's foot"
        " offset)")
    # --- pins ---------------------------------------------------------------------------
    toe_x: float = _p(0.05331434687098642, "m", 0.005, 0.15, "toe pin ahead of the runners' lowest point")
    arch_y: float = _p(
        0.02061086642620752, "m", 0.0, 0.08, "lateral-arch pin outside the outer runner (outward, +)")
    arch_x: float = _p(0.0, "m", -0.05, 0.08, "lateral-arch pin forward of the runners")
    pin_radius: float = _p(0.003, "m", 0.001, 0.01, "radius of each pin's rounded tip")
    pin_mass: float = _p(0.005, "kg", 0.001, 0.05, "mass of each pin")
    toe_travel: float = _p(
        0.02, "m", 0.001, 0.06,
        "toe pin travel: its tip height above the sole plane goes from 0 to this")
    arch_travel: float = _p(0.02, "m", 0.001, 0.06, "arch pin travel, as toe_travel")
    # --- joints ---------------------------------------------------------------------------
    knee_max_flex: float = _p(1.4, "rad", 0.2, 2.5, "knee flexion limit (0 = straight)")
    hip_range: float = _p(1.2, "rad", 0.3, 2.0, "hip joint limit, each way")
    # --- contact ------------------------------------------------------------------------
    sole_friction: float = _p(1.0, "-", 0.0, 3.0, "friction coefficient of soles and pins")
    spinning_friction: float = _p(
        0.0011307395165795942, "m", 0.0, 0.1,
        "torsional friction of soles (a real runner has a small contact patch)")

    def _check_relations(self) -> None:
        if self.weight_on not in ("hip", "thigh"):
            raise ParameterError(
                f"BulletWalkerParams.weight_on must be 'hip' or 'thigh', got {self.weight_on!r}")
        if self.weight_on == "thigh" and self.weight_count not in (0, 2):
            raise ParameterError("BulletWalkerParams: weight_on='thigh' needs weight_count 0 or 2")
        if self.foot_height + self.pin_radius > self.sole_radius * 2:
            raise ParameterError("BulletWalkerParams: foot_height must be < 2 * sole_radius")
        if self.pin_radius * 2 > self.toe_travel + self.foot_height:
            raise ParameterError("BulletWalkerParams: pin_radius too large for the foot height")

    @property
    def leg_length(self) -> float:
        """Hip axis to the sole's lowest point, leg straight [m]."""
        return self.thigh_length + self.shank_length + self.foot_height

    @property
    def height(self) -> float:
        """Overall height standing straight [m] (sole to top of hip axle)."""
        return self.leg_length + self.hip_radius

    @property
    def width(self) -> float:
        """Overall width [m] from the outer tip of one arch pin to the other's."""
        outer = self.hip_half_width - self.foot_inset + self.foot_width / 2 + self.arch_y
        return 2 * (outer + self.pin_radius)

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        per_leg = self.thigh_mass + self.shank_mass + self.foot_mass + 2 * self.pin_mass
        return self.hip_mass + self.weight_count * self.weight_mass + 2 * per_leg


@dataclass(frozen=True)
class TreadmillParams(_Validated):
    """The treadmill: a fixed frame and a belt link on a prismatic joint along x and, with
    ``lateral_follow``, a second one along y (an omnidirectional treadmill).

    The belt surface is the plane z = 0. It moves at the commanded speed under velocity
    control and drags whatever rests on it by friction. It is wrapped back by
    ``2 * wrap_distance`` whenever it has travelled ``wrap_distance`` along an axis: the
    position jumps, its velocity does not, and the surface under the walker stays flat.
    """

    length: float = _p(1.6, "m", 0.3, 20.0, "usable belt length (walker must stay on it)")
    width: float = _p(
        1.0, "m", 0.2, 5.0,
        "belt width (the paper does not say; 1 m, as the walker's heading drifts: on a"
        " 0.6 m belt half the tuned walks from noisy launches left it at the side)")
    thickness: float = _p(0.04, "m", 0.005, 0.2, "belt thickness")
    wrap_distance: float = _p(0.5, "m", 0.05, 5.0, "belt travel between wraps")
    friction: float = _p(1.0, "-", 0.0, 3.0, "friction coefficient of the belt surface")
    belt_mass: float = _p(5.0, "kg", 0.1, 100.0, "belt mass (moved by a velocity motor)")
    max_drive_force: float = _p(
        1.0e4, "N", 1.0, 1.0e6, "force limit of the belt's velocity motor")
    # --- the belt-speed law (belt_mode="match"; see Treadmill.control) ----------------------
    centring_frequency: float = _p(
        0.6, "rad/s", 0.05, 5.0,
        "natural frequency of the walker's position on the belt under the belt-speed law"
        " (an excursion settles in a few seconds, over many steps)")
    centring_damping: float = _p(1.0, "-", 0.1, 5.0, "damping ratio of that position loop")
    velocity_filter_time: float = _p(
        0.3, "s", 0.0, 2.0,
        "time constant of the low-pass filter on the hip's velocity that the law uses (about"
        " one step, so the law sees the walking speed, not the sway within a step)")
    max_acceleration: float = _p(
        0.5, "m/s^2", 0.01, 10.0,
        "bound on the belt's acceleration (a treadmill motor's rate limit; consumer"
        " treadmills accelerate at roughly 0.1-1 m/s^2)")
    max_speed: float = _p(2.0, "m/s", 0.1, 5.0, "bound on the belt's speed under the law")
    control_period: float = _p(0.01, "s", 1e-3, 0.1, "update period of the belt-speed law (100 Hz)")
    lateral_velocity_filter_time: float = _p(
        0.8, "s", 0.0, 5.0,
        "time constant of the low-pass filter on the hip's lateral velocity that the law"
        " uses along y: about a stride (two steps), the period of the lateral sway (0.3 s,"
        " as along x, made the belt follow the sway: the walk tuned before this one swung"
        " +-17 deg against +-3 deg at 0.8 s, docs/bullet.md)")
    lateral_follow: bool = field(
        default=True,
        metadata={"doc": "the belt also moves sideways (an omnidirectional treadmill), its"
                  " lateral speed following the walker's lateral position by the same law and"
                  " bounds as along x (a passive walker has no yaw restoring moment, so its"
                  " heading drifts and on a 1-D belt it walks off the side); False: a 1-D belt"})

    def _check_relations(self) -> None:
        if not isinstance(self.lateral_follow, bool):
            raise ParameterError(
                f"TreadmillParams.lateral_follow must be True or False, got {self.lateral_follow!r}")

    @property
    def box_length(self) -> float:
        """Length of the belt box [m]: usable length plus the wrap margin both ways."""
        return self.length + 2 * self.wrap_distance

    @property
    def box_width(self) -> float:
        """Width of the belt box [m]: the usable width, plus the wrap margin both ways when
        the belt moves sideways."""
        return self.width + 2 * self.wrap_distance if self.lateral_follow else self.width


@dataclass(frozen=True)
class SimParams(_Validated):
    """Physics settings (see docs/bullet.md for why each value)."""

    time_step: float = _p(
        2e-3, "s", 1e-4, 5e-3,
        "physics step; 2 ms with 50 solver iterations is 3 times faster than 1 ms with 150"
        " (PRECISE_SIM); step times, lengths and speeds agree within their spread, held pins"
        " drift more and the walk tuned at 2 ms walks shorter at 1 ms (docs/bullet.md);"
        " 240 Hz (4.2 ms) is too coarse for heel and knee impacts")
    solver_iterations: int = _p(
        50, "-", 10, 1000, "constraint solver iterations per step (150 before, see time_step)")
    gravity: float = _p(9.81, "m/s^2", 0.1, 30.0, "gravitational acceleration")
    slope_deg: float = _p(5.5, "deg", -5.0, 15.0, "treadmill inclination (paper: 5.5 deg)")
    pin_speed: float = _p(
        0.2, "m/s", 0.01, 5.0, "speed of a pin while it moves (its foot in the air)")
    pin_force: float = _p(
        500.0, "N", 1.0, 1e5, "force limit of a pin's position hold")
    knee_lock_force: float = _p(
        200.0, "N m", 1.0, 1e5, "torque limit of the knee latch")
    contact_erp: float = _p(0.2, "-", 0.0, 1.0, "error reduction of contact constraints")

    @property
    def slope(self) -> float:
        """Slope [rad]."""
        return math.radians(self.slope_deg)


PRECISE_SIM = SimParams(time_step=1e-3, solver_iterations=150)
"""The finer settings used before the default moved to 2 ms / 50 iterations: the reference
that ``benchmarks/bench_bullet.py`` compares the default against (speed and gait
statistics side by side)."""
