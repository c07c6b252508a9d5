"""The walker on the treadmill as a hybrid system: one call = one walking step.

:class:`TreadmillWalk` joins :class:`~toe_env.bullet.sim.BulletSim`,
:class:`~toe_env.bullet.walker.Walker` and :class:`~toe_env.bullet.treadmill.Treadmill`
and runs the physics from one heel strike to the next. Events are read from contacts
after every physics step:

- *heel strike*: the swing foot (a runner or a pin) touches the belt after it has been in
  the air, at least ``min_step_time`` after the previous strike, ahead of the stance foot.
  Touching behind the stance foot is a *scuff* (counted, not a strike): the foot
  scuffing at mid-swing is allowed, as in Garcia's simplest walker.
- at a strike the legs swap: the old stance leg becomes the swing leg; its knee latch is
  released when its foot leaves the belt (the start of its swing).
- *fall*: a link other than a sole or a pin touches the belt; the hip drops below
  ``hip_min`` of the leg length; the hip axle rolls more than ``max_roll`` or the legs'
  mean pitch passes ``max_pitch``; the hip leaves the belt (front, back, side); or no heel
  strike comes within ``max_step_time``.

Positions "in the belt's frame" are world positions plus the belt's unwrapped travel.
No Gymnasium here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toe_env.bullet.params import BulletWalkerParams, SimParams, TreadmillParams
from toe_env.bullet.sim import BulletSim
from toe_env.bullet.treadmill import Treadmill
from toe_env.bullet.urdf_gen import treadmill_urdf
from toe_env.bullet.walker import SIDE_NAMES, BulletWalker, LaunchState

OTHER = {"left": "right", "right": "left"}

#: The fall codes a step can report (``BulletStepResult.fall_reason``), the envs' shared
#: snake_case vocabulary (``toe_env.envs.vocabulary.FALL_CODES``).
FALL_REASONS: tuple[str, ...] = (
    "body_contact", "hip_low", "body_roll", "body_pitch", "off_belt_front", "off_belt_back",
    "off_belt_side", "no_heel_strike", "non_finite_state",
)

#: The codes of :data:`FALL_REASONS` that end a walk by leaving the belt, checked before
#: the fall thresholds: the walker left the belt while upright.
OFF_BELT_REASONS: tuple[str, ...] = tuple(r for r in FALL_REASONS if r.startswith("off_belt_"))


@dataclass(frozen=True)
class BulletStepResult:
    """What happened during one walking step."""

    event: str
    """'heel_strike' or 'fall'."""
    stance: str
    """Stance side after the step (the side that struck)."""
    step_time: float
    """Time since the previous heel strike (or the launch) [s]."""
    step_length: float
    """Distance between this footprint and the previous one, along the belt [m]."""
    speed: float
    """step_length / step_time: speed relative to the belt [m/s]."""
    contacts: tuple[str, ...]
    """Pins that touched the belt during the step, e.g. ('left_toe_pin',)."""
    fall_reason: str | None
    """None after a heel strike, else a code of :data:`FALL_REASONS`."""
    time: float
    """Simulated time since the launch [s]."""
    scuffs: int
    """Swing-foot touches behind the stance foot during the step."""
    first_touch: tuple[tuple[str, float, float], ...] = ()
    """Each pin that touched, in the order of their first touches: (pin, roll, pitch of the
    body [rad] at that first touch, as :meth:`TreadmillWalk.body_angles`): whether a pin
    catches a lean or bears weight."""


def _first_touches(pins: dict[str, tuple[float, float]]) -> tuple[tuple[str, float, float], ...]:
    """:attr:`BulletStepResult.first_touch` of a step's ``pin -> (roll, pitch)``."""
    return tuple((p, float(r), float(pt)) for p, (r, pt) in pins.items())


