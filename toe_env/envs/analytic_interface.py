"""The analytic env's interface: the action's map to pin heights, the observation's form
(absolute, deviation or sensed), the spaces, and the decoding of an observation.

:class:`AnalyticInterface` reads its plant (:class:`~toe_env.envs.analytic_plant.
AnalyticPlant`) and changes nothing in it. The meanings are those of
:class:`~toe_env.envs.toe_walker.ToeWalkerEnv`'s "Action Space" and "Observation Space".
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from toe_env.analytic import STATE_NAMES, FootHeights

from .analytic_config import SLOPE_LIMIT, ToeWalkerConfig, number
from .analytic_plant import AnalyticPlant

#: Unit of each observation entry (``ToeWalkerEnv.observation_structure`` names them).
OBS_UNITS: dict[str, str] = {
    "theta": "rad", "phi": "rad", "alpha": "rad",
    "theta_dot": "rad/s", "phi_dot": "rad/s", "alpha_dot": "rad/s",
    "toe_height": "m", "arch_height": "m", "slope": "rad",
    "leg_pitch": "rad", "hip_angle": "rad", "leg_roll": "rad",
    "leg_pitch_rate": "rad/s", "hip_rate": "rad/s", "leg_roll_rate": "rad/s",
}
# STATE_NAMES (toe_env.analytic.params): the walker state entries in observation order
# (the planar model has no alpha ones); imported above, re-exported for the env module.
#: What a robot's own sensors give in their place (``observation="sensed"``), same order:
#: the stance leg's IMU angles to gravity, the hip encoder, the stance leg's gyro rates and
#: the hip encoder's rate (the planar model has no roll ones).
SENSED_NAMES = ("leg_pitch", "hip_angle", "leg_roll", "leg_pitch_rate", "hip_rate",
                "leg_roll_rate")


def _scaled_height(u: float, base: float, gain: float, lo: float, hi: float) -> float:
    """An action value ``u`` clipped to [-1, 1] and mapped to ``base + gain * u`` [m],
    clipped to the pin's range [lo, hi] [m]."""
    return min(max(base + gain * min(max(u, -1.0), 1.0), lo), hi)


def _shown(h: float | None, r: tuple[float, float]) -> float:
    """A height as observed [m]: a retracted pin (None) shows as the top of its range."""
    return r[1] if h is None else h


