"""The hand-tuned launch state and pin heights (found with :mod:`toe_env.bullet.tune`).

The walker geometry that goes with them is the default :class:`WalkerParams` (the
checked-in URDF). ``docs/bullet.md`` gives the measured step counts and the commands
that reproduce them.
"""

from __future__ import annotations

from toe_env.bullet.walker import LaunchState

TUNED_LAUNCH = LaunchState()
"""Launch state of the tuned walk (left foot in stance)."""

TUNED_PINS: tuple[float, float] = (0.005, 0.005)
"""(toe, arch) pin heights [m] of the tuned walk, the same on both feet."""

TUNED_BELT_SPEED: float = 0.3
"""Belt speed [m/s] that keeps the tuned gait near the middle of the belt."""