class TreadmillWalk:
    """The walker on the treadmill, stepped one heel strike at a time.

    Parameters
    ----------
    walker, treadmill, sim: parameter dataclasses.
    belt_mode: ``"fixed"`` (speed as set) or ``"match"`` (the belt-speed law of
        :meth:`Treadmill.control` keeps the walker near the treadmill's centre).
    gui: open the PyBullet GUI.
    max_step_time: a fall is declared if no heel strike comes within this [s].
    min_step_time: strikes closer than this after the previous one are ignored [s].
    hip_min: fall when the hip is lower than this fraction of the leg length.
    max_roll, max_pitch: fall limits on the hip axle's roll and the legs' mean pitch [rad].
    """

    def __init__(self, walker: BulletWalkerParams | None = None, treadmill: TreadmillParams | None = None,
                 sim: SimParams | None = None, belt_mode: str = "fixed", gui: bool = False,
                 max_step_time: float = 1.5, min_step_time: float = 0.08, hip_min: float = 0.6,
                 max_roll: float = 0.7, max_pitch: float = 1.2):
        if belt_mode not in ("fixed", "match"):
            raise ValueError(f"belt_mode must be 'fixed' or 'match', got {belt_mode!r}")
        self.belt_mode = belt_mode
        self.max_step_time = float(max_step_time)
        self.min_step_time = float(min_step_time)
        self.hip_min = float(hip_min)
        self.max_roll = float(max_roll)
        self.max_pitch = float(max_pitch)
        self.sim = BulletSim(sim, gui=gui)
        self._treadmill_params = treadmill or TreadmillParams()
        self._walker_params = walker or BulletWalkerParams()
        self._load()
        self.stance = "left"
        self.time = 0.0
        self.steps = 0
        self.fallen: str | None = None

    # ---- set-up ----------------------------------------------------------------------
    def _load(self) -> None:
        tp = self._treadmill_params
        text = None if tp == TreadmillParams() else treadmill_urdf(tp)
        self.treadmill = Treadmill(self.sim, tp, text=text)
        self.walker = BulletWalker(self.sim, self._walker_params)
        self.params = self.walker.params
        self.dt = self.sim.params.time_step
        # physics steps between two belt-law updates and fall checks (10 ms by default)
        self.check_every = max(1, round(self.treadmill.params.control_period / self.dt))
        self._link_kind = self.walker.link_kind
        self._link_names = self.walker.body.link_names

    def rebuild(self) -> None:
        """Empty the world and load both bodies again (same client).

        Makes a reset exactly reproducible: no contact caches or warm-started solver
        state survive from the previous walk.
        """
        slope = self.sim.slope_deg
        self.sim.client.resetSimulation()
        self.sim.apply_settings()
        self.sim.set_slope(slope)
        self._load()

    def reset(self, launch: LaunchState | None = None, belt_speed: float = 0.0,
              stance_pins: tuple[float, float] | None = None,
              swing_pins: tuple[float, float] | None = None,
              slope_deg: float | None = None) -> None:
        """Start a walk from ``launch`` with the belt at ``belt_speed`` [m/s]; pins
        (toe, arch) heights [m] (``None``: retracted)."""
        launch = launch or LaunchState()
        if slope_deg is not None:
            self.sim.set_slope(slope_deg)
        w = self.walker
        retracted = (w.params.toe_travel, w.params.arch_travel)
        self.treadmill.reset(belt_speed)
        st, sw = launch.stance, OTHER[launch.stance]
        w.set_pins_now(st, *(stance_pins if stance_pins is not None else retracted))
        w.set_pins_now(sw, *(swing_pins if swing_pins is not None else retracted))
        w.launch(launch, belt_velocity=belt_speed)
        self.stance = st
        self.time = 0.0
        self.sim.time = 0.0
        self.steps = 0
        self.fallen = None
        self._touch = {s: False for s in SIDE_NAMES}
        self._release_knee = {s: False for s in SIDE_NAMES}
        w.hold_pins(st)
        w.release_pins(sw)
        self._touch[st] = True
        self._t_strike = 0.0
        self._air_time = {s: 0.0 for s in SIDE_NAMES}
        self._prev_print = self.foot_x(st)
        vx, vy = self.sim.get_base_velocity(w.uid)[0][:2]
        self.treadmill.start_control(vx, vy)

    def command_swing_pins(self, toe: float, arch: float) -> None:
        """Set the heights [m] of the swing foot's pins (they move only in the air)."""
        self.walker.command_pins(OTHER[self.stance], toe, arch)

    # ---- measurements ----------------------------------------------------------------
    def foot_x(self, side: str) -> float:
        """x of ``side``'s ankle in the belt's frame [m]."""
        pos = self.sim.get_link_state(self.walker.uid, self.walker.foot[side])[4]
        return self.treadmill.belt_x(pos[0])

    def hip_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hip (base) position, quaternion, linear and angular velocity, world frame."""
        pos, orn = self.sim.get_base_pose(self.walker.uid)
        lin, ang = self.sim.get_base_velocity(self.walker.uid)
        return np.array(pos), np.array(orn), np.array(lin), np.array(ang)

    def body_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """(roll, pitch, yaw) [rad] and their rates [rad/s] of the body.

        Roll and yaw are those of the hip axle (roll + when the walker leans to its right,
        its left end up); pitch is the mean pitch of the two thighs (+ when the feet are
        behind the hip): the axle itself spins freely on its bearings.
        """
        w = self.walker
        (roll, pitch, yaw), yax = self._angles()
        _, ang = self.sim.get_base_velocity(w.uid)
        rates = [float(np.dot(self.sim.get_link_state(w.uid, w.thigh[s], computeLinkVelocity=1)[7], yax))
                 for s in SIDE_NAMES]
        return np.array([roll, pitch, yaw]), np.array([ang[0], (rates[0] + rates[1]) / 2, ang[2]])

    def _angles(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """((roll, pitch, yaw) [rad], the hip axle's direction in the world) as in
        :meth:`body_angles`, without the rates (what the fall check needs)."""
        c = self.sim.client
        w = self.walker
        m = c.getMatrixFromQuaternion(self.sim.get_base_pose(w.uid)[1])  # row-major 3 x 3
        yax = (m[1], m[4], m[7])
        roll = math.asin(max(-1.0, min(1.0, yax[2])))
        yaw = math.atan2(-yax[0], yax[1])
        pitches = []
        for s in SIDE_NAMES:
            mt = c.getMatrixFromQuaternion(self.sim.get_link_state(w.uid, w.thigh[s])[5])
            pitches.append(math.atan2(mt[2], mt[8]))  # of the thigh's -z axis
        return (roll, (pitches[0] + pitches[1]) / 2, yaw), yax

    def joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Angles [rad] and rates [rad/s] of (left hip, right hip, left knee, right knee)."""
        st = self.sim.get_joint_states(self.walker.uid, self.walker.passive_joints)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def pin_heights(self) -> np.ndarray:
        """(stance toe, stance arch, swing toe, swing arch) heights [m]."""
        w = self.walker
        return np.array(w.pin_heights(self.stance) + w.pin_heights(OTHER[self.stance]))

    # ---- the step ----------------------------------------------------------------------
    def _contacts(self):
        touch = {"left": False, "right": False}
        pins: set[str] = set()
        other = None
        for cp in self.sim.get_contact_points(self.walker.uid, self.treadmill.uid):
            if cp[8] > 5e-4:
                continue
            side, kind = self._link_kind[cp[3]]
            if kind == "other":
                other = self._link_names[cp[3]]
            else:
                touch[side] = True
                if kind != "sole":
                    pins.add(f"{side}_{kind}")
        return touch, pins, other

    def _check_fall(self) -> str | None:
        w = self.walker
        pos, _ = self.sim.get_base_pose(w.uid)
        if not all(math.isfinite(v) for v in pos):
            return "non_finite_state"
        tp = self.treadmill.params
        if pos[0] > tp.length / 2:
            return "off_belt_front"
        if pos[0] < -tp.length / 2:
            return "off_belt_back"
        if abs(pos[1]) > tp.width / 2:
            return "off_belt_side"
        if pos[2] < self.hip_min * self.params.leg_length:
            return "hip_low"
        (roll, pitch, _), _ = self._angles()
        if abs(roll) > self.max_roll:
            return "body_roll"
        if abs(pitch) > self.max_pitch:
            return "body_pitch"
        return None

    def step(self, observer=None, observe_every: int = 0) -> BulletStepResult:
        """Run the physics until the next heel strike or a fall.

        ``observer()``, if given, is called every ``observe_every`` physics steps (e.g. to
        grab video frames)."""
        if self.fallen is not None:
            raise RuntimeError(f"the walker has fallen ({self.fallen}); call reset()")
        w = self.walker
        sim = self.sim
        tm = self.treadmill
        sw = OTHER[self.stance]
        # pin -> (roll, pitch) [rad] at its first touch in this step, in the order touched
        pins_touched: dict[str, tuple[float, float]] = {}
        scuffs = 0
        t0 = self._t_strike
        n = 0
        knees = [w.knee["left"], w.knee["right"]]
        while True:
            sim.step()
            self.time += self.dt
            n += 1
            tm.update()
            if observer is not None and observe_every > 0 and round(self.time / self.dt) % observe_every == 0:
                observer()
            touch, pins, other = self._contacts()
            self._note_first_touches(pins, pins_touched)
            if other is not None:
                return self._fall("body_contact", t0, pins_touched, scuffs)
            for s in SIDE_NAMES:
                if touch[s] and not self._touch[s]:
                    w.hold_pins(s)
                elif self._touch[s] and not touch[s]:
                    w.release_pins(s)
                    self._air_time[s] = self.time
                    if self._release_knee[s]:
                        w.unlock_knee(s)
                        self._release_knee[s] = False
            was_air = not self._touch[sw]
            self._touch = touch
            if not (w.knee_locked["left"] and w.knee_locked["right"]):
                ks = sim.get_joint_states(w.uid, knees)
                w.update_knees({"left": ks[0][:2], "right": ks[1][:2]})
            if touch[sw] and was_air and self.time - t0 >= self.min_step_time:
                x_sw, x_st = self.foot_x(sw), self.foot_x(self.stance)
                if x_sw > x_st:
                    return self._strike(sw, t0, pins_touched, scuffs)
                scuffs += 1
            if n % self.check_every == 0:
                reason = self._tick()
                if reason is not None:
                    return self._fall(reason, t0, pins_touched, scuffs)
            if self.time - t0 > self.max_step_time:
                return self._fall("no_heel_strike", t0, pins_touched, scuffs)

    def _note_first_touches(self, pins: set[str],
                            touched: dict[str, tuple[float, float]]) -> None:
        """Add each pin of ``pins`` not yet in ``touched`` with the body's (roll, pitch)
        [rad] now (read only when a pin touches for the first time in the step)."""
        new = pins - touched.keys()
        if new:
            (roll, pitch, _), _ = self._angles()
            for p in sorted(new):
                touched[p] = (roll, pitch)

    def _tick(self) -> str | None:
        """Every ``check_every`` physics steps: one update of the belt-speed law (from the
        hip's position and velocity, along x and, on a belt that moves sideways, along y)
        when it is on, then the fall check (its code)."""
        if self.belt_mode == "match":
            uid = self.walker.uid
            x, y = self.sim.get_base_pose(uid)[0][:2]
            vx, vy = self.sim.get_base_velocity(uid)[0][:2]
            self.treadmill.control(x, vx, y, vy)
        return self._check_fall()

    def _strike(self, side: str, t0: float, pins: dict[str, tuple[float, float]],
                scuffs: int) -> BulletStepResult:
        x = self.foot_x(side)
        length = x - self._prev_print
        dt = self.time - t0
        speed = length / dt if dt > 0 else 0.0
        self._prev_print = x
        self._t_strike = self.time
        old = self.stance
        self.stance = side
        self._release_knee[old] = True
        self.steps += 1
        return BulletStepResult("heel_strike", side, dt, length, speed, tuple(sorted(pins)), None,
                                self.time, scuffs, _first_touches(pins))

    def _fall(self, reason: str, t0: float, pins: dict[str, tuple[float, float]],
              scuffs: int) -> BulletStepResult:
        self.fallen = reason
        return BulletStepResult("fall", self.stance, self.time - t0, 0.0, 0.0, tuple(sorted(pins)),
                                reason, self.time, scuffs, _first_touches(pins))

    def walk(self, max_steps: int, observer=None, observe_every: int = 0) -> list[BulletStepResult]:
        """Step until a fall or ``max_steps`` heel strikes."""
        out = []
        for _ in range(max_steps):
            r = self.step(observer, observe_every)
            out.append(r)
            if r.event == "fall":
                break
        return out

    def close(self) -> None:
        self.sim.close()