class AnalyticInterface:
    """How an agent acts on and observes an :class:`AnalyticPlant` (module docstring).

    Public members: the settings ``action_mode``, ``relative_range`` [m],
    ``observation``, ``state_scale``, ``height_scale``, ``observe_slope``, ``rate_bound``
    [rad/s]; ``action_space``, ``observation_space``, ``observation_structure``;
    ``reference_state`` (the deviation's reference); the maps ``heights_from_action``,
    ``action_for_heights``, ``height_ranges``, ``observe``, ``physical_observation``,
    ``decode`` and ``sensed_state``.
    """

    def __init__(self, config: ToeWalkerConfig, plant: AnalyticPlant):
        c = self.config = config
        self.plant = plant
        self.action_mode, self.relative_range = c.action_mode, c.relative_range
        self.observation, self.observe_slope = c.observation, c.observe_slope
        self.state_scale, self.height_scale = c.state_scale, c.height_scale
        self.rate_bound = c.rate_bound
        self._idx, self._use_arch = c.idx, c.use_arch
        self._toe_range, self._arch_range = c.toe_range, c.arch_range
        self._deviation, self._sensed = c.observation == "deviation", c.observation == "sensed"
        self._reference: np.ndarray | None = None
        # Spaces.
        n_act = 2 if c.use_arch else 1
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        # (sensed: the stance leg's pitch to gravity is theta minus the slope)
        pitch = 0.5 * math.pi + (SLOPE_LIMIT if self._sensed else 0.0)
        state_lo = np.array([-pitch, -math.pi, -0.5 * math.pi,
                             -c.rate_bound, -c.rate_bound, -c.rate_bound])
        lows = list(state_lo[self._idx])
        highs = list(-state_lo[self._idx])
        lows.append(c.toe_range[0])
        highs.append(c.toe_range[1])
        if c.use_arch:
            lows.append(c.arch_range[0])
            highs.append(c.arch_range[1])
        if c.observe_slope:
            lows.append(-SLOPE_LIMIT)
            highs.append(SLOPE_LIMIT)
        low, high = np.array(lows), np.array(highs)
        # Deviation observation: (absolute entry - reference) / scale, the reference being
        # the gait's state, the nominal heights and the middle of the slope range.
        n_state = self._n_state = len(self._idx)
        self._obs_scale = np.full(low.size, c.state_scale)
        self._obs_scale[n_state:n_state + (2 if c.use_arch else 1)] = c.height_scale
        self._obs_ref = np.zeros(low.size)
        self._obs_ref[n_state] = _shown(c.init_heights.toe, c.toe_range)
        if c.use_arch:  # (a retracted pin reads 0)
            self._obs_ref[n_state + 1] = _shown(c.init_heights.arch, c.arch_range)
        if c.observe_slope:
            self._obs_ref[-1] = 0.5 * (c.slope_range[0] + c.slope_range[1])
        abs_low, abs_high = low[:n_state], high[:n_state]
        if self._deviation:
            span = (high - low) / self._obs_scale  # covers any clipped entry's deviation
            low, high = -span, span
        self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                            dtype=np.float32)
        names = [(SENSED_NAMES if self._sensed else STATE_NAMES)[i] for i in self._idx]
        names.append("toe_height")
        if c.use_arch:
            names.append("arch_height")
        if c.observe_slope:
            names.append("slope")
        self.observation_structure: dict[str, slice] = {
            name: slice(i, i + 1) for i, name in enumerate(names)}
        """Observation entry name -> its slice of the observation (units: ``OBS_UNITS``)."""
        self._obs_len = len(names)
        # Per-step constants: the observed state entries' bounds, the action's scaling.
        self._state_low = abs_low.astype(np.float32).astype(np.float64)
        self._state_high = abs_high.astype(np.float32).astype(np.float64)
        self._act_shape = (n_act,)  # the action space's shape
        # Action entry u -> height clip(base + gain * clip(u, -1, 1), range) [m], per pin:
        # absolute: base the middle of the range, gain its half-width; relative: base the
        # nominal height, gain relative_range.
        self._pin_maps = []
        for pin, r in (("toe", c.toe_range), ("arch", c.arch_range)):
            if c.action_mode == "relative" and getattr(c.nominal_heights, pin) is not None:
                base, gain = getattr(c.nominal_heights, pin), c.relative_range
            else:
                base, gain = 0.5 * (r[0] + r[1]), 0.5 * (r[1] - r[0])
            self._pin_maps.append((base, gain, r[0], r[1]))

    # ------------------------------------------------------------------ actions
    def height_ranges(self) -> tuple[tuple[float, float], tuple[float, float] | None]:
        """Physical ranges [m] the action maps to: (toe, arch), arch None without it."""
        return self._toe_range, (self._arch_range if self._use_arch else None)

    def heights_from_action(self, action) -> FootHeights:
        """The swing foot's new heights [m] from an action: each value clipped to [-1, 1]
        and rescaled to its pin's range. Raises ``ValueError`` for a wrong shape, a
        non-real dtype or a non-finite value, before anything changes."""
        a = np.asarray(action)
        if a.shape != self._act_shape or a.dtype.kind not in "fiu":
            raise self._action_error(a)
        vals = [float(v) for v in a.tolist()]  # (Python floats, whatever the dtype)
        if not all(math.isfinite(v) for v in vals):
            raise self._action_error(a)
        toe = None if self.config.toe_out else _scaled_height(vals[0], *self._pin_maps[0])
        arch = None if self.config.arch_out else _scaled_height(vals[1], *self._pin_maps[1])
        return FootHeights(toe, arch)

    def action_for_heights(self, toe: float | None, arch: float | None = None) -> np.ndarray:
        """The action (float32, the action space's shape) that sets ``toe`` (and ``arch``)
        [m] on the next landing foot under this ``action_mode``: the inverse of the
        action's map, clipped to [-1, 1] (heights beyond the action's reach give its
        nearest end). ``None`` means the top of the pin's range."""
        vals = []
        # (the arch's map is there even when the action has no arch entry)
        for h, (base, gain, _lo, hi) in zip((toe, arch)[:self._act_shape[0]], self._pin_maps,
                                            strict=False):
            h = hi if h is None else number("height", h, "m")
            vals.append((h - base) / gain)
        return np.clip(np.asarray(vals, dtype=np.float32), -1.0, 1.0)

    def _action_error(self, a: np.ndarray) -> ValueError:
        if a.shape != self._act_shape:
            names = "toe, arch" if self._use_arch else "toe"
            return ValueError(f"action must have shape {self._act_shape} ({names}), "
                              f"got shape {a.shape}")
        if a.dtype.kind not in "fiu":
            return ValueError(f"action must be real numbers (a float or integer array), "
                              f"got dtype {a.dtype}")
        return ValueError(f"action must be finite real numbers, got {a.tolist()}")

    # ------------------------------------------------------------------ observations
    @property
    def reference_state(self) -> np.ndarray | None:
        """With ``observation="deviation"``, the episode's gait (6,) the deviation is
        measured from: its post-strike state [rad, rad/s] (its mid-stance state with
        ``decision="mid_stance"``); None with the other observations."""
        return None if self._reference is None else self._reference.copy()

    def start_episode(self) -> None:
        """With ``observation="deviation"``: take the plant's gait at the decision point
        (:meth:`AnalyticPlant.gait_at_decision`) as the episode's reference;
        ``ValueError`` if there is none (the deviation would be undefined)."""
        if not self._deviation:
            return
        ref = self.plant.gait_at_decision()
        if ref is None:
            raise ValueError(f"observation='deviation': no gait of {self.plant.params} on "
                             f"{self.plant.nominal_heights} at slope {self.plant.slope!r} rad "
                             "to measure the deviation from; use observation='absolute'")
        self._obs_ref[:self._n_state] = ref[self._idx]
        self._reference = ref

    def observe(self) -> tuple[np.ndarray, bool]:
        """The observation of the plant's ``reading`` (its decision state with the stance
        heights as commanded, the slope and the sensors' noise, ``sensor_delay`` decisions
        ago; without the robustness settings, the decision state now); always finite: the
        plant never keeps a non-finite state."""
        r = self.plant.reading
        return self.encode(r.state, r.heights, r.slope, r.gravity_slope, r.noise), True

    def encode(self, state: np.ndarray, heights: FootHeights, slope: float,
               gravity_slope: float | None = None,
               noise: np.ndarray | None = None) -> np.ndarray:
        """The observation (float32) of a finite state (6,), stance heights and slope: the
        observed state entries (sensed: :meth:`sensed_state` on ``gravity_slope``, the
        true slope, default ``slope``), plus ``noise`` (6,) [rad, rad/s] if given, clipped
        to their bounds, the heights (a retracted pin shows as the top of its range) and
        the slope; with ``observation="deviation"``, each minus its reference over its
        scale."""
        obs = np.empty(self._obs_len)
        n = self._n_state
        if self._sensed:
            state = self.sensed_state(state, slope if gravity_slope is None else gravity_slope)
        if noise is not None:
            state = state + noise
        obs[:n] = np.minimum(np.maximum(state[self._idx], self._state_low), self._state_high)
        obs[n] = _shown(heights.toe, self._toe_range)
        if self._use_arch:
            obs[n + 1] = _shown(heights.arch, self._arch_range)
        if self.observe_slope:
            obs[-1] = slope
        if self._deviation:
            obs -= self._obs_ref
            obs /= self._obs_scale
        return obs.astype(np.float32)

    def sensed_state(self, state, slope: float | None = None) -> np.ndarray:
        """What the robot's sensors read (6,) for a walker state (6,) [rad, rad/s] on
        ``slope`` [rad] (default the plant's), in :data:`SENSED_NAMES` order:

        - ``leg_pitch`` [rad]: the stance leg's axis (foot to hip) to the vertical, in the
          sagittal plane, + = hip uphill of the foot: ``atan2(-d_x, d_z)`` of the axis ``d``
          in the world frame; planar: ``theta - slope``.
        - ``hip_angle`` [rad]: ``phi``, the angle between the legs (hip encoder).
        - ``leg_roll`` [rad]: the leg axis out of the sagittal plane, + = hip to the side of
          the stance foot: ``asin(d_y) = asin(sin(alpha) cos(theta))``.
        - ``leg_pitch_rate``, ``hip_rate``, ``leg_roll_rate`` [rad/s]: ``theta_dot`` (the
          stance leg's gyro about its axle), ``phi_dot`` (hip encoder), ``alpha_dot``.
        """
        th, ph, al = float(state[0]), float(state[1]), float(state[2])
        g = self.plant.slope if slope is None else slope
        dx, dy, dz = -math.sin(th), math.sin(al) * math.cos(th), math.cos(al) * math.cos(th)
        # (slope frame -> world frame: a rotation by the slope about the lateral axis)
        wx = dx * math.cos(g) + dz * math.sin(g)
        wz = -dx * math.sin(g) + dz * math.cos(g)
        return np.array([math.atan2(-wx, wz), ph, math.asin(max(-1.0, min(1.0, dy))),
                         state[3], state[4], state[5]], dtype=float)

    def physical_observation(self, obs) -> np.ndarray:
        """An observation in absolute units (float64, the same entries,
        ``observation_structure`` and ``OBS_UNITS``): the inverse of the deviation form's
        scaling (about the current episode's reference), a copy of an absolute one."""
        o = np.asarray(obs, dtype=float).reshape(-1)
        if o.shape != (self._obs_len,):
            raise ValueError(f"obs must have {self._obs_len} entries, got shape {o.shape}")
        return o * self._obs_scale + self._obs_ref if self._deviation else o.copy()

    def decode(self, obs, slope: float | None = None) -> tuple[np.ndarray, FootHeights, float]:
        """(state (6,) [rad, rad/s], stance heights [m], slope [rad]) that an observation
        shows: :meth:`physical_observation`, then (sensed) the inverse of
        :meth:`sensed_state` on ``slope`` [rad] (default: the observed slope; without
        ``observe_slope`` the plant's), which is also the slope returned (one who knows
        the true slope, ``plant.true_slope``, passes it). The planar model's roll entries
        are 0; a retracted pin's height is None. Exact up to float32, the observation's
        clipping and (with ``slope_error``) the slope's error."""
        o = self.physical_observation(obs)
        st = self.observation_structure
        if slope is None:
            slope = float(o[st["slope"]][0]) if self.observe_slope else self.plant.slope
        state = np.zeros(6)
        state[self._idx] = o[:self._n_state]
        if self._sensed:  # (leg_pitch, leg_roll) -> (theta, alpha), through the leg's axis
            p, r = state[0], state[2]
            wx, dy, wz = -math.cos(r) * math.sin(p), math.sin(r), math.cos(r) * math.cos(p)
            dx = wx * math.cos(slope) - wz * math.sin(slope)
            dz = wx * math.sin(slope) + wz * math.cos(slope)
            state[0] = -math.asin(max(-1.0, min(1.0, dx)))
            state[2] = math.atan2(dy, dz) if not self.config.planar else 0.0
        toe = None if self.config.toe_out else float(o[st["toe_height"]][0])
        arch = None if self.config.arch_out else float(o[st["arch_height"]][0])
        return state, FootHeights(toe=toe, arch=arch), slope
