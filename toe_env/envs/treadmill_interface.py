"""The treadmill env's interface: the action's map to pin heights, the observation (23
named entries, finite bounds), the spaces and the decoding of an observation.

:class:`TreadmillInterface` reads its plant (:class:`~toe_env.envs.treadmill_plant.
TreadmillPlant`) and changes nothing in it. The meanings are those of
:class:`~toe_env.envs.treadmill_walker.TreadmillWalkerEnv`'s "Action Space" and
"Observation Space".
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from .treadmill_config import NOMINAL_PINS, SLOPE_RANGE_DEG, number
from .treadmill_plant import TreadmillPlant

OBS_NAMES: tuple[str, ...] = (
    "roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate",
    "vx", "vy", "vz",
    "left_hip", "right_hip", "left_knee", "right_knee",
    "left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate",
    "stance_toe", "stance_arch", "swing_toe", "swing_arch",
    "stance_side", "slope",
)
"""Names of the observation's entries, in order (see the env class docstring's table)."""

OBS_UNITS: dict[str, str] = {
    **dict.fromkeys(("roll", "pitch", "yaw"), "rad"),
    **dict.fromkeys(("roll_rate", "pitch_rate", "yaw_rate"), "rad/s"),
    **dict.fromkeys(("vx", "vy", "vz"), "m/s"),
    **dict.fromkeys(("left_hip", "right_hip", "left_knee", "right_knee"), "rad"),
    **dict.fromkeys(("left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate"),
                    "rad/s"),
    **dict.fromkeys(("stance_toe", "stance_arch", "swing_toe", "swing_arch"), "m"),
    "stance_side": "-",
    "slope": "rad",
}
"""Unit of each observation entry, by name."""

#: The entries of the walker's state in the observation (body, velocities, joints).
STATE_ENTRIES = slice(0, 17)


class TreadmillInterface:
    """How an agent acts on and observes a :class:`TreadmillPlant` (module docstring).

    Public members: ``action_space``, ``observation_space``, ``observation_structure``;
    the maps ``heights_from_action``, ``action_for_heights``, ``height_ranges``,
    ``observe`` and ``decode``.
    """

    def __init__(self, plant: TreadmillPlant):
        self.plant = plant
        p = plant.walk.params
        self._travel = np.array(plant.travel)
        lo_deg, hi_deg = SLOPE_RANGE_DEG
        high = np.array([math.pi] * 3 + [50.0] * 3 + [10.0] * 3 + [p.hip_range] * 2
                        + [p.knee_max_flex] * 2 + [100.0] * 4 + [p.toe_travel, p.arch_travel] * 2
                        + [1.0, math.radians(hi_deg)], dtype=np.float32)
        low = -high.copy()
        low[11:13] = 0.0
        low[17:21] = 0.0
        low[22] = math.radians(lo_deg)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        #: The action's form (``"absolute"`` or ``"relative"``) and a relative action's
        #: step per unit [m] (the env's "Action Space").
        self.action_mode = plant.config.action_mode
        self.relative_range = plant.config.relative_range
        self.observation_structure: dict[str, slice] = {
            name: slice(i, i + 1) for i, name in enumerate(OBS_NAMES)}
        """Which slice of the observation is which entry of :data:`OBS_NAMES` (units in
        :data:`OBS_UNITS`)."""

    # ---- actions ---------------------------------------------------------------------
    def height_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Physical ranges [m] the action maps to: the toe and arch pins' travel."""
        return (0.0, float(self._travel[0])), (0.0, float(self._travel[1]))

    def heights_from_action(self, action) -> np.ndarray:
        """The action checked (``ValueError``), clipped to [-1, 1] and mapped to pin
        heights (toe, arch) [m]: absolute, linearly onto the travel; relative,
        ``NOMINAL_PINS + a * relative_range`` clipped to the travel."""
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (toe pin, arch pin), got shape"
                             f" {a.shape}")
        if a.dtype.kind not in "fiu":
            raise ValueError(f"action must be finite real numbers (a float or int array), got"
                             f" dtype {a.dtype}: {a.tolist()}")
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite real numbers, got {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        if self.action_mode == "relative":
            return np.clip(NOMINAL_PINS + a * self.relative_range, 0.0, self._travel)
        return (a + 1.0) / 2.0 * self._travel

    def action_for_heights(self, toe: float | None, arch: float | None) -> np.ndarray:
        """The action (float32, (2,)) that sets ``toe`` and ``arch`` [m] on the next
        landing foot under this ``action_mode``: the inverse of the action's map, clipped
        to [-1, 1] (a height beyond a relative action's reach gives its nearest end).
        ``None`` means retracted, the top of the pin's travel."""
        vals = []
        for h, hi, nominal in zip((toe, arch), self._travel, NOMINAL_PINS, strict=True):
            h = float(hi) if h is None else number("height", h, -math.inf, math.inf, "m")
            vals.append((h - nominal) / self.relative_range if self.action_mode == "relative"
                        else 2.0 * h / float(hi) - 1.0)
        return np.clip(np.asarray(vals, dtype=np.float32), -1.0, 1.0)

    # ---- observations ----------------------------------------------------------------
    def start_episode(self) -> None:
        """(Nothing refers to the episode here.)"""

    def observe(self) -> tuple[np.ndarray, bool]:
        """The observation, and whether the physics gave only finite values (a
        non-finite entry reads 0; the env ends the episode as a fall)."""
        w = self.plant.walk
        ang, rates = w.body_angles()
        _, _, lin, _ = w.hip_state()
        vrel = lin - np.array(w.treadmill.surface_velocity())
        q, qd = w.joint_states()
        pins = w.pin_heights()
        side = 1.0 if w.stance == "left" else -1.0
        obs = np.concatenate([ang, rates, vrel, q, qd, pins, [side, self.plant.slope]])
        finite = bool(np.all(np.isfinite(obs)))
        if not finite:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        obs = np.clip(obs, self.observation_space.low, self.observation_space.high)
        return obs.astype(np.float32), finite

    def decode(self, obs) -> tuple[np.ndarray, tuple[float, float], float]:
        """(state (17,): the entries 0-16 of :data:`OBS_NAMES`, body angles and rates,
        hip velocity, joints; stance heights (toe, arch) [m]; slope [rad]) that an
        observation shows (float64; exact up to float32 and the clipping)."""
        o = np.asarray(obs, dtype=float).reshape(-1)
        if o.shape != (len(OBS_NAMES),):
            raise ValueError(f"obs must have {len(OBS_NAMES)} entries, got shape {o.shape}")
        st = self.observation_structure
        heights = (float(o[st["stance_toe"]][0]), float(o[st["stance_arch"]][0]))
        return o[STATE_ENTRIES].copy(), heights, float(o[st["slope"]][0])
