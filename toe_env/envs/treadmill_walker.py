"""Gymnasium env: the kneed passive walker of the seed paper's section V, in PyBullet.

A thin layer over :class:`toe_env.bullet.walk.TreadmillWalk`; all physics lives in
:mod:`toe_env.bullet`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from toe_env.bullet.params import SimParams, TreadmillParams, BulletWalkerParams
from toe_env.bullet.tuned import TUNED_BELT_SPEED, TUNED_LAUNCH, TUNED_PINS
from toe_env.bullet.walk import TreadmillWalk
from toe_env.bullet.walker import LaunchState

OBS_NAMES: tuple[str, ...] = (
    "roll", "pitch", "yaw", "roll_rate", "pitch_rate", "yaw_rate",
    "vx", "vy", "vz",
    "left_hip", "right_hip", "left_knee", "right_knee",
    "left_hip_rate", "right_hip_rate", "left_knee_rate", "right_knee_rate",
    "stance_toe", "stance_arch", "swing_toe", "swing_arch",
    "stance_side", "slope",
)


class TreadmillWalkerEnv(gym.Env):
    r"""## Description

    The 3D passive dynamic walker with knees of Mizoguchi, Mikami and Hyodo, "Passive sole
    constraining method to stabilize 3D passive dynamic walking", section V: about 300 mm
    tall and 200 mm wide, two legs of thigh and shank, a hip axle carrying two added
    weights of 0.45 kg, feet made of two slightly rounded runners along the side edges,
    a toe pin at the front and a lateral-arch pin at the outer side edge of each foot,
    on a treadmill inclined at 5.5 deg. Hips and knees are passive (the knee latches at
    full extension and is released at the start of the next swing); the pins are the only
    thing set from outside. Their heights act as brakes: a pin touches the belt only once
    the foot has pitched (toe) or rolled outward (arch) far enough, and then the foot
    turns about the pin.

    One env step is one walking step, from one heel strike to the next (detected from
    contacts). The belt really moves and drags the feet by friction; by default its speed
    is matched slowly to the walker's, as an operator keeps a walker in the middle.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the pin heights of the foot that just left the belt
    (the new swing foot), rescaled linearly to the pins' travel. They take effect while
    that foot is in the air and are held from the moment it touches the belt.

    | Num | Action | Min | Max | Unit after rescaling |
    |-----|--------|-----|-----|----------------------|
    | 0 | toe pin height above the sole plane | -1 (0 m) | 1 (``toe_travel``, 0.02 m, retracted) | m |
    | 1 | lateral-arch pin height above the sole plane | -1 (0 m) | 1 (``arch_travel``, 0.02 m, retracted) | m |

    ## Observation Space

    ``Box(low, high, (23,), float32)`` with finite bounds; values are clipped to them
    (and a non-finite value would be replaced by 0, which ends the episode as a fall).
    Frame: the belt's; x down the slope (walking direction), z normal to the belt.

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0 | roll of the hip axle (+: leans to the walker's right) | -pi | pi | rad |
    | 1 | pitch of the body: mean pitch of the two thighs (+: feet behind hip) | -pi | pi | rad |
    | 2 | yaw of the hip axle (heading) | -pi | pi | rad |
    | 3-5 | roll, pitch, yaw rates | -50 | 50 | rad/s |
    | 6-8 | hip velocity relative to the belt surface (x, y, z) | -10 | 10 | m/s |
    | 9-10 | left, right hip joint angle (thigh relative to axle; the axle spins freely, so only their difference is physical) | -hip_range | hip_range | rad |
    | 11-12 | left, right knee flexion | 0 | knee_max_flex | rad |
    | 13-16 | left, right hip rate; left, right knee rate | -100 | 100 | rad/s |
    | 17-18 | stance foot's toe and arch pin heights | 0 | travel | m |
    | 19-20 | swing foot's toe and arch pin heights | 0 | travel | m |
    | 21 | stance foot: +1 left, -1 right | -1 | 1 | - |
    | 22 | slope of the belt | -0.1 | 0.27 | rad |

    ## Rewards

    ``reward="steps"`` (default): 1 per completed step (``reward_step``), 0 on the step
    that ends in a fall. ``reward="speed"``: ``reward_step`` plus
    ``reward_speed = -speed_weight * |speed - target_speed|`` (speed relative to the belt).
    ``info`` holds every part as ``reward_<part>``; they add up to the reward.

    ## Starting State

    The tuned launch state (:data:`toe_env.bullet.tuned.TUNED_LAUNCH`): single support on
    the left foot, rotating rigidly about its contact, pins at the tuned heights, plus
    optional randomisation (``launch_noise``: each rate scaled by ``1 + U(-n, n)``, each
    angle shifted by ``U(-n, n) * 0.05`` rad). ``reset(options=...)`` sets things
    exactly: ``{"launch": LaunchState | dict, "slope_deg": float, "belt_speed": float,
    "pins": (toe, arch) [m] or None for retracted}``.

    ## Episode End

    Terminated (a fall; ``info["fall_reason"]`` says which): a link other than a sole or a
    pin touches the belt, the hip drops below 0.6 leg lengths, the axle rolls more than
    0.7 rad or the legs' mean pitch passes 1.2 rad, the hip leaves the belt (front, back,
    side), or no heel strike within ``max_step_time``. Truncated only by the registered
    ``max_episode_steps`` (50 for ``TreadmillWalker-v0``).

    ## Info

    ``step_time`` [s], ``step_length`` [m] (between footprints, along the belt), ``speed``
    [m/s] (relative to the belt), ``toe_height``/``arch_height`` [m] now on the stance foot,
    ``contacts`` (tuple of str: pins that touched this step), ``fall_reason`` (str or None),
    ``stance`` ("left"/"right"), ``belt_speed`` [m/s], ``scuffs``, ``time`` [s], and the
    ``reward_<part>`` terms.

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | ``render_mode`` | None | "rgb_array" (tiny renderer, camera following the walker) or "human" (GUI) |
    | ``slope_deg`` | 5.5 | belt inclination [deg] |
    | ``belt_speed`` | None | fixed belt speed [m/s]; None: start at the tuned speed and match the walker |
    | ``reward`` | "steps" | "steps" or "speed" |
    | ``target_speed``, ``speed_weight`` | 0.25, 1.0 | for ``reward="speed"`` [m/s], [1/(m/s)] |
    | ``launch``, ``launch_pins`` | tuned | starting state and its pin heights (toe, arch) [m] |
    | ``walker_params``, ``treadmill_params``, ``sim_params`` | defaults | dataclasses of :mod:`toe_env.bullet.params` (or dicts) |
    | ``slope_range_deg`` | 0 | slope drawn from slope_deg + U(-r, r) at reset [deg] |
    | ``belt_speed_range`` | 0 | belt speed drawn from belt_speed + U(-r, r) [m/s] |
    | ``mass_range`` | 0 | added-weight mass scaled by 1 + U(-r, r) |
    | ``friction_range`` | 0 | sole friction scaled by 1 + U(-r, r) |
    | ``launch_noise`` | 0 | launch state randomisation (see Starting State) |
    | ``max_step_time`` | 1.5 | a step longer than this is a fall [s] |
    | ``width``, ``height`` | 320, 240 | rgb_array frame size [px] |

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, slope_deg: float = 5.5,
                 belt_speed: float | None = None, reward: str = "steps",
                 target_speed: float = 0.25, speed_weight: float = 1.0,
                 launch: LaunchState | dict | None = None,
                 launch_pins: tuple[float, float] | None = TUNED_PINS,
                 walker_params: BulletWalkerParams | dict | None = None,
                 treadmill_params: TreadmillParams | dict | None = None,
                 sim_params: SimParams | dict | None = None,
                 slope_range_deg: float = 0.0, belt_speed_range: float = 0.0,
                 mass_range: float = 0.0, friction_range: float = 0.0, launch_noise: float = 0.0,
                 max_step_time: float = 1.5, width: int = 320, height: int = 240):
        self._init_kwargs = dict(locals())
        self._init_kwargs.pop("self")
        self._init_kwargs.pop("__class__", None)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None,"
                             f" got {render_mode!r}")
        if reward not in ("steps", "speed"):
            raise ValueError(f"reward must be 'steps' or 'speed', got {reward!r}")
        for name, v in (("slope_range_deg", slope_range_deg), ("belt_speed_range", belt_speed_range),
                        ("mass_range", mass_range), ("friction_range", friction_range),
                        ("launch_noise", launch_noise)):
            if not math.isfinite(v) or v < 0 or v > (1.0 if name in ("mass_range", "friction_range", "launch_noise") else 10.0):
                raise ValueError(f"{name} = {v!r} is outside its valid range")
        if render_mode == "human" and sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            # PyBullet's GUI ends the whole process when it cannot reach a display.
            raise RuntimeError("render_mode='human' opens the PyBullet GUI and needs a display"
                               " (DISPLAY is not set); use render_mode='rgb_array' instead")
        self.render_mode = render_mode
        self.reward_kind = reward
        self.target_speed = float(target_speed)
        self.speed_weight = float(speed_weight)
        self.slope_deg = float(slope_deg)
        self.belt_speed = None if belt_speed is None else float(belt_speed)
        self.launch = launch if isinstance(launch, LaunchState) else LaunchState(**(launch or {})) if launch else TUNED_LAUNCH
        self.launch_pins = launch_pins
        wp = walker_params if not isinstance(walker_params, dict) else BulletWalkerParams(**walker_params)
        tp = treadmill_params if not isinstance(treadmill_params, dict) else TreadmillParams(**treadmill_params)
        sp = sim_params if not isinstance(sim_params, dict) else SimParams(**sim_params)
        sp = dataclasses.replace(sp or SimParams(), slope_deg=self.slope_deg)
        self.ranges = dict(slope=slope_range_deg, belt=belt_speed_range, mass=mass_range,
                           friction=friction_range, launch=launch_noise)
        self.width, self.height = int(width), int(height)
        self._walk = TreadmillWalk(wp, tp, sp, belt_mode="fixed" if belt_speed is not None else "match",
                                   gui=render_mode == "human", max_step_time=max_step_time)
        p = self._walk.params
        self._travel = np.array([p.toe_travel, p.arch_travel])
        high = np.array([math.pi] * 3 + [50.0] * 3 + [10.0] * 3 + [p.hip_range] * 2
                        + [p.knee_max_flex] * 2 + [100.0] * 4 + [p.toe_travel, p.arch_travel] * 2
                        + [1.0, math.radians(15.0)], dtype=np.float32)
        low = -high.copy()
        low[11:13] = 0.0
        low[17:21] = 0.0
        low[22] = math.radians(-5.0)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._done = False
        self._closed = False

    # ---- helpers --------------------------------------------------------------------
    def _obs(self) -> np.ndarray:
        w = self._walk
        ang, rates = w.body_angles()
        _, _, lin, _ = w.hip_state()
        vrel = lin + np.array([w.treadmill.speed, 0.0, 0.0])
        q, qd = w.joint_states()
        pins = w.pin_heights()
        side = 1.0 if w.stance == "left" else -1.0
        obs = np.concatenate([ang, rates, vrel, q, qd, pins, [side, math.radians(w.sim.slope_deg)]])
        obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        return np.clip(obs, self.observation_space.low, self.observation_space.high).astype(np.float32)

    def _info(self, res=None) -> dict[str, Any]:
        w = self._walk
        toe, arch = w.walker.pin_heights(w.stance)
        info = {
            "step_time": 0.0, "step_length": 0.0, "speed": 0.0,
            "toe_height": float(toe), "arch_height": float(arch),
            "contacts": (), "fall_reason": None, "stance": w.stance,
            "belt_speed": float(w.treadmill.speed), "scuffs": 0, "time": float(w.time),
        }
        if res is not None:
            info.update(step_time=float(res.step_time), step_length=float(res.step_length),
                        speed=float(res.speed), contacts=res.contacts, fall_reason=res.fall_reason,
                        scuffs=int(res.scuffs))
        return info

    def _uniform(self, r: float) -> float:
        return float(self.np_random.uniform(-r, r)) if r > 0 else 0.0

    # ---- Gymnasium API ---------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if self._closed:
            raise RuntimeError("the env is closed")
        options = dict(options or {})
        unknown = set(options) - {"launch", "slope_deg", "belt_speed", "pins"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: launch, slope_deg,"
                             " belt_speed, pins")
        w = self._walk
        # Draw every random number first, in a fixed order, from the env's own generator.
        d_slope = self._uniform(self.ranges["slope"])
        d_belt = self._uniform(self.ranges["belt"])
        k_mass = 1.0 + self._uniform(self.ranges["mass"])
        k_fric = 1.0 + self._uniform(self.ranges["friction"])
        n = self.ranges["launch"]
        noise = self.np_random.uniform(-1.0, 1.0, size=9) * n if n > 0 else np.zeros(9)
        slope = float(options.get("slope_deg", self.slope_deg + d_slope))
        launch = options.get("launch")
        if launch is None:
            base = self.launch
            launch = dataclasses.replace(
                base,
                stance_angle=base.stance_angle + 0.05 * noise[0],
                swing_angle=base.swing_angle + 0.05 * noise[1],
                swing_knee=max(0.0, base.swing_knee + 0.05 * noise[2]),
                roll=base.roll + 0.05 * noise[3],
                pitch_rate=base.pitch_rate * (1 + noise[4]),
                roll_rate=base.roll_rate * (1 + noise[5]),
                swing_rate=base.swing_rate * (1 + noise[6]),
                swing_knee_rate=base.swing_knee_rate * (1 + noise[7]),
            )
        elif isinstance(launch, dict):
            launch = LaunchState(**launch)
        elif not isinstance(launch, LaunchState):
            raise TypeError(f"options['launch'] must be a LaunchState or a dict, got {type(launch).__name__}")
        belt = self.belt_speed if self.belt_speed is not None else TUNED_BELT_SPEED
        belt = float(options.get("belt_speed", belt + d_belt))
        pins = options.get("pins", self.launch_pins)
        w.rebuild()
        w.sim.set_slope(slope)
        if k_mass != 1.0:
            w.walker.set_masses(k_mass)
        if k_fric != 1.0:
            w.walker.set_friction(k_fric)
        w.reset(launch, belt_speed=belt, stance_pins=pins, swing_pins=pins)
        self._done = False
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action):
        if self._closed:
            raise RuntimeError("the env is closed")
        if self._done:
            raise RuntimeError("step() called after the episode ended; call reset()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (toe pin, arch pin), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.clip(a, -1.0, 1.0)
        heights = (a + 1.0) / 2.0 * self._travel
        w = self._walk
        w.command_swing_pins(float(heights[0]), float(heights[1]))
        res = w.step()
        terminated = res.event == "fall"
        obs = self._obs()
        parts = {"reward_step": 0.0 if terminated else 1.0}
        if self.reward_kind == "speed":
            parts["reward_speed"] = 0.0 if terminated else -self.speed_weight * abs(res.speed - self.target_speed)
        reward = float(sum(parts.values()))
        info = self._info(res)
        info.update(parts)
        self._done = terminated
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'"
                            " or 'human' to the constructor")
            return None
        w = self._walk
        pos = w.hip_state()[0]
        target = [float(pos[0]), float(pos[1]), 0.12]
        if self.render_mode == "human":
            w.sim.client.resetDebugVisualizerCamera(0.9, 50.0, -20.0, target)
            return None
        return w.sim.render(target, self.width, self.height)

    def height_ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Physical ranges [m] the action maps to: the toe and arch pins' travel."""
        return (0.0, float(self._travel[0])), (0.0, float(self._travel[1]))

    def close(self):
        if not self._closed:
            self._walk.close()
            self._closed = True

    # ---- pickling: an env pickles as its constructor arguments ---------------------
    def __getstate__(self):
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state):
        self.__init__(**state["init_kwargs"])
