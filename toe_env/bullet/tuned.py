"""The tuned launch state, pin heights and initial belt speed: the best candidate of
generation 9 of a :mod:`toe_env.bullet.walk_tuning` run from the earlier search's candidate
C on the belt that moves sideways (docs/bullet.md gives the runs and how it was chosen).

The walker geometry that goes with them is the default :class:`BulletWalkerParams` (the
checked-in URDF), the physics the default :class:`SimParams` (2 ms, 50 iterations), the
treadmill the default :class:`TreadmillParams` (the belt follows the walker along and
across). ``docs/bullet.md`` gives the measured walks from noisy launches and the commands
that reproduce them. Both pins are (nearly) flush with the sole plane: they touch in
nearly every step, and the walk stops within a few steps with them retracted.
"""

from __future__ import annotations

from toe_env.bullet.walker import LaunchState

TUNED_LAUNCH = LaunchState(
    stance="left",
    stance_angle=-0.22483935426616114,
    swing_angle=0.149667728419999,
    swing_knee=0.07964057583440054,
    roll=-0.09843266562138796,
    pitch_rate=0.7725643392401447,
    roll_rate=0.3603579629553484,
    swing_rate=-2.040075278350579,
    swing_knee_rate=0.8721226049434314,
)
"""Launch state of the tuned walk (left foot in stance, in the belt's frame)."""

TUNED_PINS: tuple[float, float] = (0.000805476462836352, 2.8343064006897123e-09)
"""(toe, arch) pin heights [m] of the tuned walk, the same on both feet: the toe pin, 0.8
mm above the sole plane, first touches once the foot has pitched forward 0.016 rad; the
arch pin is flush with the sole plane (3e-9 m), so it touches as soon as the foot rolls
outward (on the 0.44 m runners, a pin 53 mm ahead can be set to touch first at up to
0.120 rad, one 21 mm outside at up to 0.046 rad: :func:`~toe_env.bullet.walk_tuning.pin_height`)."""

TUNED_ANGLES: tuple[float, float] = (0.0161986811971489, 1.3751535592881892e-07)
"""Foot angles [rad] (forward pitch for the toe pin, outward roll for the arch pin) at which
the pins of :data:`TUNED_PINS` first touch the belt: the coordinates the tuning searches in."""

TUNED_BELT_SPEED: float = 0.2885874772925847
"""Initial belt speed [m/s]; under the belt-speed law it then follows the walker."""
