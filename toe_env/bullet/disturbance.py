"""Disturbances of a treadmill walk at a heel strike: hip pushes, belt-speed surges and
incline steps, for finding where per-swing pin heights matter.

Each is applied to the world right after a strike (between two walking steps), so the
stance just begun meets it with the pins chosen before; the swing foot's pins, set at
that same decision, land at the next strike.

- ``push_x`` / ``push_y``: add ``dv`` [m/s] to the hip link's velocity along x (forward,
  downhill) or y (to the walker's left); every link moves with its joints' rates, so the
  push acts on the hip (where nearly all the mass is: the axle and its weights).
- ``belt``: change the belt's speed along x by ``dv`` [m/s] at once (a surge of the
  motor; the belt-speed law then goes on from the new speed). + moves the surface faster
  backwards, which carries the stance foot back under the walker.
- ``slope``: set the incline to ``deg`` [deg] (gravity tilts at once).

No Gymnasium here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toe_env.bullet.walk import TreadmillWalk

KINDS = ("push_x", "push_y", "belt", "slope")


def push_hip(walk: TreadmillWalk, dvx: float = 0.0, dvy: float = 0.0) -> None:
    """Add (dvx, dvy) [m/s] to the hip link's linear velocity."""
    c = walk.sim.client
    uid = walk.walker.uid
    lin, ang = walk.sim.get_base_velocity(uid)
    c.resetBaseVelocity(uid, [lin[0] + dvx, lin[1] + dvy, lin[2]], list(ang))


def surge_belt(walk: TreadmillWalk, dv: float) -> None:
    """Change the belt's speed along x by ``dv`` [m/s] at once (motor target and joint
    velocity)."""
    a = walk.treadmill.along
    q = walk.sim.client.getJointState(a.uid, a.joint)[0]
    a.set_speed(a.speed + dv)
    walk.sim.client.resetJointState(a.uid, a.joint, q, -a.speed)


@dataclass(frozen=True)
class DisturbanceLaw:
    """At each strike, with probability ``prob``, a disturbance of ``kind`` whose size is
    ``size`` times a standard normal draw (``push_x``, ``push_y``, ``belt``: [m/s]) or, for
    ``slope``, an incline of ``base_slope + size * z`` [deg], held until the next one.
    ``bias`` [m/s or deg] is added to each draw (e.g. only backward pushes)."""

    kind: str
    size: float
    prob: float = 1.0
    bias: float = 0.0
    base_slope: float = 5.5

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"disturbance kind must be one of {KINDS}, got {self.kind!r}")
        for name in ("size", "prob", "bias", "base_slope"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"DisturbanceLaw.{name} must be a finite number, got {v!r}")
        if not 0.0 <= self.prob <= 1.0 or self.size < 0:
            raise ValueError(f"prob must be in [0, 1] and size >= 0, got {self.prob}, {self.size}")

    def draw(self, rng: np.random.Generator) -> float | None:
        """One strike's disturbance (None: none this strike); always two draws."""
        u, z = rng.random(), rng.standard_normal()
        return None if u >= self.prob else self.bias + self.size * float(z)

    def apply(self, walk: TreadmillWalk, value: float) -> None:
        if self.kind == "push_x":
            push_hip(walk, dvx=value)
        elif self.kind == "push_y":
            push_hip(walk, dvy=value)
        elif self.kind == "belt":
            surge_belt(walk, value)
        else:
            walk.sim.set_slope(min(max(self.base_slope + value, -5.0), 15.0))
