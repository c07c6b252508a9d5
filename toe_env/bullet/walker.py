"""The kneed walker in PyBullet: passive hips and knees, a knee latch, two pins per foot.

- Hips and knees are passive: their default motors are switched off (velocity control
  with zero force) and every link's damping is zero.
- Knee latch: a knee that reaches full extension (the joint's lower limit, 0) while
  extending is locked by a velocity motor with target 0 (the latch), which removes the
  rebound of the bare joint-limit stop. It is released at the start of that leg's next
  swing (the other foot's heel strike).
- Pins: prismatic joints along the foot's z axis whose position is the tip's height above
  the sole plane. A pin follows its commanded height at ``pin_speed`` only while its foot
  is off the belt; from the moment the foot touches it is held where it is (position
  motor, target = height at touchdown), like the paper's high-gear-ratio servo toe.

No Gymnasium here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from toe_env.bullet.params import BulletWalkerParams, ParameterError
from toe_env.bullet.sim import BulletSim
from toe_env.bullet.urdf_gen import SIDES, foot_geometry, walker_urdf

SIDE_NAMES = ("left", "right")
PINS = ("toe_pin", "arch_pin")


def _lp(default: float, unit: str, lo: float, hi: float, doc: str):
    return field(default=default, metadata={"unit": unit, "range": (lo, hi), "doc": doc})


@dataclass(frozen=True)
class LaunchState:
    """Initial state: the walker in single support on ``stance`` foot, rotating rigidly
    about that foot's contact, in the belt's frame.

    Leg angles are pitches about the walker's y axis, positive when the foot is behind
    the hip (the joint convention of the URDF); roll is about the belt's x axis, positive
    leaning to the walker's left.
    """

    stance: str = field(default="left", metadata={"doc": "'left' or 'right'"})
    stance_angle: float = _lp(-0.12, "rad", -0.8, 0.8, "stance leg pitch (negative: foot ahead of hip)")
    swing_angle: float = _lp(0.12, "rad", -0.8, 0.8, "swing thigh pitch")
    swing_knee: float = _lp(0.3, "rad", 0.0, 1.4, "swing knee flexion")
    roll: float = _lp(0.0, "rad", -0.5, 0.5, "roll of the whole walker (+ leans left)")
    pitch_rate: float = _lp(1.0, "rad/s", -10.0, 10.0,
                            "rigid pitch rate about the stance contact (+ falls forward)")
    roll_rate: float = _lp(0.0, "rad/s", -10.0, 10.0, "rigid roll rate about the stance contact")
    swing_rate: float = _lp(0.0, "rad/s", -20.0, 20.0, "swing thigh pitch rate relative to the stance leg")
    swing_knee_rate: float = _lp(0.0, "rad/s", -20.0, 20.0, "swing knee rate")
    yaw: float = _lp(0.0, "rad", -0.5, 0.5, "heading")

    def __post_init__(self) -> None:
        if self.stance not in SIDE_NAMES:
            raise ParameterError(f"LaunchState.stance must be 'left' or 'right', got {self.stance!r}")
        for f in fields(self):
            if f.name == "stance":
                continue
            v = getattr(self, f.name)
            lo, hi = f.metadata["range"]
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ParameterError(
                    f"LaunchState.{f.name} = {v!r} is outside its valid range [{lo}, {hi}]"
                    f" {f.metadata['unit']}")


@dataclass(frozen=True)
class LaunchNoise:
    """How far a hand launch misses the intended :class:`LaunchState`: independent
    Gaussian errors with these standard deviations, clipped to the state's valid ranges.

    The defaults are those of a careful hand launch: the legs are set to within about
    0.6 deg (0.01 rad) and the knee to about 1 deg, and the push that starts the walker
    falling forward and rocking sideways is right to within 0.1 rad/s (a few per cent of
    the tuned pitch rate); the swing leg and knee, swung by the release, to within
    0.2 rad/s.
    """

    angle: float = _lp(0.01, "rad", 0.0, 0.2, "stance and swing leg pitch, roll")
    knee: float = _lp(0.02, "rad", 0.0, 0.3, "swing knee flexion")
    rate: float = _lp(0.1, "rad/s", 0.0, 2.0, "pitch and roll rates")
    swing_rate: float = _lp(0.2, "rad/s", 0.0, 4.0, "swing thigh and swing knee rates")

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            lo, hi = f.metadata["range"]
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ParameterError(
                    f"LaunchNoise.{f.name} = {v!r} is outside its valid range [{lo}, {hi}]"
                    f" {f.metadata['unit']}")

    def sample(self, base: LaunchState, rng: np.random.Generator) -> LaunchState:
        """One noisy launch around ``base``, drawn from ``rng`` (always 8 normal draws)."""
        sd = {"stance_angle": self.angle, "swing_angle": self.angle, "roll": self.angle,
              "swing_knee": self.knee, "pitch_rate": self.rate, "roll_rate": self.rate,
              "swing_rate": self.swing_rate, "swing_knee_rate": self.swing_rate}
        draws = rng.standard_normal(len(sd))
        ranges = {f.name: f.metadata["range"] for f in fields(LaunchState) if f.name != "stance"}
        changes: dict[str, Any] = {}  # float values; Any as LaunchState also has stance: str
        for (name, s), z in zip(sd.items(), draws, strict=True):
            lo, hi = ranges[name]
            changes[name] = float(min(max(getattr(base, name) + s * z, lo), hi))
        return dataclasses.replace(base, **changes)

    def launches(self, base: LaunchState, n: int, seed: int) -> list[LaunchState]:
        """``n`` noisy launches around ``base``; the same ``seed`` gives the same list, and
        the first k of a longer list are the list of k."""
        if n < 0:
            raise ValueError(f"the number of launches must be >= 0, got {n}")
        rng = np.random.default_rng(seed)
        return [self.sample(base, rng) for _ in range(n)]


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _quat(r: np.ndarray) -> list[float]:
    """Rotation matrix -> (x, y, z, w)."""
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    return [x, y, z, w]


class BulletWalker:
    """The walker body in ``sim``, built from ``params``.

    ``pin_targets[side]`` holds the commanded (toe, arch) heights [m] of each foot.
    """

    def __init__(self, sim: BulletSim, params: BulletWalkerParams | None = None,
                 use_package_file: bool = True):
        self.sim = sim
        self.params = params or BulletWalkerParams()
        self.params.validate()
        packaged = use_package_file and self.params == BulletWalkerParams()
        text = None if packaged else walker_urdf(self.params)
        self.body = sim.load("walker.urdf", text=text)
        self.uid = self.body.uid
        b = self.body
        self.hip = {s: b.joint(f"{s}_hip") for s in SIDE_NAMES}
        self.knee = {s: b.joint(f"{s}_knee") for s in SIDE_NAMES}
        self.pin = {s: {k: b.joint(f"{s}_{k}") for k in PINS} for s in SIDE_NAMES}
        self.foot = {s: b.link(f"{s}_foot") for s in SIDE_NAMES}
        self.thigh = {s: b.link(f"{s}_thigh") for s in SIDE_NAMES}
        self.shank = {s: b.link(f"{s}_shank") for s in SIDE_NAMES}
        self.travel = {"toe_pin": self.params.toe_travel, "arch_pin": self.params.arch_travel}
        # link index -> (side, kind) with kind in sole / toe_pin / arch_pin / other
        self.link_kind: dict[int, tuple[str | None, str]] = {-1: (None, "other")}
        for name, idx in b.links.items():
            side = name.split("_")[0] if name.split("_")[0] in SIDE_NAMES else None
            if name.endswith("_foot"):
                kind = "sole"
            elif name.endswith("_toe_pin"):
                kind = "toe_pin"
            elif name.endswith("_arch_pin"):
                kind = "arch_pin"
            else:
                kind = "other"
            self.link_kind[idx] = (side, kind)
        self.passive_joints = [self.hip[s] for s in SIDE_NAMES] + [self.knee[s] for s in SIDE_NAMES]
        self.all_joints = self.passive_joints + [self.pin[s][k] for s in SIDE_NAMES for k in PINS]
        info = sim.client.getDynamicsInfo(self.uid, -1)
        self.base_com_local = np.array(info[3])
        # the hip link's unscaled mass [kg] and inertia diagonal [kg m^2]
        self._base_mass: tuple[float, tuple[float, float, float]] = (info[0], tuple(info[2]))
        self._setup_dynamics()
        self.knee_locked = {s: False for s in SIDE_NAMES}
        self.pin_targets = {s: {"toe_pin": self.params.toe_travel, "arch_pin": self.params.arch_travel}
                            for s in SIDE_NAMES}
        # None: moving; else the held (toe, arch) heights [m]
        self.pin_hold: dict[str, tuple[float, float] | None] = {s: None for s in SIDE_NAMES}

    # ---- set-up --------------------------------------------------------------------
    def _setup_dynamics(self, friction_scale: float = 1.0) -> None:
        c = self.sim.client
        p = self.params
        for idx, (_, kind) in self.link_kind.items():
            mu = p.sole_friction * friction_scale if kind != "other" else 0.5
            c.changeDynamics(self.uid, idx, linearDamping=0.0, angularDamping=0.0,
                             lateralFriction=mu, restitution=0.0, rollingFriction=0.0,
                             spinningFriction=p.spinning_friction if kind == "sole" else 0.0,
                             jointDamping=0.0)
        for j in self.passive_joints:
            c.setJointMotorControl2(self.uid, j, c.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)

    def set_friction(self, scale: float) -> None:
        """Scale the soles' and pins' friction coefficient (domain randomisation)."""
        self._setup_dynamics(scale)
        for s in SIDE_NAMES:
            if self.knee_locked[s]:
                self.lock_knee(s)

    def set_masses(self, scale_weights: float = 1.0) -> None:
        """Scale the hip link's mass and inertia (it carries the added weights)."""
        c = self.sim.client
        m0, i0 = self._base_mass
        c.changeDynamics(self.uid, -1, mass=m0 * scale_weights,
                         localInertiaDiagonal=[x * scale_weights for x in i0])

    # ---- knees ---------------------------------------------------------------------
    def lock_knee(self, side: str) -> None:
        c = self.sim.client
        self.knee_locked[side] = True
        c.setJointMotorControl2(self.uid, self.knee[side], c.VELOCITY_CONTROL, targetVelocity=0.0,
                                force=self.sim.params.knee_lock_force)

    def unlock_knee(self, side: str) -> None:
        c = self.sim.client
        self.knee_locked[side] = False
        c.setJointMotorControl2(self.uid, self.knee[side], c.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)

    def update_knees(self, knee_states) -> None:
        """Latch a knee that has reached full extension while extending."""
        for side, (q, v) in knee_states.items():
            if not self.knee_locked[side] and q <= 1e-3 and v <= 0.0:
                self.lock_knee(side)

    # ---- pins ----------------------------------------------------------------------
    def pin_heights(self, side: str) -> tuple[float, float]:
        st = self.sim.get_joint_states(self.uid, [self.pin[side]["toe_pin"], self.pin[side]["arch_pin"]])
        return st[0][0], st[1][0]

    def command_pins(self, side: str, toe: float, arch: float) -> None:
        """Set the target heights [m] of ``side``'s pins; they move only in the air."""
        for kind, h in (("toe_pin", toe), ("arch_pin", arch)):
            if not math.isfinite(h):
                raise ValueError(f"{kind} height must be finite, got {h!r}")
            self.pin_targets[side][kind] = float(min(max(h, 0.0), self.travel[kind]))
        if self.pin_hold[side] is None:
            self._drive_pins(side)

    def _drive_pins(self, side: str) -> None:
        c = self.sim.client
        sp = self.sim.params
        for kind in PINS:
            c.setJointMotorControl2(self.uid, self.pin[side][kind], c.POSITION_CONTROL,
                                    targetPosition=self.pin_targets[side][kind], targetVelocity=0.0,
                                    positionGain=1.0, velocityGain=1.0,
                                    maxVelocity=sp.pin_speed, force=sp.pin_force)

    def hold_pins(self, side: str) -> None:
        """Freeze ``side``'s pins where they are (its foot has touched the belt)."""
        c = self.sim.client
        sp = self.sim.params
        held = self.pin_heights(side)
        self.pin_hold[side] = held
        for kind, h in zip(PINS, held, strict=True):
            c.setJointMotorControl2(self.uid, self.pin[side][kind], c.POSITION_CONTROL,
                                    targetPosition=h, targetVelocity=0.0, positionGain=1.0,
                                    velocityGain=1.0, maxVelocity=sp.pin_speed, force=sp.pin_force)

    def release_pins(self, side: str) -> None:
        """``side``'s foot has left the belt: its pins go to their commanded heights."""
        self.pin_hold[side] = None
        self._drive_pins(side)

    def set_pins_now(self, side: str, toe: float, arch: float) -> None:
        """Put ``side``'s pins at these heights at once (for the launch state)."""
        c = self.sim.client
        self.command_pins(side, toe, arch)
        for kind in PINS:
            c.resetJointState(self.uid, self.pin[side][kind], self.pin_targets[side][kind], 0.0)

    # ---- geometry --------------------------------------------------------------------
    def runner_centres_local(self, side: str) -> list[np.ndarray]:
        s = dict(SIDES)[side]
        g = foot_geometry(self.params, s)
        r = self.params.sole_radius
        return [np.array(g[k]) + np.array([0, 0, r]) for k in ("outer_runner", "inner_runner")]

    def lowest_points(self, side: str) -> list[np.ndarray]:
        """World lowest points of ``side``'s runners and pin tips."""
        c = self.sim.client
        st = c.getLinkState(self.uid, self.foot[side], computeForwardKinematics=True)
        pos, orn = np.array(st[4]), st[5]
        rot = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        pts = []
        for centre in self.runner_centres_local(side):
            pts.append(pos + rot @ centre - np.array([0, 0, self.params.sole_radius]))
        for kind in PINS:
            ps = c.getLinkState(self.uid, self.pin[side][kind], computeForwardKinematics=True)
            pts.append(np.array(ps[4]) - np.array([0, 0, self.params.pin_radius]))
        return pts

    # ---- launch ------------------------------------------------------------------------
    def launch(self, state: LaunchState, belt_velocity: float = 0.0, x: float = 0.0, y: float = 0.0) -> None:
        """Put the walker in ``state``: stance foot touching z = 0, rotating rigidly about
        its lowest point, everything moving with the belt (surface velocity
        ``-belt_velocity`` along x) plus that rotation."""
        c = self.sim.client
        st = state.stance
        sw = "right" if st == "left" else "left"
        hip_pitch = 0.5 * (state.stance_angle + state.swing_angle)
        r_hip = _rz(state.yaw) @ _rx(state.roll) @ _ry(hip_pitch)
        q = {self.hip[st]: state.stance_angle - hip_pitch, self.hip[sw]: state.swing_angle - hip_pitch,
             self.knee[st]: 0.0, self.knee[sw]: state.swing_knee}
        com0 = np.array([0, 0, 1.0]) + r_hip @ self.base_com_local
        c.resetBasePositionAndOrientation(self.uid, com0.tolist(), _quat(r_hip))
        for j, v in q.items():
            c.resetJointState(self.uid, j, v, 0.0)
        pts = self.lowest_points(st)[:2]
        lowest = min(p[2] for p in pts)
        contact = np.mean([p for p in pts if p[2] < lowest + 0.002], axis=0)
        # Put the hip above (x, y) and the stance runners on z = 0.
        base_link = np.array([0, 0, 1.0])
        link_pos = np.array([x, y, 1.0 - lowest])
        contact = contact + (link_pos - base_link)
        com = link_pos + r_hip @ self.base_com_local
        c.resetBasePositionAndOrientation(self.uid, com.tolist(), _quat(r_hip))
        # Velocities: rigid rotation omega about the contact, plus the swing rate.
        y_axis = r_hip[:, 1]
        omega = _rz(state.yaw) @ np.array([state.roll_rate, state.pitch_rate, 0.0])
        omega_base = omega + 0.5 * state.swing_rate * y_axis
        v_com = np.cross(omega, link_pos - contact) + np.cross(omega_base, com - link_pos)
        v_com[0] -= belt_velocity
        c.resetBaseVelocity(self.uid, v_com.tolist(), omega_base.tolist())
        c.resetJointState(self.uid, self.hip[st], q[self.hip[st]], -0.5 * state.swing_rate)
        c.resetJointState(self.uid, self.hip[sw], q[self.hip[sw]], 0.5 * state.swing_rate)
        c.resetJointState(self.uid, self.knee[st], 0.0, 0.0)
        c.resetJointState(self.uid, self.knee[sw], state.swing_knee, state.swing_knee_rate)
        self.lock_knee(st)
        if state.swing_knee > 1e-3 or state.swing_knee_rate > 0:
            self.unlock_knee(sw)
        else:
            self.lock_knee(sw)
        for j in self.passive_joints:
            if j not in (self.knee[st], self.knee[sw]):
                c.setJointMotorControl2(self.uid, j, c.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)
