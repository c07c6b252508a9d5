"""The tuned launch state, pin heights and initial belt speed (the final CMA-ES mean of
:mod:`toe_env.bullet.walk_tuning`, docs/bullet.md gives the runs).

The walker geometry that goes with them is the default :class:`BulletWalkerParams` (the
checked-in URDF), the physics the default :class:`SimParams` (2 ms, 50 iterations).
``docs/bullet.md`` gives the measured walks from noisy launches and the commands that
reproduce them. Some values sit on the search box's bounds (the weights' lateral
distance 0.12 m, the thigh and shank masses at their 0.01 kg minimum, the runners 10 mm
apart).
"""

from __future__ import annotations

from toe_env.bullet.walker import LaunchState

TUNED_LAUNCH = LaunchState(
    stance="left",
    stance_angle=-0.22607050559735667,
    swing_angle=0.14118411055455113,
    swing_knee=0.03833176474434147,
    roll=-0.1327098571486902,
    pitch_rate=1.022027395102162,
    roll_rate=0.6713182451798385,
    swing_rate=-2.020475569895392,
    swing_knee_rate=0.9019096964329416,
)
"""Launch state of the tuned walk (left foot in stance, in the belt's frame)."""

TUNED_PINS: tuple[float, float] = (0.0010216784351516628, 0.0)
"""(toe, arch) pin heights [m] of the tuned walk, the same on both feet: the toe pin, 1.0
mm above the sole plane, first touches once the foot has pitched forward 0.023 rad; the
arch pin is flush with the sole plane, so it touches as soon as the foot rolls outward
(on the 0.42 m runners, a pin 50 mm ahead can be set to touch first at up to 0.119 rad,
one 20 mm outside at up to 0.047 rad: :func:`~toe_env.bullet.walk_tuning.pin_height`)."""

TUNED_ANGLES: tuple[float, float] = (0.022582569835890368, 0.0)
"""Foot angles [rad] (forward pitch for the toe pin, outward roll for the arch pin) at which
the pins of :data:`TUNED_PINS` first touch the belt: the coordinates the tuning searches in.
(The search that found the walk asked for 0.214 and 0.218 rad, past what these pins can
reach on this foot; its mapping then gave the heights above, which touch at these
smaller angles.)"""

TUNED_BELT_SPEED: float = 0.3175929299094158
"""Initial belt speed [m/s]; under the belt-speed law it then follows the walker."""
