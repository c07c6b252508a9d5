"""The hand-tuned launch state and pin heights (found with :mod:`toe_env.bullet.walk_tuning`).

The walker geometry that goes with them is the default :class:`BulletWalkerParams` (the
checked-in URDF). ``docs/bullet.md`` gives the measured step counts and the commands
that reproduce them.
"""

from __future__ import annotations

from toe_env.bullet.walker import LaunchState

TUNED_LAUNCH = LaunchState(
    stance="left",
    stance_angle=-0.2356336242494359,
    swing_angle=0.034488436822618485,
    swing_knee=0.21963634408320107,
    roll=-0.0365575346057084,
    pitch_rate=1.7923579416861983,
    roll_rate=1.289039208212583,
    swing_rate=-0.6968052163281317,
    swing_knee_rate=1.445060521996496,
)
"""Launch state of the tuned walk (left foot in stance, in the belt's frame)."""

TUNED_PINS: tuple[float, float] = (0.004963901091705247, 0.0)
"""(toe, arch) pin heights [m] of the tuned walk, the same on both feet: the toe pin
touches once the foot has pitched forward about 0.21 rad; the arch pin is fully down
(the foot stands flat across its outer edge)."""

TUNED_ANGLES: tuple[float, float] = (0.21, 0.157)
"""Foot angles [rad] (pitch for the toe pin, outward roll for the arch pin) at which the
pins of :data:`TUNED_PINS` touch the belt: the coordinates the tuning searches in."""

TUNED_BELT_SPEED: float = 0.2
"""Initial belt speed [m/s]; with belt matching on, it then follows the walker."""
