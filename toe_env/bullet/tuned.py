"""The tuned launch state, pin heights and initial belt speed (the final CMA-ES mean of
:mod:`toe_env.bullet.walk_tuning`, docs/bullet.md gives the runs).

The walker geometry that goes with them is the default :class:`BulletWalkerParams` (the
checked-in URDF), the physics the default :class:`SimParams` (2 ms, 50 iterations).
``docs/bullet.md`` gives the measured walks from noisy launches and the commands that
reproduce them. Several values sit on the search box's bounds (stance_angle, roll,
belt speed): the search would have gone further.
"""

from __future__ import annotations

from toe_env.bullet.walker import LaunchState

TUNED_LAUNCH = LaunchState(
    stance="left",
    stance_angle=-0.3,
    swing_angle=0.06599101235065627,
    swing_knee=0.044471493191198225,
    roll=-0.12,
    pitch_rate=0.8684515686442233,
    roll_rate=1.1114436638780765,
    swing_rate=-0.2743082965431456,
    swing_knee_rate=1.0313783069861877,
)
"""Launch state of the tuned walk (left foot in stance, in the belt's frame)."""

TUNED_PINS: tuple[float, float] = (0.0035021118620942593, 0.0)
"""(toe, arch) pin heights [m] of the tuned walk, the same on both feet: the toe pin
touches once the foot has pitched forward about 0.23 rad; the arch pin is fully down
(flush with the sole plane: it touches once the foot has rolled outward about 0.13 rad)."""

TUNED_ANGLES: tuple[float, float] = (0.23453779632446134, 0.2059224730624598)
"""Foot angles [rad] (pitch for the toe pin, outward roll for the arch pin) at which the
pins of :data:`TUNED_PINS` touch the belt: the coordinates the tuning searches in."""

TUNED_BELT_SPEED: float = 0.5
"""Initial belt speed [m/s]; under the belt-speed law it then follows the walker."""
